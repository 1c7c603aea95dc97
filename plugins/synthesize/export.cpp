#include "export.hpp"

#include "ctx3d/data.hpp"  // ctx3d::Error

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace synth {

namespace {

std::ofstream open_out(const PathFor& path_for, const fs::path& rel, std::vector<std::string>& files, bool binary = false) {
  auto p = path_for(rel.string());
  std::ofstream o(p, binary ? std::ios::binary : std::ios::out);
  if (!o) throw ctx3d::Error("cannot write '" + p + "'");
  files.push_back(rel.string());
  return o;
}

std::string lookup(const std::map<std::string, std::string>& m, const std::string& k, const std::string& dflt) {
  auto it = m.find(k);
  return it == m.end() ? dflt : it->second;
}

}  // namespace

std::string scannet_class(const std::string& cls) {
  static const std::map<std::string, std::string> m = {
      {"trash bin", "trash can"},   {"computer mouse", "mouse"},   {"books", "book"},
      {"shelf", "bookshelf"},       {"mug", "cup"},                {"tap", "faucet"},
      {"counter", "kitchen counter"}, {"cabinet", "kitchen cabinets"}, {"whiteboard wiper", "eraser"}};
  return lookup(m, cls, cls);
}
std::string scannet_scene_type(const std::string& place) {
  static const std::map<std::string, std::string> m = {{"office", "Office"},
                                                       {"kitchen", "Kitchen"},
                                                       {"bathroom", "Bathroom"},
                                                       {"conference_room", "Conference Room"},
                                                       {"corridor", "Hallway"}};
  return lookup(m, place, place);
}
std::string s3dis_class(const std::string& cls) {
  static const std::map<std::string, std::string> m = {
      {"desk", "table"}, {"shelf", "bookcase"}, {"whiteboard", "board"}, {"pillar", "column"}};
  std::string out = lookup(m, cls, cls);
  for (auto& c : out)
    if (c == ' ') c = '_';
  return out;
}
std::string s3dis_room(const std::string& place) {
  static const std::map<std::string, std::string> m = {{"office", "office"},
                                                       {"kitchen", "pantry"},
                                                       {"bathroom", "WC"},
                                                       {"conference_room", "conferenceRoom"},
                                                       {"corridor", "hallway"}};
  return lookup(m, place, place);
}

std::vector<std::string> export_scannet(const PathFor& path_for, const std::string& dir, const std::string& id, const Layout& L,
                                        const std::string& place, double yaw, double dx, double dy) {
  std::vector<std::string> files;
  struct V {
    float x, y, z;
    uint8_t r, g, b;
  };
  std::vector<V> verts;
  std::vector<std::array<uint32_t, 3>> faces;
  std::vector<int> seg_of_vertex;
  std::map<uint32_t, std::vector<int>> object_segments;
  int next_seg = 0;
  // Interior bounds of all rooms: faces outside every room (the outer sides of walls, the
  // underside of the floor) are not in a scan's mesh.
  auto inside = [&](double x, double y, double z) {
    for (auto& r : L.rooms)
      if (x > r.lo[0] - 0.011 && x < r.hi[0] + 0.011 && y > r.lo[1] - 0.011 && y < r.hi[1] + 0.011 && z > r.lo[2] - 0.011 &&
          z < r.hi[2] + 0.011)
        return true;
    return false;
  };
  double c = std::cos(yaw), s = std::sin(yaw);
  // Stored = R(-yaw) applied after removing the shift: world = R(yaw) * stored + (dx, dy).
  auto store = [&](double x, double y, double z) {
    double u = x - dx, v = y - dy;
    return std::array<float, 3>{static_cast<float>(c * u + s * v), static_cast<float>(-s * u + c * v), static_cast<float>(z)};
  };
  auto quad = [&](const std::array<std::array<double, 3>, 4>& q, const Object& o, uint32_t obj) {
    double mx = 0, my = 0, mz = 0;
    for (auto& p : q) mx += p[0] / 4, my += p[1] / 4, mz += p[2] / 4;
    if (!inside(mx, my, mz)) return;
    int seg = next_seg++;
    object_segments[obj].push_back(seg);
    auto base = static_cast<uint32_t>(verts.size());
    for (auto& p : q) {
      auto w = store(p[0], p[1], p[2]);
      verts.push_back({w[0], w[1], w[2], o.rgb[0], o.rgb[1], o.rgb[2]});
      seg_of_vertex.push_back(seg);
    }
    faces.push_back({base, base + 1, base + 2});
    faces.push_back({base, base + 2, base + 3});
  };
  for (auto& part : L.parts) {
    const auto& o = L.objects[part.object];
    auto& a = part.lo;
    auto& b = part.hi;
    if (part.kind == Part::Box) {
      double x0 = a[0], y0 = a[1], z0 = a[2], x1 = b[0], y1 = b[1], z1 = b[2];
      quad({{{x0, y0, z1}, {x1, y0, z1}, {x1, y1, z1}, {x0, y1, z1}}}, o, part.object);  // top
      if (z0 > 1e-3) quad({{{x0, y0, z0}, {x0, y1, z0}, {x1, y1, z0}, {x1, y0, z0}}}, o, part.object);
      quad({{{x0, y0, z0}, {x1, y0, z0}, {x1, y0, z1}, {x0, y0, z1}}}, o, part.object);
      quad({{{x1, y1, z0}, {x0, y1, z0}, {x0, y1, z1}, {x1, y1, z1}}}, o, part.object);
      quad({{{x0, y1, z0}, {x0, y0, z0}, {x0, y0, z1}, {x0, y1, z1}}}, o, part.object);
      quad({{{x1, y0, z0}, {x1, y1, z0}, {x1, y1, z1}, {x1, y0, z1}}}, o, part.object);
    } else {
      double cx = (a[0] + b[0]) / 2, cy = (a[1] + b[1]) / 2, r = (b[0] - a[0]) / 2, z0 = a[2], z1 = b[2];
      const int n = 24;
      for (int k = 0; k < n; ++k) {
        double t0 = 2 * M_PI * k / n, t1 = 2 * M_PI * (k + 1) / n;
        double ax = cx + r * std::cos(t0), ay = cy + r * std::sin(t0), bx = cx + r * std::cos(t1), by = cy + r * std::sin(t1);
        quad({{{ax, ay, z0}, {bx, by, z0}, {bx, by, z1}, {ax, ay, z1}}}, o, part.object);
        quad({{{cx, cy, z1}, {ax, ay, z1}, {bx, by, z1}, {cx, cy, z1}}}, o, part.object);  // cap wedge (a degenerate quad)
      }
    }
  }
  fs::path d = fs::path(dir) / id;
  {
    auto o = open_out(path_for, d / (id + "_vh_clean_2.ply"), files, true);
    o << "ply\nformat binary_little_endian 1.0\ncomment written by ctx3d scene.synthesize (ScanNet layout)\n"
      << "element vertex " << verts.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nproperty uchar alpha\nelement face "
      << faces.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (auto& v : verts) {
      o.write(reinterpret_cast<const char*>(&v.x), 12);
      uint8_t rgba[4] = {v.r, v.g, v.b, 255};
      o.write(reinterpret_cast<const char*>(rgba), 4);
    }
    for (auto& f : faces) {
      uint8_t three = 3;
      o.write(reinterpret_cast<const char*>(&three), 1);
      int32_t idx[3] = {static_cast<int32_t>(f[0]), static_cast<int32_t>(f[1]), static_cast<int32_t>(f[2])};
      o.write(reinterpret_cast<const char*>(idx), 12);
    }
  }
  {
    auto o = open_out(path_for, d / (id + "_vh_clean_2.0.010000.segs.json"), files);
    o << "{\"params\": {\"kThresh\": \"0.01\", \"segMinVerts\": \"20\"}, \"sceneId\": \"" << id << "\", \"segIndices\": [";
    for (std::size_t k = 0; k < seg_of_vertex.size(); ++k) o << (k ? ", " : "") << seg_of_vertex[k];
    o << "]}\n";
  }
  {
    auto o = open_out(path_for, d / (id + ".aggregation.json"), files);
    o << "{\"sceneId\": \"scannet." << id << "\", \"appId\": \"ctx3d.synthesize\", \"segGroups\": [";
    int g = 0;
    for (auto& [obj, segs] : object_segments) {
      o << (g ? ", " : "") << "{\"id\": " << g << ", \"objectId\": " << g << ", \"segments\": [";
      for (std::size_t k = 0; k < segs.size(); ++k) o << (k ? ", " : "") << segs[k];
      o << "], \"label\": \"" << scannet_class(L.objects[obj].cls) << "\"}";
      ++g;
    }
    o << "], \"segmentsFile\": \"scannet." << id << "_vh_clean_2.0.010000.segs.json\"}\n";
  }
  {
    auto o = open_out(path_for, d / (id + ".txt"), files);
    o.precision(9);
    o << "axisAlignment = " << c << " " << -s << " 0 " << dx << " " << s << " " << c << " 0 " << dy << " 0 0 1 0 0 0 0 1\n"
      << "colorHeight = 968\ncolorWidth = 1296\nnumColorFrames = 0\nnumDepthFrames = 0\nsceneType = "
      << scannet_scene_type(place) << "\n";
  }
  return files;
}

std::vector<std::string> export_s3dis(const PathFor& path_for, const std::string& area_dir, const std::string& room, const Layout& L,
                                      const std::vector<ExportPoint>& pts, double z_offset) {
  std::vector<std::string> files;
  fs::path d = fs::path(area_dir) / room;
  // Objects in index order; each S3DIS class numbers its own instances from 1.
  std::map<uint32_t, std::vector<const ExportPoint*>> by_label;
  for (auto& p : pts) by_label[p.label].push_back(&p);
  std::map<std::string, int> count;
  auto line = [&](std::ostream& o, const ExportPoint& p) {
    o << p.x << " " << p.y << " " << (p.z + z_offset) << " " << int(p.r) << " " << int(p.g) << " " << int(p.b) << "\n";
  };
  {
    auto all = open_out(path_for, d / (room + ".txt"), files);
    all.setf(std::ios::fixed);
    all.precision(3);
    for (auto& p : pts) line(all, p);
  }
  for (auto& [label, list] : by_label) {
    std::string cls = label == 0 || label > L.objects.size() ? "clutter" : s3dis_class(L.objects[label - 1].cls);
    int k = ++count[cls];
    auto o = open_out(path_for, d / "Annotations" / (cls + "_" + std::to_string(k) + ".txt"), files);
    o.setf(std::ios::fixed);
    o.precision(3);
    for (auto* p : list) line(o, *p);
  }
  return files;
}

}  // namespace synth
