#include "datasets.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "mesh.hpp"
#include "names.hpp"

namespace fs = std::filesystem;

namespace ctx3d::datasets {

namespace {

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw Error("cannot open '" + p.string() + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

nlohmann::json read_json(const fs::path& p) {
  try {
    return nlohmann::json::parse(read_text(p));
  } catch (const nlohmann::json::exception& e) {
    throw Error("'" + p.string() + "' is not valid JSON: " + e.what());
  }
}

// Deterministic per-scene seed for surface sampling (FNV-1a of the scene id).
uint64_t seed_of(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

bool is_scannet_dir(const fs::path& d) {
  auto id = d.filename().string();
  std::error_code ec;
  return fs::is_regular_file(d / (id + "_vh_clean_2.ply"), ec);
}
bool is_s3dis_dir(const fs::path& d) {
  auto id = d.filename().string();
  std::error_code ec;
  return fs::is_directory(d / "Annotations", ec) || fs::is_regular_file(d / (id + ".txt"), ec);
}

// ScanNet's .txt: "key = value" lines (axisAlignment, sceneType, ...).
std::map<std::string, std::string> read_scannet_meta(const fs::path& p) {
  std::map<std::string, std::string> out;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    auto trim = [](std::string s) {
      auto b = s.find_first_not_of(" \t\r"), e = s.find_last_not_of(" \t\r");
      return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
    };
    out[trim(line.substr(0, eq))] = trim(line.substr(eq + 1));
  }
  return out;
}

Loaded load_scannet(const fs::path& dir, const Options& o) {
  Loaded L;
  auto id = dir.filename().string();
  auto ply = dir / (id + "_vh_clean_2.ply");
  auto m = mesh::read_ply(ply.string());
  L.files.push_back(ply.string());
  if (m.vertex.empty()) throw Error("'" + ply.string() + "' has no vertices");

  // Labels: vertex -> segment (segs.json) -> object (aggregation.json segGroups).
  std::vector<uint32_t> vertex_object(m.vertex.size(), 0);
  std::map<uint32_t, std::string> object_class;
  fs::path segs = dir / (id + "_vh_clean_2.0.010000.segs.json");
  fs::path agg = dir / (id + ".aggregation.json");
  if (!fs::exists(agg)) agg = dir / (id + "_vh_clean.aggregation.json");
  bool labelled = fs::exists(segs) && fs::exists(agg);
  if (labelled) {
    auto sj = read_json(segs);
    L.files.push_back(segs.string());
    if (!sj.contains("segIndices") || !sj["segIndices"].is_array())
      throw Error("'" + segs.string() + "' has no segIndices array");
    auto& si = sj["segIndices"];
    if (si.size() != m.vertex.size())
      throw Error("'" + segs.string() + "' has " + std::to_string(si.size()) + " segment indices for " +
                  std::to_string(m.vertex.size()) + " mesh vertices");
    auto aj = read_json(agg);
    L.files.push_back(agg.string());
    if (!aj.contains("segGroups") || !aj["segGroups"].is_array())
      throw Error("'" + agg.string() + "' has no segGroups array");
    std::map<long long, uint32_t> seg_object;
    for (auto& g : aj["segGroups"]) {
      if (!g.contains("segments") || !g.contains("label"))
        throw Error("'" + agg.string() + "': a segGroup lacks segments or label");
      long long oid = g.contains("objectId") ? g["objectId"].get<long long>() : g.value("id", -1LL);
      if (oid < 0 || oid > 1000000) throw Error("'" + agg.string() + "': bad objectId " + std::to_string(oid));
      uint32_t obj = static_cast<uint32_t>(oid) + 1;  // 0 stays "unlabelled"
      object_class[obj] = g["label"].get<std::string>();
      for (auto& s : g["segments"]) seg_object[s.get<long long>()] = obj;
    }
    for (std::size_t v = 0; v < si.size(); ++v) {
      auto it = seg_object.find(si[v].get<long long>());
      if (it != seg_object.end()) vertex_object[v] = it->second;
    }
  }

  // The alignment to a z-up frame whose axes follow the room's walls.
  fs::path txt = dir / (id + ".txt");
  std::map<std::string, std::string> meta;
  if (fs::exists(txt)) {
    meta = read_scannet_meta(txt);
    L.files.push_back(txt.string());
  }
  double A[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  bool aligned = false;
  if (meta.count("axisAlignment")) {
    std::istringstream ss(meta["axisAlignment"]);
    int k = 0;
    double v;
    while (k < 16 && ss >> v) A[k++] = v;
    if (k != 16) throw Error("'" + txt.string() + "': axisAlignment needs 16 numbers, found " + std::to_string(k));
    aligned = true;
  }

  auto s = std::make_shared<Scene>();
  s->id = id;
  s->source = fs::absolute(dir).lexically_normal().string();
  auto push = [&](float x, float y, float z, uint32_t rgb, uint32_t obj) {
    pcl::PointXYZRGBL q;
    q.x = static_cast<float>(A[0] * x + A[1] * y + A[2] * z + A[3]);
    q.y = static_cast<float>(A[4] * x + A[5] * y + A[6] * z + A[7]);
    q.z = static_cast<float>(A[8] * x + A[9] * y + A[10] * z + A[11]);
    q.rgba = rgb;
    q.a = 255;
    q.label = obj;
    s->cloud->push_back(q);
    s->instance.push_back(obj);
  };
  if (o.sample_mesh && !m.face.empty()) {
    auto pts = mesh::sample_surface(m, o.sample_spacing, seed_of(id), o.max_points);
    s->cloud->reserve(pts.size());
    for (auto& p : pts) push(p.x, p.y, p.z, p.rgb, vertex_object[p.vertex]);
    s->info["mesh_sampled"] = std::to_string(pts.size()) + " points at " + std::to_string(o.sample_spacing) + " m";
  } else {
    s->cloud->reserve(m.vertex.size());
    for (std::size_t v = 0; v < m.vertex.size(); ++v)
      push(m.vertex[v][0], m.vertex[v][1], m.vertex[v][2], m.rgb[v], vertex_object[v]);
    s->info["mesh_sampled"] = "no: the mesh's vertices";
  }
  s->cloud->width = static_cast<uint32_t>(s->cloud->size());
  s->cloud->height = 1;
  s->cloud->is_dense = true;
  if (!labelled) s->instance.clear();
  std::set<uint32_t> present(s->instance.begin(), s->instance.end());
  for (auto& kv : object_class)
    if (present.count(kv.first)) s->classes[kv.first] = kv.second;
  s->info["dataset"] = "scannet";
  s->info["label_scheme"] = labelled ? "scannet aggregation" : "none (no segs.json/aggregation.json)";
  s->info["mesh"] = std::to_string(m.vertex.size()) + " vertices, " + std::to_string(m.face.size()) + " triangles";
  if (m.dropped_faces) s->info["mesh_dropped_faces"] = std::to_string(m.dropped_faces);
  s->info["frame"] = "z_up";
  s->info["frame_reason"] = aligned ? "ScanNet mesh, axisAlignment of " + txt.filename().string() + " applied"
                                    : "ScanNet mesh (z-up by construction; no axisAlignment found)";
  s->info["nan_dropped"] = "0";
  s->info["points_in_file"] = std::to_string(m.vertex.size());
  if (meta.count("sceneType")) {
    s->info["scene_type_raw"] = meta["sceneType"];
    s->room_type = map_place("scannet", meta["sceneType"], o.places);
  }
  apply_class_map(*s, "scannet", o.classes);
  set_virtual_sensor(*s);
  L.scene = s;
  return L;
}

// One S3DIS text file: "x y z r g b" per line. Lines that do not parse (the dataset has a
// few) are skipped and counted; more than 1% of them is an error.
std::size_t read_s3dis_points(const fs::path& p, uint32_t label, Scene& s, std::size_t max_points) {
  auto text = read_text(p);
  std::size_t bad = 0, lines = 0, first_bad = 0;
  const char* c = text.c_str();
  const char* end = c + text.size();
  while (c < end) {
    const char* eol = static_cast<const char*>(std::memchr(c, '\n', static_cast<std::size_t>(end - c)));
    if (!eol) eol = end;
    std::string line(c, eol);
    c = eol + 1;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    ++lines;
    double v[6];
    const char* q = line.c_str();
    int k = 0;
    for (; k < 6; ++k) {
      char* e = nullptr;
      v[k] = std::strtod(q, &e);
      if (e == q) break;
      q = e;
    }
    bool ok = k == 6 && std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
    if (!ok) {
      if (!bad) first_bad = lines;
      ++bad;
      continue;
    }
    pcl::PointXYZRGBL pt;
    pt.x = static_cast<float>(v[0]); pt.y = static_cast<float>(v[1]); pt.z = static_cast<float>(v[2]);
    auto ch = [](double x) { return static_cast<uint8_t>(std::min(255.0, std::max(0.0, x))); };
    pt.r = ch(v[3]); pt.g = ch(v[4]); pt.b = ch(v[5]); pt.a = 255;
    pt.label = label;
    s.cloud->push_back(pt);
    s.instance.push_back(label);
    if (s.cloud->size() > max_points) throw Error("'" + p.string() + "': more than " + std::to_string(max_points) + " points");
  }
  if (bad * 100 > lines)
    throw Error("'" + p.string() + "': " + std::to_string(bad) + " of " + std::to_string(lines) +
                " lines are not 'x y z r g b' (first: line " + std::to_string(first_bad) + ")");
  return bad;
}

Loaded load_s3dis(const fs::path& dir, const Options& o) {
  Loaded L;
  auto room = dir.filename().string();
  auto area = dir.parent_path().filename().string();
  auto s = std::make_shared<Scene>();
  s->id = default_id(Layout::S3dis, dir);
  s->source = fs::absolute(dir).lexically_normal().string();
  std::size_t bad = 0;
  fs::path ann = dir / "Annotations";
  std::error_code ec;
  if (fs::is_directory(ann, ec)) {
    // One file per object, CLASS_K.txt; the object's instance id is its rank in name order.
    std::vector<std::string> files;
    for (auto& e : fs::directory_iterator(ann))
      if (e.is_regular_file() && e.path().extension() == ".txt") files.push_back(e.path().filename().string());
    std::sort(files.begin(), files.end(), names::natural_less);
    if (files.empty()) throw Error("'" + ann.string() + "' holds no CLASS_K.txt files");
    uint32_t next = 1;
    for (auto& f : files) {
      auto stem = fs::path(f).stem().string();
      auto us = stem.find_last_of('_');
      bool numbered = us != std::string::npos && us + 1 < stem.size() &&
                      stem.find_first_not_of("0123456789", us + 1) == std::string::npos;
      std::string cls = numbered ? stem.substr(0, us) : stem;
      uint32_t label = next++;
      s->classes[label] = cls;
      bad += read_s3dis_points(ann / f, label, *s, o.max_points);
      L.files.push_back((ann / f).string());
    }
    s->info["label_scheme"] = "s3dis annotations";
  } else {
    fs::path whole = dir / (room + ".txt");
    bad += read_s3dis_points(whole, 0, *s, o.max_points);
    L.files.push_back(whole.string());
    s->instance.clear();
    s->info["label_scheme"] = "none (no Annotations folder)";
  }
  if (s->cloud->empty()) throw Error("S3DIS room '" + dir.string() + "' has no points");
  s->cloud->width = static_cast<uint32_t>(s->cloud->size());
  s->cloud->height = 1;
  s->cloud->is_dense = true;
  s->info["dataset"] = "s3dis";
  s->info["frame"] = "z_up";
  s->info["frame_reason"] = "S3DIS room (the dataset's z-up area frame)";
  s->info["nan_dropped"] = "0";
  s->info["points_in_file"] = std::to_string(s->cloud->size() + bad);
  if (bad) s->info["bad_lines_skipped"] = std::to_string(bad);
  // Room type from the room name: office_3 -> office, conferenceRoom_1 -> conference_room.
  auto us = room.find_last_of('_');
  std::string type = us == std::string::npos ? room : room.substr(0, us);
  s->info["scene_type_raw"] = type;
  s->room_type = map_place("s3dis", type, o.places);
  apply_class_map(*s, "s3dis", o.classes);
  set_virtual_sensor(*s);
  L.scene = s;
  return L;
}

}  // namespace

const char* layout_name(Layout l) {
  switch (l) {
    case Layout::ScanNet: return "scannet";
    case Layout::S3dis: return "s3dis";
    default: return "none";
  }
}

Layout detect(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Layout::None;
  if (is_scannet_dir(dir)) return Layout::ScanNet;
  if (is_s3dis_dir(dir)) return Layout::S3dis;
  return Layout::None;
}

std::vector<fs::path> expand(const fs::path& dir, const std::string& pattern) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  std::vector<fs::path> subs;
  for (auto& e : fs::directory_iterator(dir, ec))
    if (e.is_directory()) subs.push_back(e.path());
  std::sort(subs.begin(), subs.end(), [](auto& a, auto& b) { return names::natural_less(a.string(), b.string()); });
  for (auto& d : subs) {
    if (detect(d) != Layout::None) {
      if (names::glob_match(pattern, d.filename().string())) out.push_back(d);
    } else if (d.filename().string().rfind("Area_", 0) == 0) {
      // The S3DIS root: rooms of every area.
      for (auto& r : expand(d, pattern)) out.push_back(r);
    }
  }
  return out;
}

std::string default_id(Layout l, const fs::path& dir) {
  auto d = dir.lexically_normal();
  if (d.filename().empty()) d = d.parent_path();
  auto room = d.filename().string(), area = d.parent_path().filename().string();
  if (l == Layout::S3dis && area.rfind("Area_", 0) == 0) return area + "_" + room;
  return room;
}

Loaded load(Layout l, const fs::path& dir, const Options& o) {
  if (l == Layout::ScanNet) return load_scannet(dir, o);
  if (l == Layout::S3dis) return load_s3dis(dir, o);
  throw Error("'" + dir.string() + "' is neither a ScanNet scan nor an S3DIS room");
}

void set_virtual_sensor(Scene& s) {
  if (s.cloud->empty()) return;
  std::vector<float> z;
  z.reserve(s.cloud->size() / 16 + 1);
  float lo[2] = {1e30f, 1e30f}, hi[2] = {-1e30f, -1e30f};
  for (std::size_t k = 0; k < s.cloud->size(); ++k) {
    auto& p = (*s.cloud)[k];
    lo[0] = std::min(lo[0], p.x), hi[0] = std::max(hi[0], p.x);
    lo[1] = std::min(lo[1], p.y), hi[1] = std::max(hi[1], p.y);
    if (k % 16 == 0) z.push_back(p.z);
  }
  auto at = z.begin() + static_cast<std::ptrdiff_t>(z.size() / 50);
  std::nth_element(z.begin(), at, z.end());
  s.sensor_origin = {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, *at + 1.5f};
  std::ostringstream ss;
  ss << "virtual, inside the room: " << s.sensor_origin[0] << " " << s.sensor_origin[1] << " " << s.sensor_origin[2];
  s.info["sensor_origin"] = ss.str();
}

void apply_class_map(Scene& s, const std::string& dataset, const LabelMap* map) {
  if (!map || map->empty()) return;
  std::map<std::string, std::string> renamed;
  for (auto& kv : s.classes) {
    auto to = map->lookup(dataset, kv.second);
    if (to.empty()) to = LabelMap::fold(kv.second);  // "Trash_Bin" is "trash bin" even without a row
    if (!to.empty() && to != kv.second) {
      renamed[kv.second] = to;
      kv.second = to;
    }
  }
  std::string r;
  for (auto& kv : renamed) r += (r.empty() ? "" : "; ") + kv.first + " -> " + kv.second;
  s.info["class_map"] = map->path() + " (dataset " + dataset + ")";
  s.info["class_synonyms"] = r.empty() ? "none applied" : r;
}

std::string map_place(const std::string& dataset, const std::string& type, const LabelMap* map) {
  if (map) {
    auto to = map->lookup(dataset, type);
    if (!to.empty()) return to;
  }
  auto f = LabelMap::fold(type);
  std::replace(f.begin(), f.end(), ' ', '_');
  return f;
}

}  // namespace ctx3d::datasets
