// Bad input (issue #14): a seeded mutation fuzzer over small valid PCD/PLY files, NYU
// sidecars and scene lists, each mutation read with ctx3d::cloudio::read_cloud and through
// scene.read; and the regression cases the issue names (a header lying about 2e9 points,
// a PLY claiming 1e9 vertices, NaN/Inf points, wrong field types, empty files) plus the
// header layouts on which PCL's readers write out of bounds.
//
// What every case must do: not crash, finish within kCaseSeconds (a hang detector, not a
// benchmark), and, when it fails, fail with a ctx3d::Error whose message names the file.
// The last case ([mesh]) holds the PLY headers on which PCL's reader aborts when scene.read
// samples a mesh (plugins/reader/mesh.cpp), which must check the header first too.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>
#include <random>

#include <pcl/io/pcd_io.h>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"

// The header checks live in the plugins' static helper library, which the test
// executables do not link; compiled in here (the plugins keep their own copy, hidden).
#include "../plugins/common/cloud_io.cpp"

namespace fuzz {

using Clock = std::chrono::steady_clock;
constexpr double kCaseSeconds = 2.0;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
void spit(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// 40 points on three labelled surfaces, with colours.
ctx3d::Cloud base_cloud() {
  ctx3d::Cloud c;
  for (int i = 0; i < 40; ++i) {
    pcl::PointXYZRGBL p;
    p.x = 0.05f * (i % 8);
    p.y = 0.1f * (i / 8);
    p.z = i < 16 ? 0.f : 0.25f + 0.01f * i;
    p.rgba = 0xff000000u | (static_cast<uint32_t>(i * 6) << 16) | (static_cast<uint32_t>(255 - i) << 8) | 0x40u;
    p.label = 1 + static_cast<uint32_t>(i % 3);
    c.push_back(p);
  }
  return c;
}

enum Base { PcdAscii, PcdBinary, PcdCompressed, PlyAscii, PlyAsciiFaces, PlyBinary, PlyBinaryFaces, kBases };
const char* base_name(int b) {
  static const char* n[] = {"pcd_ascii", "pcd_binary", "pcd_compressed", "ply_ascii", "ply_ascii_faces", "ply_binary", "ply_binary_faces"};
  return n[b];
}
bool is_ply(int b) { return b >= PlyAscii; }
bool is_binary_ply(int b) { return b == PlyBinary || b == PlyBinaryFaces; }
bool has_faces(int b) { return b == PlyAsciiFaces || b == PlyBinaryFaces; }

// The file's bytes for a base format (PCD through PCL's writers, PLY by hand).
std::string write_base(const TempDir& t, int base, const ctx3d::Cloud& c) {
  if (!is_ply(base)) {
    auto p = t / "base.pcd";
    int rc = base == PcdAscii ? pcl::io::savePCDFileASCII(p, c)
             : base == PcdBinary ? pcl::io::savePCDFileBinary(p, c)
                                 : pcl::io::savePCDFileBinaryCompressed(p, c);
    REQUIRE(rc == 0);
    return slurp(p);
  }
  bool faces = base == PlyAsciiFaces || base == PlyBinaryFaces, binary = is_binary_ply(base);
  std::size_t nf = faces ? c.size() - 2 : 0;
  std::ostringstream o;
  o << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\ncomment ctx3d fuzz base\nelement vertex "
    << c.size() << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
    << "property uchar blue\nproperty uint label\n";
  if (faces) o << "element face " << nf << "\nproperty list uchar int vertex_indices\n";
  o << "end_header\n";
  for (auto& p : c) {
    uint8_t rgb[3] = {static_cast<uint8_t>(p.rgba >> 16), static_cast<uint8_t>(p.rgba >> 8), static_cast<uint8_t>(p.rgba)};
    uint32_t label = p.label;
    if (binary) {
      o.write(reinterpret_cast<const char*>(&p.x), 4);
      o.write(reinterpret_cast<const char*>(&p.y), 4);
      o.write(reinterpret_cast<const char*>(&p.z), 4);
      o.write(reinterpret_cast<const char*>(rgb), 3);
      o.write(reinterpret_cast<const char*>(&label), 4);
    } else {
      o << p.x << " " << p.y << " " << p.z << " " << int(rgb[0]) << " " << int(rgb[1]) << " " << int(rgb[2]) << " " << label << "\n";
    }
  }
  for (std::size_t f = 0; f < nf; ++f) {
    int32_t idx[3] = {static_cast<int32_t>(f), static_cast<int32_t>(f + 1), static_cast<int32_t>(f + 2)};
    if (binary) {
      uint8_t n = 3;
      o.write(reinterpret_cast<const char*>(&n), 1);
      o.write(reinterpret_cast<const char*>(idx), 12);
    } else {
      o << "3 " << idx[0] << " " << idx[1] << " " << idx[2] << "\n";
    }
  }
  return o.str();
}

// Where the header ends (the data begins); npos when it cannot be found.
std::size_t header_end(const std::string& b, bool ply) {
  if (ply) {
    auto e = b.find("end_header\n");
    return e == std::string::npos ? e : e + 11;
  }
  auto d = b.find("\nDATA ");
  if (d == std::string::npos) return d;
  auto nl = b.find('\n', d + 1);
  return nl == std::string::npos ? b.size() : nl + 1;
}

struct Span {
  std::size_t at, len;
};
// Header lines as spans (without the newline).
std::vector<Span> header_lines(const std::string& b, std::size_t end) {
  std::vector<Span> out;
  for (std::size_t a = 0; a < end;) {
    auto nl = b.find('\n', a);
    if (nl == std::string::npos || nl >= end) nl = end;
    out.push_back({a, nl - a});
    a = nl + 1;
  }
  return out;
}
// Whitespace-separated tokens of [at, at+len) after the first one (the key).
std::vector<Span> value_tokens(const std::string& b, Span line) {
  std::vector<Span> out;
  std::size_t i = line.at, e = line.at + line.len;
  bool first = true;
  while (i < e) {
    while (i < e && (b[i] == ' ' || b[i] == '\t' || b[i] == '\r')) ++i;
    std::size_t s = i;
    while (i < e && b[i] != ' ' && b[i] != '\t' && b[i] != '\r') ++i;
    if (i > s) {
      if (!first) out.push_back({s, i - s});
      first = false;
    }
  }
  return out;
}
bool starts(const std::string& b, Span l, const char* key) { return b.compare(l.at, std::strlen(key), key) == 0; }

class Mutator {
 public:
  explicit Mutator(uint32_t seed) : rng_(seed) {}
  std::size_t pick(std::size_t n) { return n ? rng_() % n : 0; }
  template <class T>
  const T& one_of(const std::vector<T>& v) { return v[pick(v.size())]; }

  // Numbers a header can lie with.
  std::string lie(const std::string& was) {
    static const std::vector<std::string> lies = {"0", "1", "-1", "-40", "2000000000", "2147483647", "2147483648",
                                                  "4294967296", "4294967297", "18446744073709551617",
                                                  "99999999999999999999999", "abc", "1e9", "0x10", "nan", "40.5", "+40", "4 0"};
    if (pick(4) == 0) {
      long long v = std::atoll(was.c_str());
      return std::to_string(one_of(std::vector<long long>{v + 1, v - 1, v * 2, v / 2, v * 1000}));
    }
    return one_of(lies);
  }

  // One mutation of a file's bytes; what it did goes into what.
  std::string mutate(const std::string& in, bool ply, bool binary_ply, std::string& what) {
    std::string b = in;
    std::size_t hend = header_end(b, ply);
    if (hend == std::string::npos) hend = std::min<std::size_t>(b.size(), 200);
    auto lines = header_lines(b, hend);
    switch (pick(11)) {
      case 0: {  // truncate anywhere, mostly inside the data
        std::size_t at = pick(2) ? hend + pick(b.size() - hend + 1) : pick(b.size() + 1);
        what = "truncate at " + std::to_string(at);
        b.resize(std::min(at, b.size()));
        break;
      }
      case 1: {  // flip bits
        std::size_t n = 1 + pick(8);
        what = "flip " + std::to_string(n) + " bits";
        for (std::size_t k = 0; k < n && !b.empty(); ++k) b[pick(b.size())] ^= static_cast<char>(1u << pick(8));
        break;
      }
      case 2: {  // replace bytes, in the header or the data
        std::size_t n = 1 + pick(16);
        bool head = pick(3) == 0;
        what = "replace " + std::to_string(n) + (head ? " header" : " data") + " bytes";
        for (std::size_t k = 0; k < n && !b.empty(); ++k) {
          std::size_t at = head ? pick(hend) : hend + pick(b.size() > hend ? b.size() - hend : 1);
          if (at < b.size()) b[at] = static_cast<char>(rng_());
        }
        break;
      }
      case 3:
      case 4: {  // lie in a header number (POINTS/WIDTH/HEIGHT/SIZE/COUNT, element counts)
        std::vector<Span> nums;
        for (auto l : lines) {
          bool numeric = ply ? starts(b, l, "element")
                             : starts(b, l, "POINTS") || starts(b, l, "WIDTH") || starts(b, l, "HEIGHT") ||
                                   starts(b, l, "SIZE") || starts(b, l, "COUNT");
          if (!numeric) continue;
          auto v = value_tokens(b, l);
          if (ply && v.size() == 2) nums.push_back(v[1]);
          if (!ply)
            for (auto s : v) nums.push_back(s);
        }
        if (nums.empty()) { what = "no header number"; break; }
        Span s = one_of(nums);
        std::string was = b.substr(s.at, s.len), now = lie(was);
        what = "header number " + was + " -> '" + now + "'";
        b.replace(s.at, s.len, now);
        break;
      }
      case 5: {  // swap TYPE / SIZE values, PLY property types
        std::vector<Span> cand;
        for (auto l : lines) {
          if (ply ? starts(b, l, "property") : starts(b, l, "TYPE") || starts(b, l, "SIZE")) {
            auto v = value_tokens(b, l);
            if (ply && !v.empty()) cand.push_back(v[0].len == 4 && b.compare(v[0].at, 4, "list") == 0 && v.size() > 2 ? v[1 + pick(2)] : v[0]);
            if (!ply)
              for (auto s : v) cand.push_back(s);
          }
        }
        if (cand.empty()) { what = "no type"; break; }
        Span s = one_of(cand);
        static const std::vector<std::string> pcd_types = {"F", "U", "I", "X", "f", "FF", "1", "2", "3", "4", "8", "16", "0", "-4"};
        static const std::vector<std::string> ply_types = {"float", "double", "uchar", "char", "int", "uint", "short",
                                                           "ushort", "int64", "list", "foo", "float32", "uint8"};
        std::string was = b.substr(s.at, s.len), now = one_of(ply ? ply_types : pcd_types);
        what = "type " + was + " -> " + now;
        b.replace(s.at, s.len, now);
        break;
      }
      case 6: {  // NaN / Inf text in an ascii file's data (binary: NaN / Inf bits)
        static const std::vector<std::string> words = {"nan", "NaN", "inf", "-inf", "1e39", "-nan", "+inf", "infinity"};
        if (binary_ply || (!ply && b.find("DATA ascii") == std::string::npos)) {
          float v = pick(2) ? std::numeric_limits<float>::quiet_NaN() : (pick(2) ? 1 : -1) * std::numeric_limits<float>::infinity();
          std::size_t step = ply ? 19 : 0;
          if (!ply || b.size() < hend + step) { what = "no binary coordinate"; break; }  // PCD binary: regenerated instead
          std::size_t at = hend + step * pick((b.size() - hend) / step) + 4 * pick(3);
          if (at + 4 > b.size()) { what = "no binary coordinate"; break; }
          std::memcpy(&b[at], &v, 4);
          what = "binary " + std::to_string(v) + " at " + std::to_string(at);
          break;
        }
        std::vector<Span> toks;
        for (std::size_t i = hend; i < b.size();) {
          while (i < b.size() && std::isspace(static_cast<unsigned char>(b[i]))) ++i;
          std::size_t s = i;
          while (i < b.size() && !std::isspace(static_cast<unsigned char>(b[i]))) ++i;
          if (i > s) toks.push_back({s, i - s});
        }
        if (toks.empty()) { what = "no data token"; break; }
        std::size_t n = 1 + pick(4);
        what = "ascii words";
        for (std::size_t k = 0; k < n; ++k) {
          // Later tokens first so earlier spans stay valid: replace from the back.
          Span s = toks[toks.size() - 1 - pick(toks.size())];
          toks.erase(std::remove_if(toks.begin(), toks.end(), [&](Span x) { return x.at >= s.at; }), toks.end());
          std::string w = one_of(words);
          b.replace(s.at, s.len, w);
          what += " " + w;
          if (toks.empty()) break;
        }
        break;
      }
      case 7: {  // empty, or header only
        if (pick(3) == 0) { what = "empty"; b.clear(); }
        else { what = "header only"; b.resize(std::min(hend, b.size())); }
        break;
      }
      case 8: {  // delete or duplicate a header line
        if (lines.size() < 2) { what = "no header line"; break; }
        Span l = lines[1 + pick(lines.size() - 1)];
        std::string text = b.substr(l.at, l.len + 1);
        if (pick(2)) { what = "delete header line '" + b.substr(l.at, l.len) + "'"; b.erase(l.at, l.len + 1); }
        else { what = "duplicate header line '" + b.substr(l.at, l.len) + "'"; b.insert(l.at, text); }
        break;
      }
      case 9: {  // insert garbage
        std::size_t n = 1 + pick(64), at = pick(b.size() + 1);
        std::string g;
        for (std::size_t k = 0; k < n; ++k) g += static_cast<char>(pick(3) ? rng_() : '\n');
        what = "insert " + std::to_string(n) + " garbage bytes at " + std::to_string(at);
        b.insert(at, g);
        break;
      }
      default: {  // two mutations at once
        std::string a, c;
        b = mutate(b, ply, binary_ply, a);
        b = mutate(b, ply, binary_ply, c);
        what = a + " + " + c;
        break;
      }
    }
    return b;
  }

  // One mutation of a text file (sidecar, scene list): tokens, lines, bytes.
  std::string mutate_text(const std::string& in, std::string& what) {
    std::string b = in;
    std::vector<Span> lines = header_lines(b, b.size());
    std::vector<Span> toks;
    for (auto l : lines) {
      std::size_t i = l.at, e = l.at + l.len;
      while (i < e) {
        while (i < e && b[i] == ' ') ++i;
        std::size_t s = i;
        while (i < e && b[i] != ' ') ++i;
        if (i > s) toks.push_back({s, i - s});
      }
    }
    static const std::vector<std::string> added = {
        "label 99999999999 huge", "label -1 negative", "label 0 zero", "label abc name", "label 4", "label 2", "scene_type",
        "label 1 floor again", "\x01\x02 binary", "nope.pcd", "s0.pcd id=", "s0.pcd labels=bogus", "s0.pcd room= pose=missing.txt",
        "s0.pcd annotations=missing.txt", ".", "/", "s0.pcd id=scene0", "s2.pcd id=scene0", "s0.pcd pose=s2.pcd", "room=x"};
    switch (pick(8)) {
      case 0: {
        std::size_t at = pick(b.size() + 1);
        what = "truncate at " + std::to_string(at);
        b.resize(at);
        break;
      }
      case 1: {
        std::size_t n = 1 + pick(6);
        what = "flip " + std::to_string(n) + " bits";
        for (std::size_t k = 0; k < n && !b.empty(); ++k) b[pick(b.size())] ^= static_cast<char>(1u << pick(8));
        break;
      }
      case 2:
      case 3: {
        if (toks.empty()) { what = "no token"; break; }
        Span s = one_of(toks);
        std::string was = b.substr(s.at, s.len), now = pick(2) ? lie(was) : one_of(std::vector<std::string>{"", "=", "x=y", "#", "label", "nan", "../x.pcd"});
        what = "token '" + was + "' -> '" + now + "'";
        b.replace(s.at, s.len, now);
        break;
      }
      case 4: {
        if (lines.empty()) { what = "no line"; break; }
        Span l = one_of(lines);
        what = (pick(2) ? "delete" : "duplicate") + std::string(" line '") + b.substr(l.at, l.len) + "'";
        if (what[0] == 'd' && what[1] == 'e') b.erase(l.at, std::min(l.len + 1, b.size() - l.at));
        else b.insert(l.at, b.substr(l.at, l.len) + "\n");
        break;
      }
      case 5: {
        std::size_t n = 1 + pick(32), at = pick(b.size() + 1);
        std::string g;
        for (std::size_t k = 0; k < n; ++k) g += static_cast<char>(rng_());
        what = "insert " + std::to_string(n) + " garbage bytes";
        b.insert(at, g);
        break;
      }
      case 6: {
        std::string l = one_of(added);
        what = "add line '" + l + "'";
        b += l + "\n";
        break;
      }
      default:
        what = "empty";
        b.clear();
    }
    return b;
  }

  std::mt19937& rng() { return rng_; }

 private:
  std::mt19937 rng_;
};

// CTX3D_FUZZ_VERBOSE=1: each case's file and mutation before it is read (to find a crash).
// CTX3D_FUZZ_SEED / CTX3D_FUZZ_CASES: another seed, more cases (a longer local run; CI
// keeps the fixed ones).
bool verbose() { return std::getenv("CTX3D_FUZZ_VERBOSE") != nullptr; }
uint32_t seed_or(uint32_t fixed) {
  const char* s = std::getenv("CTX3D_FUZZ_SEED");
  return s ? static_cast<uint32_t>(std::strtoul(s, nullptr, 10)) : fixed;
}
int cases_or(int fixed) {
  const char* s = std::getenv("CTX3D_FUZZ_CASES");
  return s ? std::max(1, std::atoi(s)) : fixed;
}

std::string param(const std::string& k, const std::string& v) { return "<param name=\"" + k + "\" value=\"" + v + "\"/>"; }
// mesh: what scene.read does with a PLY that has faces ("sample" its surface, the default,
// or take its "vertices", which goes through read_cloud).
std::string read_graph(const std::string& path, const std::string& labels, const std::string& mesh) {
  return "<graph>\n<node id=\"read\" stage=\"scene.read\">" + param("path", path) + param("labels", labels) +
         param("mesh", mesh) + param("min_points", "1") + "</node>\n</graph>\n";
}

struct Outcome {
  bool ok = false;
  std::string error;
  double seconds = 0;
  std::size_t points = 0, dropped = 0, total = 0;
};

// read_cloud directly: only ctx3d::Error may come out.
Outcome read_direct(const std::string& path) {
  Outcome o;
  auto t0 = Clock::now();
  try {
    auto r = ctx3d::cloudio::read_cloud(path);
    o.ok = true;
    o.points = r.cloud->size();
    o.dropped = r.nan_dropped;
    o.total = r.total;
  } catch (const ctx3d::Error& e) {
    o.error = e.what();
  } catch (const std::exception& e) {
    o.error = std::string("NOT A ctx3d::Error: ") + e.what();
  }
  o.seconds = seconds_since(t0);
  return o;
}

// Through scene.read in a graph.
Outcome read_stage(const TempDir& t, const std::string& path, const std::string& labels = "auto",
                   const std::string& mesh = "sample") {
  Outcome o;
  auto t0 = Clock::now();
  auto g = run_graph_on(stage_registry(), t, read_graph(path, labels, mesh), "read.xml", {}, 1);
  o.seconds = seconds_since(t0);
  o.ok = g.res.ok;
  o.error = g.res.error;
  if (o.ok)
    for (std::size_t k = 0; k < g.count("read", "scenes"); ++k)
      if (auto s = g.get<ctx3d::Scene>("read", "scenes", k)) {
        o.points += s->cloud->size();
        o.dropped += std::stoull(s->info.at("nan_dropped"));
      }
  return o;
}

struct Tally {
  std::size_t cases = 0, read = 0, refused = 0;
  double slowest = 0;
  std::string slowest_case;
  void add(const Outcome& o, const std::string& name) {
    ++cases;
    (o.ok ? read : refused) += 1;
    if (o.seconds > slowest) { slowest = o.seconds; slowest_case = name; }
  }
};

// The checks every case must pass; names lists the files a failure may name.
void check(const Outcome& o, const std::string& how, const std::vector<std::string>& names, const std::string& what) {
  INFO(how << " of " << names[0] << " after '" << what << "': " << (o.ok ? "read" : o.error) << " in " << o.seconds << " s");
  CHECK(o.seconds < kCaseSeconds);
  CHECK(o.error.find("NOT A ctx3d::Error") == std::string::npos);
  if (!o.ok) {
    bool named = false;
    for (auto& n : names) named = named || o.error.find(n) != std::string::npos;
    CHECK(named);
  }
}

}  // namespace fuzz

using namespace fuzz;

TEST_CASE("mutated PCD and PLY files fail cleanly and quickly through read_cloud and scene.read", "[bad-input][fuzz]") {
  Mutator m(seed_or(20240614u));
  const ctx3d::Cloud cloud = base_cloud();
  TempDir bases;
  std::vector<std::string> base_bytes(kBases);
  for (int b = 0; b < kBases; ++b) base_bytes[b] = write_base(bases, b, cloud);
  Tally direct, stage;
  const int kCases = cases_or(280);
  for (int i = 0; i < kCases; ++i) {
    int b = static_cast<int>(m.pick(kBases));
    TempDir t;
    std::string what, bytes;
    if (m.pick(8) == 0) {
      // NaN / Inf coordinates written by the format's own writer.
      ctx3d::Cloud c = cloud;
      std::size_t bad = 1 + m.pick(c.size());
      std::vector<std::size_t> idx(c.size());
      for (std::size_t k = 0; k < idx.size(); ++k) idx[k] = k;
      std::shuffle(idx.begin(), idx.end(), m.rng());
      for (std::size_t k = 0; k < bad; ++k) {
        float v = m.pick(2) ? std::numeric_limits<float>::quiet_NaN() : (m.pick(2) ? 1 : -1) * std::numeric_limits<float>::infinity();
        (&c[idx[k]].x)[m.pick(3)] = v;
      }
      what = std::to_string(bad) + " NaN/Inf points";
      bytes = write_base(t, b, c);
      auto path = t / ("case" + std::to_string(i) + "_" + base_name(b) + (is_ply(b) ? ".ply" : ".pcd"));
      spit(path, bytes);
      auto d = read_direct(path);
      INFO(path << ": " << what << ": " << d.error);
      REQUIRE(d.ok);
      CHECK(d.dropped == bad);
      CHECK(d.points + d.dropped == cloud.size());
      auto s = read_stage(t, path, "auto", "vertices");
      if (bad == cloud.size()) {
        CHECK_FALSE(s.ok);
        CHECK(s.error.find("all 40 points are NaN") != std::string::npos);
      } else {
        INFO(s.error);
        CHECK(s.ok);
        CHECK(s.dropped == bad);
      }
      check(d, "read_cloud", {path}, what);
      check(s, "scene.read", {path}, what);
      direct.add(d, path);
      stage.add(s, path);
      continue;
    }
    bytes = m.mutate(base_bytes[b], is_ply(b), is_binary_ply(b), what);
    auto path = t / ("case" + std::to_string(i) + "_" + base_name(b) + (is_ply(b) ? ".ply" : ".pcd"));
    spit(path, bytes);
    INFO(path << " after '" << what << "'");  // shown if PCL aborts inside
    if (verbose()) std::cout << "fuzz: " << path << ": " << what << std::endl;
    auto d = read_direct(path);
    if (verbose()) std::cout << "  read_cloud: " << (d.ok ? "read" : d.error) << std::endl;
    check(d, "read_cloud", {path}, what);
    if (d.ok) CHECK(d.points + d.dropped == d.total);
    // PLYs with faces as their vertices (read_cloud); the mesh reader has its own case below.
    auto s = read_stage(t, path, "auto", "vertices");
    if (verbose()) std::cout << "  scene.read: " << (s.ok ? "read" : s.error) << std::endl;
    check(s, "scene.read", {path}, what);
    if (!d.ok) {
      INFO(path << " after '" << what << "': read_cloud refused it but scene.read read it");
      CHECK_FALSE(s.ok);
    }
    direct.add(d, path + " (" + what + ")");
    stage.add(s, path + " (" + what + ")");
  }
  std::cout << "fuzz: " << direct.cases << " mutated clouds: read_cloud read " << direct.read << ", refused " << direct.refused
            << ", slowest " << direct.slowest << " s (" << direct.slowest_case << "); scene.read read " << stage.read
            << ", refused " << stage.refused << ", slowest " << stage.slowest << " s\n";
  CHECK(direct.refused > 50);  // the mutations do reach the checks
  CHECK(direct.read > 20);     // and not everything is refused
}

TEST_CASE("mutated PLY meshes fail cleanly and quickly through scene.read's mesh reader", "[bad-input][fuzz]") {
  // scene.read samples the surface of a PLY with faces (mesh=sample, the default) with
  // its own PLY reading (plugins/reader/mesh.cpp): the same mutations must not crash it.
  Mutator m(seed_or(99u));
  const ctx3d::Cloud cloud = base_cloud();
  TempDir bases;
  const int faced[2] = {PlyAsciiFaces, PlyBinaryFaces};
  std::string base_bytes[2] = {write_base(bases, faced[0], cloud), write_base(bases, faced[1], cloud)};
  Tally tally;
  for (int i = 0, n = cases_or(60); i < n; ++i) {
    int k = static_cast<int>(m.pick(2)), b = faced[k];
    TempDir t;
    std::string what;
    std::string bytes = m.mutate(base_bytes[k], true, is_binary_ply(b), what);
    auto path = t / ("mesh" + std::to_string(i) + "_" + base_name(b) + ".ply");
    spit(path, bytes);
    INFO(path << " after '" << what << "'");  // shown if PCL aborts inside
    if (verbose()) std::cout << "fuzz: " << path << ": " << what << std::endl;
    auto s = read_stage(t, path, "auto", "sample");
    if (verbose()) std::cout << "  scene.read (mesh=sample): " << (s.ok ? "read" : s.error) << std::endl;
    check(s, "scene.read (mesh=sample)", {path}, what);
    tally.add(s, path + " (" + what + ")");
  }
  std::cout << "fuzz: " << tally.cases << " mutated meshes: scene.read read " << tally.read << ", refused " << tally.refused
            << ", slowest " << tally.slowest << " s\n";
}

TEST_CASE("mutated NYU sidecars and scene lists fail cleanly through scene.read", "[bad-input][fuzz]") {
  Mutator m(7u);
  const ctx3d::Cloud cloud = base_cloud();
  const std::string sidecar = "# NYU-style legend\nscene_type office\nsplit test\nlabel 0 unlabeled\nlabel 1 floor\nlabel 2 box\nlabel 3 wall\n";
  Tally tally;
  for (int i = 0; i < 40; ++i) {
    TempDir t;
    int b = static_cast<int>(m.pick(kBases));
    auto path = t / (std::string("scene_") + base_name(b) + (is_ply(b) ? ".ply" : ".pcd"));
    spit(path, write_base(t, b, cloud));
    std::string what;
    std::string side = m.mutate_text(sidecar, what);
    spit(t / (std::string("scene_") + base_name(b) + ".txt"), side);
    auto s = read_stage(t, path, m.pick(2) ? "auto" : "nyu", "vertices");
    check(s, "scene.read (sidecar)", {path, t / (std::string("scene_") + base_name(b) + ".txt")}, what);
    tally.add(s, path);
  }
  for (int i = 0; i < 40; ++i) {
    TempDir t;
    std::vector<std::string> names;
    std::string list = "# scenes\n";
    for (int b : {PcdAscii, PcdCompressed, PlyAscii, PlyBinary}) {
      auto file = std::string("s") + std::to_string(b) + (is_ply(b) ? ".ply" : ".pcd");
      auto bytes = write_base(t, b, cloud);
      std::string what;
      if (m.pick(3) == 0) bytes = m.mutate(bytes, is_ply(b), is_binary_ply(b), what);
      spit(t / file, bytes);
      names.push_back(t / file);
      list += file + " room=office id=scene" + std::to_string(b) + (b == PcdCompressed ? " labels=raw" : "") + "\n";
    }
    std::string what;
    std::string mutated = m.mutate_text(list, what);
    auto lpath = t / "scenes.txt";
    spit(lpath, mutated);
    names.insert(names.begin(), lpath);
    names.push_back(t.path.string() + "/");  // a mutated path names a file in the list's folder
    auto s = read_stage(t, lpath);
    check(s, "scene.read (scene list)", names, what);
    tally.add(s, lpath);
  }
  std::cout << "fuzz: " << tally.cases << " mutated sidecars and scene lists: scene.read read " << tally.read << ", refused "
            << tally.refused << ", slowest " << tally.slowest << " s\n";
}

// ---- regression cases ----

namespace {
std::string pcd_header(const std::string& fields, const std::string& size, const std::string& type, const std::string& count,
                       const std::string& width, const std::string& points, const std::string& data) {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " + size + "\nTYPE " + type + "\nCOUNT " + count + "\nWIDTH " +
         width + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + points + "\nDATA " + data + "\n";
}
std::string xyz_header(const std::string& points, const std::string& data) {
  return pcd_header("x y z", "4 4 4", "F F F", "1 1 1", points, points, data);
}
// read_cloud must refuse the file within the time, naming it and saying what.
std::string refused(const std::string& path, double within = 1.0, double* took = nullptr) {
  auto d = read_direct(path);
  if (took) *took = d.seconds;
  INFO(path << ": " << (d.ok ? "read" : d.error) << " in " << d.seconds << " s");
  CHECK_FALSE(d.ok);
  CHECK(d.error.find(path) != std::string::npos);
  CHECK(d.error.find("NOT A ctx3d::Error") == std::string::npos);
  CHECK(d.seconds < within);
  return d.error;
}
}  // namespace

TEST_CASE("a PCD header claiming 2,000,000,000 points with one line fails at once", "[bad-input]") {
  TempDir t;
  auto ascii = t.file("lie_ascii.pcd", xyz_header("2000000000", "ascii") + "0.1 0.2 0.3\n");
  double took = 0;
  auto e = refused(ascii, 1.0, &took);
  CHECK(e.find("header claims 2000000000 points") != std::string::npos);
  CHECK(e.find("at most 12 bytes of data") != std::string::npos);
  auto s = read_stage(t, ascii);
  CHECK_FALSE(s.ok);
  CHECK(s.error.find(ascii) != std::string::npos);
  CHECK(s.seconds < 1.0);
  std::cout << "fuzz: the 2e9-point header refused in " << took << " s (read_cloud), " << s.seconds << " s (scene.read): " << e << "\n";
  // The same lie with enough bytes but too few lines.
  auto lines = t.file("lie_lines.pcd", xyz_header("5", "ascii") + "0.1 0.2 0.3 0.4 0.5 0.6 0.7 0.8 0.9 1.0 1.1 1.2 1.3 1.4 1.5 1.6\n");
  CHECK(refused(lines).find("the data has 1 line") != std::string::npos);
  // Binary: 12 bytes for 2e9 points.
  float xyz[3] = {0.1f, 0.2f, 0.3f};
  auto binary = t / "lie_binary.pcd";
  spit(binary, xyz_header("2000000000", "binary") + std::string(reinterpret_cast<char*>(xyz), 12));
  CHECK(refused(binary).find("truncated") != std::string::npos);
  // binary_compressed: the prefix's uncompressed size is checked against POINTS x 12.
  ctx3d::Cloud one;
  one.push_back(pcl::PointXYZRGBL());
  auto good = t / "one.pcd";
  REQUIRE(pcl::io::savePCDFileBinaryCompressed(good, one) == 0);
  std::string bytes = slurp(good);
  auto pos = bytes.find("POINTS 1\n");
  REQUIRE(pos != std::string::npos);
  std::string lied = bytes;
  lied.replace(pos, 9, "POINTS 2000000000\n");
  auto w = lied.find("WIDTH 1\n");
  lied.replace(w, 8, "WIDTH 2000000000\n");
  auto compressed = t / "lie_compressed.pcd";
  spit(compressed, lied);
  refused(compressed);
}

TEST_CASE("binary_compressed blocks that disagree with the header are refused before PCL unpacks them", "[bad-input]") {
  TempDir t;
  ctx3d::Cloud c = base_cloud();
  auto good = t / "good.pcd";
  REQUIRE(pcl::io::savePCDFileBinaryCompressed(good, c) == 0);
  std::string bytes = slurp(good);
  std::size_t h = header_end(bytes, false);
  REQUIRE(h + 8 <= bytes.size());
  uint32_t sizes[2];
  std::memcpy(sizes, &bytes[h], 8);
  {  // PCL resizes to the smaller uncompressed size and then unpacks every point into it.
    std::string b = bytes;
    uint32_t smaller = sizes[1] / 2;
    std::memcpy(&b[h + 4], &smaller, 4);
    auto p = t / "small_uncompressed.pcd";
    spit(p, b);
    CHECK(refused(p).find("uncompressed size is " + std::to_string(smaller)) != std::string::npos);
  }
  {
    std::string b = bytes;
    uint32_t larger = sizes[0] + 1000;
    std::memcpy(&b[h], &larger, 4);
    auto p = t / "long_compressed.pcd";
    spit(p, b);
    CHECK(refused(p).find("truncated") != std::string::npos);
  }
  {
    auto p = t / "no_prefix.pcd";
    spit(p, bytes.substr(0, h + 5));
    CHECK(refused(p).find("8-byte size prefix") != std::string::npos);
  }
}

TEST_CASE("a PLY claiming 1,000,000,000 vertices with one vertex fails at once", "[bad-input]") {
  TempDir t;
  std::string head = "ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  auto ascii = t.file("lie.ply", head + "0.1 0.2 0.3\n");
  auto e = refused(ascii);
  CHECK(e.find("header claims 1000000000 vertices") != std::string::npos);
  auto s = read_stage(t, ascii);
  CHECK_FALSE(s.ok);
  CHECK(s.error.find(ascii) != std::string::npos);
  CHECK(s.seconds < 1.0);
  float xyz[3] = {0.1f, 0.2f, 0.3f};
  for (const char* fmt : {"binary_little_endian", "binary_big_endian"}) {
    auto p = t / (std::string("lie_") + fmt + ".ply");
    std::string h = head;
    h.replace(h.find("ascii"), 5, fmt);
    spit(p, h + std::string(reinterpret_cast<char*>(xyz), 12));
    CHECK(refused(p).find("1000000000 vertices (12 bytes each), the file holds at most 12 bytes") != std::string::npos);
  }
  // Faces count too: 3 vertices and a billion faces.
  auto faces = t.file("lie_faces.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                                       "element face 1000000000\nproperty list uchar int vertex_indices\nend_header\n"
                                       "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  CHECK(refused(faces).find("1000000000 faces") != std::string::npos);
  // Element counts that are no numbers.
  int k = 0;
  for (std::string n : {"-1", "abc", "1e9", "99999999999999999999"}) {
    auto p = t.file("count_" + std::to_string(k++) + ".ply", "ply\nformat ascii 1.0\nelement vertex " + n +
                                                                     "\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n");
    refused(p);
  }
}

TEST_CASE("NaN and Inf points are dropped and counted, and all NaN is an error naming the file", "[bad-input]") {
  TempDir t;
  auto some = t.file("some_nan.pcd", xyz_header("5", "ascii") + "0 0 0\nnan 1 1\n1 inf 1\n1 1 -inf\n2 2 2\n");
  auto d = read_direct(some);
  INFO(d.error);
  REQUIRE(d.ok);
  CHECK(d.total == 5);
  CHECK(d.dropped == 3);
  CHECK(d.points == 2);
  auto s = read_stage(t, some);
  INFO(s.error);
  REQUIRE(s.ok);
  CHECK(s.dropped == 3);
  auto all = t.file("all_nan.pcd", xyz_header("3", "ascii") + "nan nan nan\nnan 0 0\n0 0 inf\n");
  auto a = read_stage(t, all);
  CHECK_FALSE(a.ok);
  CHECK(a.error.find(all) != std::string::npos);
  CHECK(a.error.find("all 3 points are NaN") != std::string::npos);
  // The same in a binary PLY.
  float v[6] = {std::numeric_limits<float>::quiet_NaN(), 0, 0, 1, 2, 3};
  auto ply = t / "nan.ply";
  spit(ply, "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n" +
                std::string(reinterpret_cast<char*>(v), 24));
  auto p = read_direct(ply);
  INFO(p.error);
  REQUIRE(p.ok);
  CHECK(p.dropped == 1);
  CHECK(p.points == 1);
}

TEST_CASE("wrong field types and impossible SIZE/TYPE/COUNT are refused before PCL reads", "[bad-input]") {
  TempDir t;
  CHECK(refused(t.file("x_uint8.pcd", pcd_header("x y z", "1 4 4", "U F F", "1 1 1", "1", "1", "ascii") + "1 0 0\n"))
            .find("field 'x' is U 1") != std::string::npos);
  CHECK(refused(t.file("x_double.pcd", pcd_header("x y z", "8 4 4", "F F F", "1 1 1", "1", "1", "ascii") + "1 0 0\n"))
            .find("field 'x' is F 8") != std::string::npos);
  CHECK(refused(t.file("x_uchar.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty uchar x\nproperty float y\nproperty float z\nend_header\n1 0 0\n"))
            .find("field 'x' is uchar") != std::string::npos);
  CHECK(refused(t.file("f2.pcd", pcd_header("x y z", "4 2 4", "F F F", "1 1 1", "1", "1", "ascii") + "1 0 0\n"))
            .find("TYPE F and SIZE 2") != std::string::npos);
  CHECK(refused(t.file("u3.pcd", pcd_header("x y z l", "4 4 4 3", "F F F U", "1 1 1 1", "1", "1", "ascii") + "1 0 0 1\n"))
            .find("TYPE U and SIZE 3") != std::string::npos);
  CHECK(refused(t.file("type_x.pcd", pcd_header("x y z", "4 4 4", "F X F", "1 1 1", "1", "1", "ascii") + "1 0 0\n"))
            .find("TYPE X") != std::string::npos);
  CHECK(refused(t.file("count0.pcd", pcd_header("x y z", "4 4 4", "F F F", "1 0 1", "1", "1", "ascii") + "1 0\n"))
            .find("COUNT 0") != std::string::npos);
  CHECK(refused(t.file("rgb_u1.pcd", pcd_header("x y z rgb", "4 4 4 1", "F F F U", "1 1 1 1", "1", "1", "ascii") + "1 0 0 7\n"))
            .find("field 'rgb'") != std::string::npos);
  CHECK(refused(t.file("label_f8.pcd", pcd_header("x y z label", "4 4 4 8", "F F F F", "1 1 1 1", "1", "1", "ascii") + "1 0 0 7\n"))
            .find("FLOAT64") != std::string::npos);
  CHECK(refused(t.file("lengths.pcd", pcd_header("x y z", "4 4", "F F F", "1 1 1", "1", "1", "ascii") + "1 0 0\n"))
            .find("disagree in length") != std::string::npos);
  CHECK(refused(t.file("wh.pcd", pcd_header("x y z", "4 4 4", "F F F", "1 1 1", "3", "2", "ascii") + "1 0 0\n1 0 0\n"))
            .find("WIDTH x HEIGHT") != std::string::npos);
  CHECK(refused(t.file("negative.pcd", xyz_header("-2", "ascii") + "1 0 0\n")).find("not a whole number") != std::string::npos);
  CHECK(refused(t.file("huge.pcd", xyz_header("4294967296", "ascii") + "1 0 0\n")).find("more than ctx3d reads") != std::string::npos);
  CHECK(refused(t.file("abc.pcd", xyz_header("abc", "ascii") + "1 0 0\n")).find("'abc'") != std::string::npos);
  CHECK(refused(t.file("kind.pcd", xyz_header("1", "binary_lzma") + "1 0 0\n")).find("DATA kind") != std::string::npos);
  CHECK(refused(t.file("viewpoint.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0\nPOINTS 1\nDATA ascii\n1 0 0\n"))
            .find("VIEWPOINT") != std::string::npos);
  CHECK(refused(t.file("order.pcd", "FIELDS x y z\nTYPE F F F\nSIZE 4 4 4\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 0 0\n"))
            .find("before SIZE") != std::string::npos);
  CHECK(refused(t.file("unknown_key.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nPOINTZ 1\nDATA ascii\n1 0 0\n"))
            .find("unexpected header line") != std::string::npos);
}

TEST_CASE("empty, header-only and foreign files are refused naming the file", "[bad-input]") {
  TempDir t;
  for (const char* name : {"empty.pcd", "empty.ply"}) {
    auto p = t.file(name, "");
    CHECK(refused(p).find("is empty") != std::string::npos);
    auto s = read_stage(t, p);
    CHECK_FALSE(s.ok);
    CHECK(s.error.find(p) != std::string::npos);
  }
  CHECK(refused(t.file("header_only.pcd", xyz_header("10", "ascii"))).find("10 points") != std::string::npos);
  CHECK(refused(t.file("header_only_bin.pcd", xyz_header("10", "binary"))).find("truncated") != std::string::npos);
  CHECK(refused(t.file("header_only.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\nproperty float z\nend_header\n"))
            .find("10 vertices") != std::string::npos);
  CHECK(refused(t.file("text.pcd", "hello world\n")).find("not a PCD file") != std::string::npos);
  CHECK(refused(t.file("text.ply", "hello world\n")).find("no 'ply' magic") != std::string::npos);
  CHECK(refused(t.file("middle.ply", "ply\nformat binary_middle_endian 1.0\nelement vertex 0\nproperty float x\nend_header\n"))
            .find("format line") != std::string::npos);
  CHECK(refused(t.file("no_end.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n")).find("no end_header") != std::string::npos);
  CHECK(refused(t.file("no_xyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n"))
            .find("no property z") != std::string::npos);
  std::string binary_garbage(5000, '\0');
  for (std::size_t k = 0; k < binary_garbage.size(); ++k) binary_garbage[k] = static_cast<char>(k * 7919 % 251);
  CHECK(refused(t.file("garbage.pcd", binary_garbage)).find("not a PCD file") != std::string::npos);
  auto s = read_stage(t, t / "missing.pcd");
  CHECK_FALSE(s.ok);
  CHECK(s.error.find(t / "missing.pcd") != std::string::npos);
  // Zero points is a valid, empty cloud: scene.read says so.
  auto zero = t.file("zero.pcd", xyz_header("0", "ascii"));
  auto z = read_direct(zero);
  CHECK(z.ok);
  CHECK(z.total == 0);
  auto zs = read_stage(t, zero);
  CHECK_FALSE(zs.ok);
  CHECK(zs.error.find("the cloud is empty") != std::string::npos);
}

TEST_CASE("PLY vertex layouts PCL's reader writes out of bounds on are refused", "[bad-input]") {
  TempDir t;
  const std::string head = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n";
  auto file = [&](const std::string& name, const std::string& props, std::size_t record) {
    auto p = t / name;
    spit(p, head + props + "end_header\n" + std::string(2 * record, '\0'));
    return p;
  };
  // alpha with no colour before it (PCL dereferences a missing rgb field)
  CHECK(refused(file("alpha.ply", "property uchar alpha\n", 13)).find("'alpha'") != std::string::npos);
  // blue without red, colours apart or out of order (PCL writes 4 bytes per blue it never reserved)
  CHECK(refused(file("blue.ply", "property uchar blue\n", 13)).find("'blue'") != std::string::npos);
  CHECK(refused(file("apart.ply", "property uchar red\nproperty float w\nproperty uchar green\nproperty uchar blue\n", 19)).find("'red'") != std::string::npos);
  // a list on vertices (PCL sizes it by the first vertex)
  CHECK(refused(file("list.ply", "property list uchar float w\n", 13)).find("is a list") != std::string::npos);
  // obj_info num_cols x num_rows other than the vertex count (PCL sizes its buffer by it)
  {
    auto p = t / "objinfo.ply";
    spit(p, "ply\nformat binary_little_endian 1.0\nobj_info num_cols 1\nobj_info num_rows 1\nelement vertex 2\n"
            "property float x\nproperty float y\nproperty float z\nend_header\n" + std::string(24, '\0'));
    CHECK(refused(p).find("num_cols x num_rows") != std::string::npos);
  }
  // two vertex elements (PCL appends the second's vertices past the first's buffer)
  {
    auto p = t / "two_vertex.ply";
    spit(p, head + "element vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n" + std::string(48, '\0'));
    CHECK(refused(p).find("two 'vertex' elements") != std::string::npos);
  }
  // range_grid indices are trusted by PCL
  {
    auto p = t / "range_grid.ply";
    spit(p, head + "element range_grid 1\nproperty list uchar int vertex_indices\nend_header\n" + std::string(24, '\0') +
                std::string("\x01\xff\xff\xff\x7f", 5));
    CHECK(refused(p).find("range_grid") != std::string::npos);
  }
  // A good layout with colour and alpha reads, its colours intact.
  {
    auto p = t / "rgba.ply";
    std::string rec;
    float xyz[3] = {1, 2, 3};
    uint8_t rgba[4] = {10, 20, 30, 255};
    for (int k = 0; k < 2; ++k) rec += std::string(reinterpret_cast<char*>(xyz), 12) + std::string(reinterpret_cast<char*>(rgba), 4);
    spit(p, head + "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\nend_header\n" + rec);
    auto r = ctx3d::cloudio::read_cloud(p);
    REQUIRE(r.cloud->size() == 2);
    CHECK(r.has_rgb);
    CHECK((r.cloud->at(1).rgba & 0xffffffu) == 0x0a141eu);
  }
}

TEST_CASE("the valid base files and the real scans pass the checks unchanged", "[bad-input]") {
  TempDir t;
  const ctx3d::Cloud c = base_cloud();
  for (int b = 0; b < kBases; ++b) {
    auto p = t / (std::string(base_name(b)) + (is_ply(b) ? ".ply" : ".pcd"));
    spit(p, write_base(t, b, c));
    auto d = read_direct(p);
    INFO(p << ": " << d.error);
    REQUIRE(d.ok);
    auto r = ctx3d::cloudio::read_cloud(p);
    REQUIRE(r.cloud->size() == c.size());
    for (std::size_t k = 0; k < c.size(); ++k) {
      CHECK(r.cloud->at(k).x == Approx(c[k].x));
      CHECK(r.cloud->at(k).z == Approx(c[k].z));
      CHECK(r.cloud->at(k).label == c[k].label);
      CHECK((r.cloud->at(k).rgba & 0xffffffu) == (c[k].rgba & 0xffffffu));
    }
  }
  // An organised cloud keeps its WIDTH x HEIGHT.
  ctx3d::Cloud org = c;
  org.width = 8;
  org.height = 5;
  auto op = t / "organised.pcd";
  REQUIRE(pcl::io::savePCDFileBinaryCompressed(op, org) == 0);
  auto r = ctx3d::cloudio::read_cloud(op);
  CHECK(r.width == 8);
  CHECK(r.height == 5);
  // Every scan in the shared data passes check_cloud_header.
  std::size_t n = 0;
  std::error_code ec;
  if (fs::is_directory(shared_data(""), ec))
    for (auto& e : fs::recursive_directory_iterator(shared_data(""))) {
      auto ext = e.path().extension().string();
      if (ext != ".pcd" && ext != ".ply") continue;
      INFO(e.path().string());
      CHECK_NOTHROW(ctx3d::cloudio::check_cloud_header(e.path().string()));
      ++n;
    }
  std::cout << "fuzz: " << n << " shared scans pass check_cloud_header\n";
}

// Last: until plugins/reader/mesh.cpp checks the header before PCL, PCL aborts here.
TEST_CASE("scene.read's mesh reader refuses the PLY headers on which PCL aborts", "[bad-input][mesh]") {
  // Both found by the mesh fuzz above (as mutations of the face PLYs): PCL's PLY reader
  // asserts (aborts) on them. check_cloud_header refuses them; the mesh reader must too.
  TempDir t;
  std::vector<std::string> files;
  {  // a float red before uchar green and blue: PCL packs 4 colour bytes it never reserved
     // and writes the label after them past the vertex
    auto p = t / "colour.ply";
    std::string rec(22, '\0');
    spit(p, "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "property float red\nproperty uchar green\nproperty uchar blue\nproperty uint label\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n" + rec + rec + rec + std::string("\x03\0\0\0\0\x01\0\0\0\x02\0\0\0", 13));
    files.push_back(p);
  }
  {  // 2^32 + 1 vertices: PCL keeps the count in 32 bits (1) and writes the second vertex past it
    files.push_back(t.file("wrapped.ply", "ply\nformat ascii 1.0\nelement vertex 4294967297\nproperty float x\nproperty float y\n"
                                          "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                                          "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"));
  }
  for (auto& p : files) {
    INFO(p);
    CHECK_THROWS_AS(ctx3d::cloudio::check_cloud_header(p), ctx3d::Error);
    refused(p);
    auto s = read_stage(t, p, "auto", "sample");
    CHECK_FALSE(s.ok);
    CHECK(s.error.find(p) != std::string::npos);
    CHECK(s.seconds < 1.0);
  }
}
