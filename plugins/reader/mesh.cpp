#include "mesh.hpp"

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include <pcl/PolygonMesh.h>
#include <pcl/console/print.h>
#include <pcl/io/ply_io.h>

#include "../common/cloud_io.hpp"
#include "ctx3d/data.hpp"

namespace ctx3d::mesh {

std::size_t ply_face_count(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open '" + path + "'");
  std::string line;
  std::getline(in, line);
  if (line.rfind("ply", 0) != 0) throw Error("'" + path + "' is not a PLY file (no 'ply' magic)");
  for (int n = 0; n < 500 && std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string key, what;
    ss >> key >> what;
    if (key == "end_header") return 0;
    if (key == "element" && what == "face") {
      long long count = -1;
      if (!(ss >> count) || count < 0) throw Error("'" + path + "': bad face count in '" + line + "'");
      return static_cast<std::size_t>(count);
    }
  }
  throw Error("'" + path + "' is not a valid PLY file (no end_header)");
}

Mesh read_ply(const std::string& path) {
  cloudio::check_cloud_header(path);  // lying counts, odd layouts, truncation: fail here, PCL aborts on some
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  pcl::PolygonMesh pm;
  int rc = -1;
  try {
    pcl::PLYReader r;
    rc = r.read(path, pm);
  } catch (const std::exception& e) {
    throw Error("cannot read the mesh '" + path + "': " + e.what());
  }
  if (rc < 0) throw Error("cannot read the mesh '" + path + "': truncated or corrupt (PCL reader error " + std::to_string(rc) + ")");
  const auto& c = pm.cloud;
  auto field = [&](const char* name) -> const pcl::PCLPointField* {
    for (auto& f : c.fields)
      if (f.name == name) return &f;
    return nullptr;
  };
  const auto *fx = field("x"), *fy = field("y"), *fz = field("z");
  if (!fx || !fy || !fz) throw Error("'" + path + "': the mesh has no x, y, z vertex properties");
  for (auto* f : {fx, fy, fz})
    if (f->datatype != pcl::PCLPointField::FLOAT32) throw Error("'" + path + "': vertex property '" + f->name + "' is not float");
  const pcl::PCLPointField* frgb = field("rgba");
  if (!frgb) frgb = field("rgb");
  std::size_t n = static_cast<std::size_t>(c.width) * c.height;
  if (c.data.size() < n * c.point_step) throw Error("'" + path + "': the vertex data is truncated");
  Mesh m;
  m.vertex.resize(n);
  m.rgb.assign(n, 0x808080u);
  for (std::size_t i = 0; i < n; ++i) {
    const uint8_t* p = c.data.data() + i * c.point_step;
    std::memcpy(&m.vertex[i][0], p + fx->offset, 4);
    std::memcpy(&m.vertex[i][1], p + fy->offset, 4);
    std::memcpy(&m.vertex[i][2], p + fz->offset, 4);
    if (frgb) {
      uint32_t v;
      std::memcpy(&v, p + frgb->offset, 4);
      m.rgb[i] = v & 0x00ffffffu;
    }
  }
  m.face.reserve(pm.polygons.size());
  for (auto& poly : pm.polygons) {
    auto& v = poly.vertices;
    if (v.size() < 3) { ++m.dropped_faces; continue; }
    bool ok = true;
    for (auto k : v) ok = ok && k >= 0 && static_cast<std::size_t>(k) < n;
    if (!ok) { ++m.dropped_faces; continue; }
    auto u = [&](std::size_t k) { return static_cast<uint32_t>(v[k]); };
    for (std::size_t k = 1; k + 1 < v.size(); ++k) m.face.push_back({u(0), u(k), u(k + 1)});
  }
  return m;
}

std::vector<Sample> sample_surface(const Mesh& m, double spacing, uint64_t seed, std::size_t max_points) {
  if (!(spacing > 0)) throw Error("sample spacing must be positive");
  auto sub = [](const std::array<float, 3>& a, const std::array<float, 3>& b) {
    return std::array<double, 3>{double(a[0]) - b[0], double(a[1]) - b[1], double(a[2]) - b[2]};
  };
  std::vector<double> area(m.face.size());
  double total = 0;
  for (std::size_t f = 0; f < m.face.size(); ++f) {
    auto& t = m.face[f];
    auto u = sub(m.vertex[t[1]], m.vertex[t[0]]), w = sub(m.vertex[t[2]], m.vertex[t[0]]);
    double cx = u[1] * w[2] - u[2] * w[1], cy = u[2] * w[0] - u[0] * w[2], cz = u[0] * w[1] - u[1] * w[0];
    area[f] = 0.5 * std::sqrt(cx * cx + cy * cy + cz * cz);
    if (!std::isfinite(area[f])) area[f] = 0;
    total += area[f];
  }
  double per = 1.0 / (spacing * spacing);
  if (total * per > static_cast<double>(max_points))
    throw Error("sampling " + std::to_string(total) + " m^2 of surface at " + std::to_string(spacing) + " m gives " +
                std::to_string(static_cast<long long>(total * per)) + " points, more than " + std::to_string(max_points) +
                "; raise the sample spacing");
  std::vector<Sample> out;
  out.reserve(static_cast<std::size_t>(total * per * 1.01) + 16);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  auto mix = [](uint32_t a, uint32_t b, uint32_t c, double wa, double wb, double wc) {
    uint32_t out = 0;
    for (int s = 16; s >= 0; s -= 8) {
      double v = wa * ((a >> s) & 0xff) + wb * ((b >> s) & 0xff) + wc * ((c >> s) & 0xff);
      out |= static_cast<uint32_t>(std::lround(std::min(255.0, std::max(0.0, v)))) << s;
    }
    return out;
  };
  for (std::size_t f = 0; f < m.face.size(); ++f) {
    double want = area[f] * per;
    auto k = static_cast<std::size_t>(want);
    if (U(rng) < want - static_cast<double>(k)) ++k;
    auto& t = m.face[f];
    auto& A = m.vertex[t[0]];
    auto& B = m.vertex[t[1]];
    auto& C = m.vertex[t[2]];
    for (std::size_t s = 0; s < k; ++s) {
      // Uniform on the triangle: fold the unit square's upper half back.
      double r1 = U(rng), r2 = U(rng);
      if (r1 + r2 > 1) { r1 = 1 - r1; r2 = 1 - r2; }
      double wa = 1 - r1 - r2, wb = r1, wc = r2;
      Sample q;
      q.x = static_cast<float>(wa * A[0] + wb * B[0] + wc * C[0]);
      q.y = static_cast<float>(wa * A[1] + wb * B[1] + wc * C[1]);
      q.z = static_cast<float>(wa * A[2] + wb * B[2] + wc * C[2]);
      q.rgb = mix(m.rgb[t[0]], m.rgb[t[1]], m.rgb[t[2]], wa, wb, wc);
      q.vertex = wa >= wb && wa >= wc ? t[0] : wb >= wc ? t[1] : t[2];
      out.push_back(q);
    }
  }
  return out;
}

}  // namespace ctx3d::mesh
