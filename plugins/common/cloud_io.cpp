#include "cloud_io.hpp"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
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
    case pcl::PCLPointField::FLOAT32: { float v; std::memcpy(&v, p, 4); return std::isfinite(v) && v > 0 ? static_cast<uint32_t>(v) : 0; }
  }
  return 0;
}
// PCL's readers trust the header; a garbage or truncated file can crash them. So the
// header is checked here first, and the file size against what the header promises.
void check_pcd_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::map<std::string, std::vector<std::string>> h;
  std::string line;
  std::size_t header_bytes = 0;
  bool data = false;
  for (int n = 0; n < 64 && std::getline(in, line); ++n) {
    header_bytes += line.size() + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string key, v;
    ss >> key;
    if (key.empty() || !std::isupper(static_cast<unsigned char>(key[0])))
      throw Error("'" + path + "' is not a PCD file (unexpected header line '" + line.substr(0, 40) + "')");
    while (ss >> v) h[key].push_back(v);
    if (key == "DATA") { data = true; break; }
  }
  for (const char* k : {"FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "POINTS", "DATA"})
    if (!h.count(k) || h[k].empty())
      throw Error(std::string("'") + path + "' is not a valid PCD file: its header has no " + k + (data ? "" : " (no DATA line)"));
  std::size_t nf = h["FIELDS"].size();
  if (h["SIZE"].size() != nf || h["TYPE"].size() != nf || (h.count("COUNT") && h["COUNT"].size() != nf))
    throw Error("'" + path + "': the PCD header's FIELDS, SIZE, TYPE and COUNT disagree in length");
  std::size_t step = 0, points = 0;
  try {
    for (std::size_t k = 0; k < nf; ++k)
      step += std::stoul(h["SIZE"][k]) * (h.count("COUNT") ? std::stoul(h["COUNT"][k]) : 1);
    points = std::stoul(h["POINTS"][0]);
  } catch (...) {
    throw Error("'" + path + "': the PCD header has a non-numeric SIZE, COUNT or POINTS");
  }
  auto kind = h["DATA"][0];
  std::size_t size = static_cast<std::size_t>(fs::file_size(path));
  if (kind == "binary" && size < header_bytes + points * step)
    throw Error("'" + path + "' is truncated: " + std::to_string(size - std::min(size, header_bytes)) + " of " +
                std::to_string(points * step) + " data bytes");
  if (kind == "binary_compressed" && points > 0) {
    uint32_t sizes[2] = {0, 0};
    in.read(reinterpret_cast<char*>(sizes), 8);
    if (!in || size < header_bytes + 8 + sizes[0])
      throw Error("'" + path + "' is truncated: the compressed data is shorter than its header says");
  }
  if (kind != "ascii" && kind != "binary" && kind != "binary_compressed")
    throw Error("'" + path + "': unknown PCD DATA kind '" + kind + "'");
}

void check_ply_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::getline(in, line);
  if (line.rfind("ply", 0) != 0) throw Error("'" + path + "' is not a PLY file (no 'ply' magic)");
  for (int n = 0; n < 200 && std::getline(in, line); ++n)
    if (line.rfind("end_header", 0) == 0) return;
  throw Error("'" + path + "' is not a valid PLY file (no end_header)");
}
}  // namespace

ReadResult read_cloud(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error("file '" + path + "' does not exist");
  if (!fs::is_regular_file(path, ec)) throw Error("'" + path + "' is not a file");
  if (fs::file_size(path, ec) == 0) throw Error("file '" + path + "' is empty");
  auto ext = fs::path(path).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(c));
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // we report errors ourselves
  pcl::PCLPointCloud2 c2;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orient;
  int rc = -1;
  try {
    if (ext == ".pcd") {
      check_pcd_header(path);
      pcl::PCDReader r;
      int version = 0;
      rc = r.read(path, c2, origin, orient, version);
    } else if (ext == ".ply") {
      check_ply_header(path);
      pcl::PLYReader r;
      int version = 0;
      rc = r.read(path, c2, origin, orient, version);
    } else {
      throw Error("'" + path + "': unknown cloud format '" + ext + "' (expected .pcd or .ply)");
    }
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error("cannot read '" + path + "': " + e.what());
  }
  if (rc < 0) throw Error("cannot read '" + path + "': the file is truncated or corrupt (PCL reader error " + std::to_string(rc) + ")");
  std::size_t n = static_cast<std::size_t>(c2.width) * c2.height;
  if (c2.data.size() < n * c2.point_step)
    throw Error("cannot read '" + path + "': the file is truncated (" + std::to_string(c2.data.size()) + " of " +
                std::to_string(n * c2.point_step) + " data bytes)");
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
  ReadResult r;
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
