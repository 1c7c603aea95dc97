#include "cloud_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

namespace fs = std::filesystem;

namespace ctx3d::cloudio {

namespace {
const pcl::PCLPointField* field(const pcl::PCLPointCloud2& c, std::initializer_list<const char*> names) {
  for (const char* n : names)
    for (auto& f : c.fields)
      if (f.name == n) return &f;
  return nullptr;
}

uint32_t read_label(const uint8_t* p, const pcl::PCLPointField& f) {
  switch (f.datatype) {
    case pcl::PCLPointField::UINT8: return *p;
    case pcl::PCLPointField::INT8: return static_cast<uint32_t>(std::max<int8_t>(0, static_cast<int8_t>(*p)));
    case pcl::PCLPointField::UINT16: { uint16_t v; std::memcpy(&v, p, 2); return v; }
    case pcl::PCLPointField::INT16: { int16_t v; std::memcpy(&v, p, 2); return static_cast<uint32_t>(std::max<int16_t>(0, v)); }
    case pcl::PCLPointField::UINT32: { uint32_t v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::INT32: { int32_t v; std::memcpy(&v, p, 4); return static_cast<uint32_t>(std::max(0, v)); }
    case pcl::PCLPointField::INT64: { int64_t v; std::memcpy(&v, p, 8); return static_cast<uint32_t>(std::min<int64_t>(std::max<int64_t>(0, v), UINT32_MAX)); }
    case pcl::PCLPointField::UINT64: { uint64_t v; std::memcpy(&v, p, 8); return static_cast<uint32_t>(std::min<uint64_t>(v, UINT32_MAX)); }
    case pcl::PCLPointField::FLOAT32: { float v; std::memcpy(&v, p, 4); return std::isfinite(v) && v > 0 ? static_cast<uint32_t>(std::min(v, 4294967040.0f)) : 0; }
  }
  return 0;
}
// PCL's readers trust the header: a lying POINTS makes them allocate and parse for
// minutes, and some garbage makes them write out of bounds. So the header is parsed and
// checked here first, and the file's size (ascii: its lines) against what it promises.
constexpr std::uint64_t kMaxPoints = 2147483647;  // PCL counts points in 32-bit ints
constexpr std::uint64_t kMaxCount = 100000;       // values per field (VFH 308, ESF 640)
constexpr std::uint64_t kMaxStep = 1u << 20;      // bytes per point
constexpr std::size_t kMaxLine = 1u << 16;        // bytes per header line
constexpr int kMaxHeaderLines = 1000;

[[noreturn]] void bad(const std::string& path, const std::string& what) { throw Error("'" + path + "': " + what); }

std::string shown(const std::string& s) {
  std::string o;
  for (char c : s.substr(0, 40)) o += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  return o + (s.size() > 40 ? "..." : "");
}

// One header line without its '\n'; bytes counts what was consumed. False at the end of
// the file (nothing read) or for a line longer than kMaxLine (too_long).
bool header_line(std::istream& in, std::string& line, std::size_t& bytes, bool& too_long) {
  line.clear();
  too_long = false;
  int c;
  bool any = false;
  while ((c = in.get()) != EOF) {
    any = true;
    ++bytes;
    if (c == '\n') break;
    if (line.size() >= kMaxLine) { too_long = true; return false; }
    line += static_cast<char>(c);
  }
  return any;
}

std::vector<std::string> tokens(const std::string& line) {
  std::istringstream ss(line);
  std::vector<std::string> t;
  for (std::string w; ss >> w;) t.push_back(w);
  return t;
}

// A whole number: digits only (no sign, no exponent), at most max.
std::uint64_t number(const std::string& path, const std::string& what, const std::string& tok, std::uint64_t max) {
  bool digits = !tok.empty() && tok.size() <= 20;
  for (char c : tok) digits = digits && c >= '0' && c <= '9';
  if (!digits) bad(path, "the header's " + what + " is '" + shown(tok) + "', not a whole number >= 0");
  std::uint64_t v = 0;
  for (char c : tok) {
    if (v > (UINT64_MAX - 9) / 10) { v = UINT64_MAX; break; }
    v = v * 10 + static_cast<std::uint64_t>(c - '0');
  }
  if (v > max)
    bad(path, "the header's " + what + " is " + tok + ", more than ctx3d reads (at most " + std::to_string(max) + ")");
  return v;
}

bool finite_number(const std::string& tok) {
  if (tok.empty()) return false;
  char* end = nullptr;
  double v = std::strtod(tok.c_str(), &end);
  return end == tok.c_str() + tok.size() && std::isfinite(v);
}

// Lines holding anything but blanks, from offset on, stopping once enough are counted.
std::uint64_t data_lines(const std::string& path, std::uint64_t offset, std::uint64_t enough) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(offset));
  std::vector<char> buf(1 << 16);
  std::uint64_t lines = 0;
  bool filled = false;
  while (lines < enough && in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    auto got = static_cast<std::size_t>(in.gcount());
    if (got == 0) break;
    for (std::size_t i = 0; i < got; ++i) {
      char c = buf[i];
      if (c == '\n') {
        lines += filled;
        filled = false;
      } else if (c != ' ' && c != '\t' && c != '\r') {
        filled = true;
      }
    }
  }
  return lines + filled;
}

std::string plural(std::uint64_t n, const std::string& one) { return std::to_string(n) + " " + one + (n == 1 ? "" : "s"); }

// What the header says, as far as read_cloud needs it beyond the checks.
struct HeaderField {
  std::string name;   // PCD field or PLY vertex property
  std::string type;   // PCD: "F 4", "U 1", ...; PLY: the property type ("float", "uchar", ...)
  bool is_float32 = false;
  std::size_t size = 0, count = 1;
};
struct Header {
  bool ply = false;
  std::string format;          // ascii, binary, binary_compressed / ascii, binary_little_endian, ...
  std::uint64_t points = 0;    // PCD POINTS, PLY vertex count
  std::uint64_t width = 0, height = 1;
  std::vector<HeaderField> fields;
  const HeaderField* find(const std::string& n) const {
    for (auto& f : fields)
      if (f.name == n) return &f;
    return nullptr;
  }
};

Header parse_pcd_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) bad(path, "cannot be opened");
  const std::uint64_t size = static_cast<std::uint64_t>(fs::file_size(path));
  static const std::vector<std::string> order = {"VERSION", "FIELDS", "SIZE", "TYPE", "COUNT",
                                                 "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  std::map<std::string, std::vector<std::string>> h;
  std::map<std::string, int> at;  // key -> header line number
  std::string line;
  std::size_t header_bytes = 0;
  bool data = false, too_long = false;
  int n = 0;
  while (!data && header_line(in, line, header_bytes, too_long)) {
    if (++n > kMaxHeaderLines) bad(path, "not a PCD file (no DATA line in the first " + std::to_string(kMaxHeaderLines) + " lines)");
    auto t = tokens(line);
    // PCL skips empty lines but stops reading the header at a blank one.
    if (t.empty() && !line.empty()) bad(path, "the PCD header's line " + std::to_string(n) + " is blank (PCL's reader stops there)");
    if (t.empty() || t[0][0] == '#') continue;
    std::string key = t[0];
    if (key == "COLUMNS") key = "FIELDS";  // PCD v0.5
    if (std::find(order.begin(), order.end(), key) == order.end())
      bad(path, "not a PCD file (unexpected header line " + std::to_string(n) + ": '" + shown(line) + "')");
    if (at.count(key)) bad(path, "the PCD header has two " + key + " lines (lines " + std::to_string(at[key]) + " and " + std::to_string(n) + ")");
    at[key] = n;
    h[key].assign(t.begin() + 1, t.end());
    data = key == "DATA";
  }
  if (too_long) bad(path, "not a PCD file (a header line longer than " + std::to_string(kMaxLine) + " bytes)");
  for (const char* k : {"FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "POINTS", "DATA"})
    if (!h.count(k) || h[k].empty())
      bad(path, std::string(at.count(k) ? "the PCD header's " + std::string(k) + " line is empty" : "not a valid PCD file: its header has no " + std::string(k)) +
                    (data ? "" : " (no DATA line)"));
  // PCL's reader needs FIELDS, SIZE, TYPE, COUNT in this order before POINTS (it sizes the
  // data from them), and stops at DATA.
  for (auto [a, b] : {std::pair<const char*, const char*>{"FIELDS", "SIZE"}, {"SIZE", "TYPE"}, {"TYPE", "COUNT"},
                      {"FIELDS", "POINTS"}, {"SIZE", "POINTS"}, {"TYPE", "POINTS"}, {"COUNT", "POINTS"}})
    if (at.count(a) && at.count(b) && at[a] > at[b])
      bad(path, std::string("the PCD header has ") + b + " (line " + std::to_string(at[b]) + ") before " + a + " (line " +
                    std::to_string(at[a]) + ")");
  Header hd;
  hd.format = h["DATA"][0];
  if (h["DATA"].size() != 1 || (hd.format != "ascii" && hd.format != "binary" && hd.format != "binary_compressed"))
    bad(path, "unknown PCD DATA kind '" + shown(hd.format) + "' (ascii, binary or binary_compressed)");
  const std::size_t nf = h["FIELDS"].size();
  if (nf > 1000) bad(path, "the PCD header has " + std::to_string(nf) + " FIELDS, more than ctx3d reads (1000)");
  auto length = [&](const char* k) { return std::to_string(h[k].size()) + " " + k; };
  if (h["SIZE"].size() != nf || h["TYPE"].size() != nf || (h.count("COUNT") && h["COUNT"].size() != nf))
    bad(path, "the PCD header's FIELDS, SIZE, TYPE and COUNT disagree in length (" + length("FIELDS") + ", " + length("SIZE") +
                  ", " + length("TYPE") + (h.count("COUNT") ? ", " + length("COUNT") : std::string()) + ")");
  std::uint64_t step = 0, values = 0;  // bytes per point; ascii values per point
  std::set<std::string> names;
  for (std::size_t k = 0; k < nf; ++k) {
    HeaderField f;
    f.name = h["FIELDS"][k];
    if (f.name != "_" && !names.insert(f.name).second) bad(path, "the PCD header names field '" + shown(f.name) + "' twice");
    f.size = static_cast<std::size_t>(number(path, "SIZE of field '" + shown(f.name) + "'", h["SIZE"][k], kMaxCount));
    const std::string& ty = h["TYPE"][k];
    bool ok = (ty == "F" && (f.size == 4 || f.size == 8)) ||
              ((ty == "U" || ty == "I") && (f.size == 1 || f.size == 2 || f.size == 4 || f.size == 8));
    if (!ok)
      bad(path, "field '" + shown(f.name) + "' has TYPE " + shown(ty) + " and SIZE " + h["SIZE"][k] +
                    ", which is no valid pair (F 4, F 8, or U/I 1, 2, 4, 8)");
    f.type = ty + " " + std::to_string(f.size);
    f.is_float32 = f.type == "F 4";
    f.count = h.count("COUNT") ? static_cast<std::size_t>(number(path, "COUNT of field '" + shown(f.name) + "'", h["COUNT"][k], kMaxCount)) : 1;
    if (f.count == 0) bad(path, "field '" + shown(f.name) + "' has COUNT 0 (at least 1)");
    step += f.size * f.count;
    if (f.name != "_") values += f.count;
    hd.fields.push_back(f);
  }
  if (step > kMaxStep) bad(path, "a point of " + std::to_string(step) + " bytes (SIZE x COUNT) is more than ctx3d reads (" + std::to_string(kMaxStep) + ")");
  hd.width = number(path, "WIDTH", h["WIDTH"][0], kMaxPoints);
  hd.height = number(path, "HEIGHT", h["HEIGHT"][0], kMaxPoints);
  hd.points = number(path, "POINTS", h["POINTS"][0], kMaxPoints);
  if (h["WIDTH"].size() != 1 || h["HEIGHT"].size() != 1 || h["POINTS"].size() != 1)
    bad(path, "the PCD header's WIDTH, HEIGHT and POINTS take one number each");
  if (hd.width * hd.height != hd.points)
    bad(path, "the PCD header's WIDTH x HEIGHT (" + std::to_string(hd.width) + " x " + std::to_string(hd.height) +
                  ") is not its POINTS (" + std::to_string(hd.points) + ")");
  if (h.count("VIEWPOINT")) {
    auto& v = h["VIEWPOINT"];
    bool ok = v.size() == 7;
    for (auto& x : v) ok = ok && finite_number(x);
    if (!ok) bad(path, "the PCD header's VIEWPOINT is not 7 finite numbers (tx ty tz qw qx qy qz)");
  }
  const std::uint64_t held = size > header_bytes ? size - header_bytes : 0;  // data bytes
  if (hd.points == 0) return hd;
  if (hd.format == "ascii") {
    // Each value takes a character and a separator (the last one perhaps no newline).
    std::uint64_t need = hd.points * values * 2 - 1;
    if (need > held)
      bad(path, "the header claims " + std::to_string(hd.points) + " points, the file holds at most " + std::to_string(held) +
                    " bytes of data (an ascii point of " + plural(values, "value") + " needs at least " +
                    std::to_string(2 * values) + ")");
    std::uint64_t lines = data_lines(path, header_bytes, hd.points);
    if (lines < hd.points)
      bad(path, "the file is truncated: the header claims " + std::to_string(hd.points) + " points, the data has " +
                    plural(lines, "line"));
  } else if (hd.format == "binary") {
    if (held < hd.points * step)
      bad(path, "the file is truncated: the header claims " + std::to_string(hd.points) + " points of " + std::to_string(step) +
                    " bytes (" + std::to_string(hd.points * step) + " bytes of data), the file holds " + std::to_string(held));
  } else {
    // binary_compressed: uint32 compressed size, uint32 uncompressed size, LZF data.
    uint32_t sizes[2] = {0, 0};
    in.clear();
    in.seekg(static_cast<std::streamoff>(header_bytes));
    if (held < 8 || !in.read(reinterpret_cast<char*>(sizes), 8))
      bad(path, "the file is truncated: the header claims " + std::to_string(hd.points) + " points, the file holds " +
                    std::to_string(held) + " bytes of compressed data (not even its 8-byte size prefix)");
    if (sizes[1] != hd.points * step)
      bad(path, "the compressed data's uncompressed size is " + std::to_string(sizes[1]) + " bytes, the header says " +
                    std::to_string(hd.points) + " points of " + std::to_string(step) + " bytes (" +
                    std::to_string(hd.points * step) + ")");
    if (sizes[0] == 0 || sizes[0] > held - 8)
      bad(path, "the file is truncated: its compressed data is " + std::to_string(sizes[0]) + " bytes by its prefix, the file holds " +
                    std::to_string(held - 8));
  }
  if (hd.points * step > UINT32_MAX)  // PCL sizes the data as unsigned int x unsigned int
    bad(path, "the header claims " + std::to_string(hd.points) + " points of " + std::to_string(step) +
                  " bytes, more than 4 GiB, which PCL's reader cannot hold");
  return hd;
}

// PLY property types and their sizes in bytes.
std::size_t ply_type_size(const std::string& t) {
  static const std::map<std::string, std::size_t> sizes = {
      {"char", 1}, {"int8", 1}, {"uchar", 1}, {"uint8", 1}, {"short", 2}, {"int16", 2}, {"ushort", 2}, {"uint16", 2},
      {"int", 4}, {"int32", 4}, {"uint", 4}, {"uint32", 4}, {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  auto it = sizes.find(t);
  return it == sizes.end() ? 0 : it->second;
}
bool ply_integer(const std::string& t) { return ply_type_size(t) && t != "float" && t != "float32" && t != "double" && t != "float64"; }

Header parse_ply_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) bad(path, "cannot be opened");
  const std::uint64_t size = static_cast<std::uint64_t>(fs::file_size(path));
  struct Prop { std::string name, type, count_type; bool list = false; int line = 0; };
  struct Element { std::string name; std::uint64_t count = 0; std::vector<Prop> props; };
  std::vector<Element> elements;
  std::string line, format, num_cols, num_rows;
  std::size_t header_bytes = 0;
  bool too_long = false, end = false;
  header_line(in, line, header_bytes, too_long);
  if (line != "ply" && line != "ply\r") bad(path, "not a PLY file (no 'ply' magic)");
  int n = 1;
  while (!end && header_line(in, line, header_bytes, too_long)) {
    if (++n > kMaxHeaderLines) break;
    auto t = tokens(line);
    auto where = " (header line " + std::to_string(n) + ")";
    if (t.empty()) continue;
    const std::string& key = t[0];
    if (key == "comment") continue;
    if (key == "obj_info") {
      if (t.size() >= 3 && t[1] == "num_cols") num_cols = t[2];
      if (t.size() >= 3 && t[1] == "num_rows") num_rows = t[2];
      continue;
    }
    if (key == "end_header") { end = true; continue; }
    if (key == "format") {
      if (!format.empty()) bad(path, "the PLY header has two format lines" + where);
      if (t.size() != 3 || (t[1] != "ascii" && t[1] != "binary_little_endian" && t[1] != "binary_big_endian") || t[2] != "1.0")
        bad(path, "the PLY format line is '" + shown(line) + "' (expected 'format ascii|binary_little_endian|binary_big_endian 1.0')");
      format = t[1];
      continue;
    }
    if (key == "element") {
      if (format.empty()) bad(path, "the PLY header has an element before its format line" + where);
      if (t.size() != 3) bad(path, "the PLY header line '" + shown(line) + "' is not 'element NAME COUNT'" + where);
      for (auto& e : elements)
        if (e.name == t[1]) bad(path, "the PLY header has two '" + shown(t[1]) + "' elements" + where);
      Element e;
      e.name = t[1];
      e.count = number(path, "count of element '" + shown(t[1]) + "'", t[2], kMaxPoints);
      elements.push_back(e);
      continue;
    }
    if (key == "property") {
      if (elements.empty()) bad(path, "the PLY header has a property before any element" + where);
      Prop p;
      p.line = n;
      if (t.size() == 5 && t[1] == "list") {
        if (!ply_integer(t[2]) || !ply_type_size(t[3]))
          bad(path, "the PLY property '" + shown(line) + "' has no valid list types (an integer count type and a value type)" + where);
        p.list = true;
        p.count_type = t[2];
        p.type = t[3];
        p.name = t[4];
      } else if (t.size() == 3 && ply_type_size(t[1])) {
        p.type = t[1];
        p.name = t[2];
      } else {
        bad(path, "the PLY header line '" + shown(line) + "' is not 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME' with a known type" + where);
      }
      for (auto& q : elements.back().props)
        if (q.name == p.name) bad(path, "element '" + elements.back().name + "' has two properties '" + shown(p.name) + "'" + where);
      elements.back().props.push_back(p);
      continue;
    }
    bad(path, "not a valid PLY file (unexpected header line " + std::to_string(n) + ": '" + shown(line) + "')");
  }
  if (too_long) bad(path, "not a PLY file (a header line longer than " + std::to_string(kMaxLine) + " bytes)");
  if (!end) bad(path, "not a valid PLY file (no end_header)");
  if (format.empty()) bad(path, "not a valid PLY file (no format line)");
  const Element* vertex = nullptr;
  for (auto& e : elements) {
    if (e.name == "vertex") vertex = &e;
    if (e.name == "range_grid") bad(path, "range_grid elements are not supported (PCL's PLY reader trusts their indices)");
    if (e.count > 0 && e.props.empty()) bad(path, "element '" + shown(e.name) + "' has " + plural(e.count, "entry") + " but no properties");
  }
  if (!vertex) bad(path, "the PLY header has no 'element vertex'");
  Header hd;
  hd.ply = true;
  hd.format = format;
  hd.points = vertex->count;
  hd.width = vertex->count;
  // PCL's PLY reader packs uchar red green blue [alpha] into one rgb(a) field; it writes out
  // of bounds unless they come in that order, together. It sizes its buffer by obj_info's
  // num_cols x num_rows when given, and cannot read lists on vertices safely.
  const auto& vp = vertex->props;
  auto colour = [](const Prop& p, const char* c) {
    return (p.type == "uchar" || p.type == "uint8") && (p.name == c || p.name == std::string("diffuse_") + c);
  };
  for (std::size_t k = 0; k < vp.size(); ++k) {
    const Prop& p = vp[k];
    if (p.list) bad(path, "vertex property '" + shown(p.name) + "' is a list; ctx3d reads only scalar vertex properties");
    HeaderField f;
    f.name = p.name;
    f.type = p.type;
    f.size = ply_type_size(p.type);
    f.is_float32 = p.type == "float" || p.type == "float32";
    bool red = colour(p, "red"), green = colour(p, "green"), blue = colour(p, "blue"), alpha = p.name == "alpha" && (p.type == "uchar" || p.type == "uint8");
    if (green || blue || alpha)
      bad(path, "vertex property '" + p.name + "' (line " + std::to_string(p.line) +
                    ") does not follow its colour: the colour bytes must be 'red green blue' in a row, then optionally 'alpha'");
    if (red) {
      if (k + 2 >= vp.size() || !colour(vp[k + 1], "green") || !colour(vp[k + 2], "blue"))
        bad(path, "vertex property '" + p.name + "' (line " + std::to_string(p.line) +
                      ") is not followed by uchar green and blue: the colour bytes must be 'red green blue' in a row");
      bool with_alpha = k + 3 < vp.size() && vp[k + 3].name == "alpha" && (vp[k + 3].type == "uchar" || vp[k + 3].type == "uint8");
      f.name = with_alpha ? "rgba" : "rgb";
      f.type = "packed colour";
      f.size = 4;
      k += with_alpha ? 3 : 2;
    }
    if (hd.find(f.name)) bad(path, "two vertex properties both give the field '" + shown(f.name) + "'");
    hd.fields.push_back(f);
  }
  for (const char* c : {"x", "y", "z"})
    if (!hd.find(c)) bad(path, std::string("the PLY vertex element has no property ") + c);
  if (!num_cols.empty() || !num_rows.empty()) {
    std::uint64_t cols = num_cols.empty() ? 0 : number(path, "obj_info num_cols", num_cols, kMaxPoints);
    std::uint64_t rows = num_rows.empty() ? 0 : number(path, "obj_info num_rows", num_rows, kMaxPoints);
    if (cols && rows && cols * rows != vertex->count)
      bad(path, "the PLY header's obj_info num_cols x num_rows (" + std::to_string(cols) + " x " + std::to_string(rows) +
                    ") is not its vertex count (" + std::to_string(vertex->count) + ")");
    if (cols && rows) { hd.width = cols; hd.height = rows; }
  }
  // What the data must at least hold: binary, each entry's scalars and list counts; ascii,
  // a character and a separator per property and one line per entry.
  const std::uint64_t held = size > header_bytes ? size - header_bytes : 0;
  std::uint64_t need = 0, lines = 0;
  std::string claims;
  for (auto& e : elements) {
    std::uint64_t per = 0;
    bool lists = false;
    for (auto& p : e.props) {
      per += format == "ascii" ? 2 : ply_type_size(p.list ? p.count_type : p.type);
      lists = lists || p.list;
    }
    need += e.count * per;
    lines += e.count;
    if (e.count)
      claims += (claims.empty() ? "" : " and ") + std::to_string(e.count) + " " +
                (e.count == 1 ? e.name : e.name == "vertex" ? std::string("vertices") : e.name + "s") +
                (format == "ascii" ? "" : " (" + std::string(lists ? "at least " : "") + plural(per, "byte") + " each)");
  }
  if (format == "ascii" && need) --need;  // the last line may end without a newline
  if (need > held)
    bad(path, "the header claims " + claims + ", the file holds at most " + std::to_string(held) + " bytes of data" +
                  (format == "ascii" ? " (an ascii entry needs at least 2 bytes per property)" : ""));
  if (format == "ascii" && lines) {
    std::uint64_t got = data_lines(path, header_bytes, lines);
    if (got < lines)
      bad(path, "the file is truncated: the header claims " + claims + " (" + plural(lines, "line") + "), the data has " + plural(got, "line"));
  }
  return hd;
}

Header parse_header(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error("file '" + path + "' does not exist");
  if (!fs::is_regular_file(path, ec)) throw Error("'" + path + "' is not a file");
  if (fs::file_size(path, ec) == 0) throw Error("file '" + path + "' is empty");
  auto ext = fs::path(path).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".pcd") return parse_pcd_header(path);
  if (ext == ".ply") return parse_ply_header(path);
  throw Error("'" + path + "': unknown cloud format '" + ext + "' (expected .pcd or .ply)");
}
}  // namespace

void check_cloud_header(const std::string& path) { parse_header(path); }

ReadResult read_cloud(const std::string& path) {
  const Header hd = parse_header(path);
  // What ctx3d itself reads, refused before PCL parses anything.
  for (const char* c : {"x", "y", "z"}) {
    const HeaderField* f = hd.find(c);
    if (!f) bad(path, std::string("has no field ") + c + " (x, y, z are required)");
    if (!f->is_float32)
      bad(path, std::string("field '") + c + "' is " + f->type + "; ctx3d reads x, y, z as 4-byte floats (" +
                    (hd.ply ? "property float" : "TYPE F, SIZE 4") + ")");
  }
  for (const char* c : {"rgb", "rgba"})
    if (const HeaderField* f = hd.find(c); f && (f->size != 4 || f->count != 1))
      bad(path, std::string("field '") + c + "' is " + f->type + (f->count != 1 ? " with COUNT " + std::to_string(f->count) : "") +
                    "; a packed colour takes 4 bytes (TYPE F or U, SIZE 4, COUNT 1)");
  if (const HeaderField* f = hd.find("label"); f && (f->type == "F 8" || f->type == "double" || f->type == "float64"))
    bad(path, "unsupported type of the label field (FLOAT64)");
  ReadResult r;
  if (hd.points == 0) {  // a valid, empty cloud: nothing for PCL to read
    for (auto& f : hd.fields) r.fields.push_back(f.name);
    r.width = 0;
    r.height = static_cast<uint32_t>(hd.height);
    r.has_rgb = hd.find("rgb") || hd.find("rgba");
    r.has_label = hd.find("label") != nullptr;
    return r;
  }
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // we report errors ourselves
  pcl::PCLPointCloud2 c2;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orient;
  int rc = -1;
  try {
    int version = 0;
    if (!hd.ply) {
      pcl::PCDReader reader;
      rc = reader.read(path, c2, origin, orient, version);
    } else {
      pcl::PLYReader reader;
      rc = reader.read(path, c2, origin, orient, version);
    }
  } catch (const Error&) {
    throw;
  } catch (const std::out_of_range&) {  // PCL's ascii reader: a line with too few values
    throw Error("cannot read '" + path + "': a data line holds fewer values than the header's fields");
  } catch (const std::exception& e) {
    throw Error("cannot read '" + path + "': " + e.what());
  }
  if (rc < 0) throw Error("cannot read '" + path + "': the file is truncated or corrupt (PCL reader error " + std::to_string(rc) + ")");
  std::size_t n = static_cast<std::size_t>(c2.width) * c2.height;
  if (n != hd.points)
    throw Error("cannot read '" + path + "': PCL read " + std::to_string(c2.width) + " x " + std::to_string(c2.height) +
                " points, the header says " + std::to_string(hd.points));
  if (c2.data.size() < n * c2.point_step)
    throw Error("cannot read '" + path + "': the file is truncated (" + std::to_string(c2.data.size()) + " of " +
                std::to_string(n * c2.point_step) + " data bytes)");
  // Every field ctx3d reads lies inside a point (PCL computed the offsets).
  for (auto& f : c2.fields)
    if (f.offset + static_cast<std::size_t>(pcl::getFieldSize(f.datatype)) * std::max<std::size_t>(1, f.count) > c2.point_step &&
        (f.name == "x" || f.name == "y" || f.name == "z" || f.name == "rgb" || f.name == "rgba" || f.name == "label"))
      throw Error("cannot read '" + path + "': field '" + f.name + "' lies outside the point's " +
                  std::to_string(c2.point_step) + " bytes");
  const auto* fx = field(c2, {"x"});
  const auto* fy = field(c2, {"y"});
  const auto* fz = field(c2, {"z"});
  if (!fx || !fy || !fz) throw Error("'" + path + "' has no x, y, z fields");
  for (auto* f : {fx, fy, fz})
    if (f->datatype != pcl::PCLPointField::FLOAT32)
      throw Error("'" + path + "': field '" + f->name + "' is not FLOAT32");
  const auto* frgb = field(c2, {"rgb", "rgba"});
  const auto* flab = field(c2, {"label"});
  if (flab && flab->datatype == pcl::PCLPointField::FLOAT64)
    throw Error("'" + path + "': unsupported type of the label field (FLOAT64)");
  if (frgb && pcl::getFieldSize(frgb->datatype) != 4)
    throw Error("'" + path + "': field '" + frgb->name + "' is not a packed 4-byte colour");
  for (auto& f : c2.fields) r.fields.push_back(f.name);
  r.total = n;
  r.width = c2.width;
  r.height = c2.height;
  r.has_rgb = frgb != nullptr;
  r.has_label = flab != nullptr;
  r.origin = {origin[0], origin[1], origin[2]};
  r.orientation = {orient.w(), orient.x(), orient.y(), orient.z()};
  r.cloud->reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const uint8_t* p = c2.data.data() + i * c2.point_step;
    pcl::PointXYZRGBL q;
    std::memcpy(&q.x, p + fx->offset, 4);
    std::memcpy(&q.y, p + fy->offset, 4);
    std::memcpy(&q.z, p + fz->offset, 4);
    if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z)) {
      ++r.nan_dropped;
      continue;
    }
    uint32_t rgb = 0x808080;
    if (frgb) std::memcpy(&rgb, p + frgb->offset, 4);  // float- or uint-packed: same bits
    q.rgba = rgb & 0x00ffffffu;
    q.a = 255;
    q.label = flab ? read_label(p + flab->offset, *flab) : 0;
    r.cloud->push_back(q);
  }
  r.cloud->width = static_cast<uint32_t>(r.cloud->size());
  r.cloud->height = 1;
  r.cloud->is_dense = true;
  if (r.nan_dropped == 0 && r.height > 1) {  // keep organisation when nothing was dropped
    r.cloud->width = r.width;
    r.cloud->height = r.height;
  }
  return r;
}

uint32_t turbo(double t) {
  // Piecewise-linear through a blue-cyan-green-yellow-red ramp (our own control points).
  static const double stops[][3] = {{0.19, 0.07, 0.23}, {0.15, 0.45, 0.95}, {0.10, 0.80, 0.85}, {0.35, 0.95, 0.35},
                                    {0.90, 0.90, 0.20}, {0.98, 0.55, 0.10}, {0.80, 0.12, 0.05}};
  const int n = 7;
  if (!std::isfinite(t)) t = 0;
  t = std::min(1.0, std::max(0.0, t)) * (n - 1);
  int i = std::min(n - 2, static_cast<int>(t));
  double f = t - i;
  uint32_t out = 0;
  for (int c = 0; c < 3; ++c) {
    double v = stops[i][c] * (1 - f) + stops[i + 1][c] * f;
    out = (out << 8) | static_cast<uint32_t>(std::lround(v * 255));
  }
  return out;
}

uint32_t label_colour(uint32_t label) {
  if (label == 0) return 0x909090;
  uint32_t h = label * 2654435761u;
  return ((h >> 8) & 0xff) << 16 | ((h >> 16) & 0xff) << 8 | ((h >> 24) & 0xff) | 0x202020;
}

void write_coloured(const std::string& path, const ColouredCloud& c, const std::string& format) {
  if (format != "pcd" && format != "ply") throw Error("unknown cloud format '" + format + "'");
  std::ofstream o(path, std::ios::binary);
  if (!o) throw Error("cannot write '" + path + "'");
  std::size_t n = c.xyz.size();
  bool scalar = !c.scalar.empty();
  if (format == "pcd") {
    o << "# .PCD v0.7 - written by ctx3d\nVERSION 0.7\nFIELDS x y z rgb" << (scalar ? " " + c.scalar_name : "")
      << "\nSIZE 4 4 4 4" << (scalar ? " 4" : "") << "\nTYPE F F F U" << (scalar ? " F" : "") << "\nCOUNT 1 1 1 1"
      << (scalar ? " 1" : "") << "\nWIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
    for (std::size_t i = 0; i < n; ++i) {
      o.write(reinterpret_cast<const char*>(c.xyz[i].data()), 12);
      uint32_t rgb = c.rgb.empty() ? 0x808080u : c.rgb[i];
      o.write(reinterpret_cast<const char*>(&rgb), 4);
      if (scalar) o.write(reinterpret_cast<const char*>(&c.scalar[i]), 4);
    }
  } else {
    o << "ply\nformat binary_little_endian 1.0\ncomment written by ctx3d\nelement vertex " << n
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n";
    if (scalar) o << "property float scalar_" << c.scalar_name << "\n";
    o << "end_header\n";
    for (std::size_t i = 0; i < n; ++i) {
      o.write(reinterpret_cast<const char*>(c.xyz[i].data()), 12);
      uint32_t rgb = c.rgb.empty() ? 0x808080u : c.rgb[i];
      uint8_t b[3] = {static_cast<uint8_t>(rgb >> 16), static_cast<uint8_t>(rgb >> 8), static_cast<uint8_t>(rgb)};
      o.write(reinterpret_cast<const char*>(b), 3);
      if (scalar) o.write(reinterpret_cast<const char*>(&c.scalar[i]), 4);
    }
  }
  if (!o.flush()) throw Error("cannot write '" + path + "'");
}

}  // namespace ctx3d::cloudio
