// scene.read — PCD/PLY files, folders and scene lists into Scenes (thesis 3.2.2, PreProcess input).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "../common/cloud_io.hpp"
#include "datasets.hpp"
#include "mesh.hpp"
#include "names.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

namespace fs = std::filesystem;
using namespace ctx3d;

namespace {

struct Entry {
  std::string path, id, room, annotations, pose, labels;
  datasets::Layout layout = datasets::Layout::None;  // a dataset folder, or a cloud file
};

Entry entry(const std::string& p, datasets::Layout l = datasets::Layout::None) {
  Entry e;
  e.path = p;
  e.layout = l;
  return e;
}

using names::glob_match;
using names::natural_less;

bool is_cloud(const fs::path& p) {
  auto e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), ::tolower);
  return e == ".pcd" || e == ".ply";
}

// A folder that is a dataset scan/room, or holds them (ScanNet's scans/, S3DIS areas).
std::vector<Entry> dataset_entries(const std::string& path, const std::string& select, const std::string& format) {
  std::vector<Entry> out;
  auto want = [&](datasets::Layout l) { return format == "auto" || format == datasets::layout_name(l); };
  auto l = datasets::detect(path);
  if (l != datasets::Layout::None) {
    if (want(l)) out.push_back(entry(path, l));
    return out;
  }
  for (auto& d : datasets::expand(path, select)) {
    auto k = datasets::detect(d);
    if (want(k)) out.push_back(entry(d.string(), k));
  }
  return out;
}

std::vector<Entry> list_entries(Context& ctx, const std::string& path, const std::string& glob,
                                const std::string& select, const std::string& format) {
  std::vector<Entry> out;
  std::error_code ec;
  if (fs::is_directory(path, ec) && format != "cloud") {
    out = dataset_entries(path, select, format);
    if (!out.empty()) return out;
    if (format != "auto")
      throw Error("folder '" + path + "' holds no " + format + " " + (format == "scannet" ? "scan" : "room") +
                  (select == "*" ? "" : " matching '" + select + "'"));
  }
  if (fs::is_directory(path, ec)) {
    std::vector<std::string> files;
    for (auto& e : fs::directory_iterator(path))
      if (e.is_regular_file() && is_cloud(e.path()) && glob_match(glob, e.path().filename().string()))
        files.push_back(e.path().string());
    std::sort(files.begin(), files.end(), [](auto& a, auto& b) { return natural_less(a, b); });
    for (auto& f : files) out.push_back(entry(f));
    if (out.empty())
      throw Error("folder '" + path + "' holds no file matching '" + glob + "', and no ScanNet scan or S3DIS room");
    return out;
  }
  if (!fs::exists(path, ec)) throw Error("'" + path + "' does not exist");
  if (is_cloud(path)) return {entry(path)};
  // A scene list: "path [room=..] [annotations=..] [pose=..] [id=..] [labels=..]" per line.
  ctx.read_file(path);
  std::ifstream in(path);
  std::string line;
  int lineno = 0;
  auto base = fs::path(path).parent_path();
  auto rel = [&](const std::string& p) { return fs::path(p).is_absolute() ? p : (base / p).lexically_normal().string(); };
  while (std::getline(in, line)) {
    ++lineno;
    auto hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    std::istringstream ss(line);
    std::string tok;
    Entry e;
    while (ss >> tok) {
      auto eq = tok.find('=');
      if (e.path.empty() && eq == std::string::npos) {
        e.path = rel(tok);
        e.layout = datasets::detect(e.path);
        continue;
      }
      if (eq == std::string::npos) throw Error(path + ":" + std::to_string(lineno) + ": expected key=value, got '" + tok + "'");
      auto k = tok.substr(0, eq), v = tok.substr(eq + 1);
      if (k == "room") e.room = v;
      else if (k == "annotations") e.annotations = rel(v);
      else if (k == "pose") e.pose = rel(v);
      else if (k == "id") e.id = v;
      else if (k == "labels") e.labels = v;
      else throw Error(path + ":" + std::to_string(lineno) + ": unknown key '" + k + "' (room, annotations, pose, id, labels)");
    }
    if (!e.path.empty()) out.push_back(e);
  }
  if (out.empty()) throw Error("scene list '" + path + "' names no scenes");
  return out;
}

// The NYU sidecar beside a cloud: "scene_type T", "label N name" and optionally
// "dataset D" (whose class names the legend uses, for the synonym map) lines.
bool read_sidecar(const std::string& cloud, std::map<uint32_t, std::string>& names, std::string& room,
                  std::string& dataset) {
  auto side = fs::path(cloud).replace_extension(".txt");
  std::ifstream in(side);
  if (!in) return false;
  std::string line;
  bool any = false;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (key == "scene_type") {
      std::getline(ss >> std::ws, room);
      while (!room.empty() && std::isspace(static_cast<unsigned char>(room.back()))) room.pop_back();
    }
    if (key == "dataset") ss >> dataset;
    if (key == "label") {
      uint32_t id;
      std::string name;
      if (ss >> id && std::getline(ss >> std::ws, name) && id > 0) {
        names[id] = name;
        any = true;
      }
    }
  }
  return any;
}

class Read : public Stage {
 public:
  static constexpr Out<Scene> kScenes{"scenes"};
  static constexpr Par<std::string> kPath{"path"};
  static constexpr Par<std::string> kGlob{"glob"};
  static constexpr Par<std::string> kLabels{"labels"};
  static constexpr Par<std::string> kRoomType{"room_type"};
  static constexpr Par<int> kMaxScenes{"max_scenes"};
  static constexpr Par<int> kMinPoints{"min_points"};
  static constexpr Par<std::string> kFormat{"format"};
  static constexpr Par<std::string> kSelect{"select"};
  static constexpr Par<std::string> kMesh{"mesh"};
  static constexpr Par<double> kSampleSpacing{"sample_spacing"};
  static constexpr Par<int> kMaxPoints{"max_points"};
  static constexpr Par<std::string> kLabelMap{"label_map"};
  static constexpr Par<std::string> kPlaceMap{"place_map"};

  static StageSpec spec() {
    return StageSpec("scene.read",
                     "Reads PCD/PLY clouds (a file, a folder, or a scene list) into scenes with labels, class "
                     "names and room types; drops NaN points and reports how many.")
        .many_output(kScenes, "one scene per file, keyed by its id (file stem unless the list says id=)")
        .param(Param::Path(kPath, "").required().describe("a .pcd/.ply file, a folder, or a scene list file"))
        .param(Param::String(kGlob, "*.pcd").describe("file-name pattern for a folder ('*' and '?')"))
        .param(Param::Enum(kLabels, "auto", {"auto", "none", "mosd", "nyu", "raw"})
                   .describe("label scheme: mosd (1-9 table, 20+ objects), nyu (sidecar legend), raw (class = number), "
                             "none (drop labels), auto (sidecar if present, else raw)"))
        .param(Param::String(kRoomType, "").describe("room type for scenes whose list line or sidecar gives none"))
        .param(Param::Int(kMaxScenes, 0).range(0, 1000000).describe("read at most this many (0: all)"))
        .param(Param::Int(kMinPoints, 100).range(1, 1000000000).describe("fewer valid points than this is an error"))
        .param(Param::Enum(kFormat, "auto", {"auto", "cloud", "scannet", "s3dis"})
                   .describe("auto: a ScanNet scan folder (sceneXXXX_YY/), an S3DIS room (Area_N/ROOM/), a folder of "
                             "either, or PCD/PLY files; cloud: files only"))
        .param(Param::String(kSelect, "*").describe("pattern on scan/room folder names inside a dataset folder ('*', '?')"))
        .param(Param::Enum(kMesh, "sample", {"sample", "vertices"})
                   .describe("a PLY mesh (faces): sample its surface at sample_spacing, or take its vertices"))
        .param(Param::Float(kSampleSpacing, 0.01).with_unit("m").range(0.001, 1)
                   .describe("spacing of the points sampled on a mesh surface"))
        .param(Param::Int(kMaxPoints, 50000000).range(1000, 2000000000).describe("more points in one scene is an error"))
        .param(Param::Path(kLabelMap, "").describe("class synonyms CSV (dataset,dataset_class,ctx3d_class), e.g. graphs/labels/classes.csv"))
        .param(Param::Path(kPlaceMap, "").describe("room-type synonyms CSV (dataset,dataset_place,ctx3d_place), e.g. graphs/labels/places.csv"));
  }

  void run(Context& ctx) override {
    auto entries = list_entries(ctx, ctx.get(kPath), ctx.get(kGlob), ctx.get(kSelect), ctx.get(kFormat));
    auto maps = std::make_shared<Maps>();
    if (auto p = ctx.get(kLabelMap); !p.empty()) {
      ctx.read_file(p);
      maps->classes.read(p, "dataset_class", "ctx3d_class");
    }
    if (auto p = ctx.get(kPlaceMap); !p.empty()) {
      ctx.read_file(p);
      maps->places.read(p, "dataset_place", "ctx3d_place");
    }
    Settings st;
    st.o.sample_mesh = ctx.get(kMesh) == "sample";
    st.o.sample_spacing = ctx.get(kSampleSpacing);
    st.o.max_points = static_cast<std::size_t>(ctx.get(kMaxPoints));
    st.min_points = ctx.get(kMinPoints);
    st.max_points = ctx.get(kMaxPoints);
    st.labels = ctx.get(kLabels);
    st.room_type = ctx.get(kRoomType);
    if (int m = ctx.get(kMaxScenes); m > 0 && static_cast<int>(entries.size()) > m) entries.resize(m);
    std::map<std::string, int> used;
    for (auto& e : entries) {
      if (e.id.empty())
        e.id = e.layout != datasets::Layout::None ? datasets::default_id(e.layout, e.path) : fs::path(e.path).stem().string();
      if (used[e.id]++) e.id += "_" + std::to_string(used[e.id]);
    }
    // Another shard's scenes (a --shard run) are not read here.
    entries.erase(std::remove_if(entries.begin(), entries.end(), [&](const auto& e) { return !ctx.wanted(e.id); }),
                  entries.end());
    // Files one by one (not dataset folders, whose files are known only once read): where
    // every reader takes the scenes one at a time, each is read when first used, so a run
    // never holds every scene of a long list (the files are hashed now, for the cache).
    bool files_only = std::all_of(entries.begin(), entries.end(), [](const Entry& e) { return e.layout == datasets::Layout::None; });
    if (files_only && ctx.emits_later(kScenes)) {
      std::vector<std::string> shared;  // what every scene depends on
      for (auto h : {kLabelMap, kPlaceMap})
        if (auto p = ctx.get(h); !p.empty()) shared.push_back(p);
      for (auto& e : entries) {
        auto files = shared;
        files.push_back(e.path);
        if (!e.annotations.empty()) files.push_back(e.annotations);
        if (!e.pose.empty()) files.push_back(e.pose);
        auto side = fs::path(e.path).replace_extension(".txt");
        if (fs::exists(side) && side.string() != e.path) files.push_back(side.string());
        for (std::size_t f = shared.size(); f < files.size(); ++f) ctx.read_file(files[f]);
        // Its list line, beside the files: what else decides the scene.
        const std::string recipe = "id=" + e.id + " room=" + e.room + " labels=" + e.labels + " annotations=" +
                                   e.annotations + " pose=" + e.pose;
        ctx.emit_later(kScenes, e.id, [st, maps, e]() -> DataPtr {
          std::vector<std::string> files;
          try {
            return load(st, *maps, e, files);
          } catch (const std::exception& ex) {
            throw Error("scene '" + e.id + "' (" + e.path + "): " + ex.what());
          }
        }, e.path + " (read when first used)", files, recipe);
      }
      ctx.metric("scenes", static_cast<double>(entries.size()));
      ctx.log("listed " + std::to_string(entries.size()) + " scenes; each is read when first used");
      return;
    }
    std::vector<std::vector<std::string>> files_(entries.size());
    std::vector<std::shared_ptr<Scene>> scenes(entries.size());
    std::vector<std::string> errors(entries.size());
#pragma omp parallel for schedule(dynamic) num_threads(ctx.threads())
    for (std::size_t k = 0; k < entries.size(); ++k) {
      try {
        scenes[k] = load(st, *maps, entries[k], files_[k]);
      } catch (const std::exception& ex) {
        errors[k] = "scene '" + entries[k].id + "' (" + entries[k].path + "): " + ex.what();
      }
    }
    for (auto& e : errors)
      if (!e.empty()) throw Error(e);
    std::size_t dropped = 0;
    std::map<std::string, std::size_t> renamed;
    for (std::size_t k = 0; k < entries.size(); ++k) {
      if (files_[k].empty()) ctx.read_file(entries[k].path);
      for (auto& f : files_[k]) ctx.read_file(f);
      if (scenes[k]->info.count("class_synonyms") && scenes[k]->info["class_synonyms"] != "none applied") {
        std::istringstream ss(scenes[k]->info["class_synonyms"]);
        std::string pair;
        while (std::getline(ss, pair, ';')) ++renamed[pair.substr(pair.find_first_not_of(' '))];
      }
      if (!entries[k].annotations.empty()) ctx.read_file(entries[k].annotations);
      if (!entries[k].pose.empty()) ctx.read_file(entries[k].pose);
      auto side = fs::path(entries[k].path).replace_extension(".txt");
      if (fs::exists(side) && side.string() != entries[k].path) ctx.read_file(side.string());
      dropped += std::stoull(scenes[k]->info["nan_dropped"]);
      ctx.metric(entries[k].id + ".points", static_cast<double>(scenes[k]->cloud->size()));
      ctx.out(kScenes, entries[k].id, scenes[k]);
    }
    if (!renamed.empty()) {
      std::string all;
      for (auto& kv : renamed) all += (all.empty() ? "" : "; ") + kv.first + " (" + std::to_string(kv.second) + (kv.second == 1 ? " scene)" : " scenes)");
      ctx.info("class_synonyms", all);
    }
    ctx.metric("scenes", static_cast<double>(entries.size()));
    ctx.metric("nan_dropped", static_cast<double>(dropped));
    ctx.log("read " + std::to_string(entries.size()) + " scenes; dropped " + std::to_string(dropped) + " NaN points");
  }

 private:
  // What reading a scene needs, copied out of the Context (a scene read when first used is
  // read after run() has returned).
  struct Maps {
    LabelMap classes, places;
  };
  struct Settings {
    datasets::Options o;  // classes and places: set per read
    long long min_points = 0, max_points = 0;
    std::string labels, room_type;
  };

  static std::shared_ptr<Scene> finish(const Settings& st, std::shared_ptr<Scene> s, const Entry& e) {
    if (static_cast<long long>(s->cloud->size()) < st.min_points)
      throw Error("only " + std::to_string(s->cloud->size()) + " points (min_points " + std::to_string(st.min_points) + ")");
    if (static_cast<long long>(s->cloud->size()) > st.max_points)
      throw Error(std::to_string(s->cloud->size()) + " points, more than max_points " + std::to_string(st.max_points));
    if (!e.id.empty()) s->id = e.id;
    if (!e.room.empty()) s->room_type = e.room;
    if (s->room_type.empty()) s->room_type = st.room_type;
    if (!e.annotations.empty()) s->info["annotations"] = e.annotations;
    if (!e.pose.empty()) s->info["pose_file"] = e.pose;
    return s;
  }

  static std::shared_ptr<Scene> load(const Settings& st, const Maps& maps, const Entry& e, std::vector<std::string>& files) {
    datasets::Options o = st.o;
    o.classes = &maps.classes;
    o.places = &maps.places;
    if (e.layout != datasets::Layout::None) {
      auto l = datasets::load(e.layout, e.path, o);
      files = l.files;
      return finish(st, l.scene, e);
    }
    auto ext = fs::path(e.path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".ply" && o.sample_mesh && fs::exists(e.path) && mesh::ply_face_count(e.path) > 0)
      return finish(st, load_mesh(e, o), e);
    auto r = cloudio::read_cloud(e.path);
    if (r.cloud->empty())
      throw Error(r.total == 0 ? "the cloud is empty" : "all " + std::to_string(r.total) + " points are NaN");
    if (static_cast<long long>(r.cloud->size()) < st.min_points)
      throw Error("only " + std::to_string(r.cloud->size()) + " valid points (min_points " + std::to_string(st.min_points) + ")");
    auto s = std::make_shared<Scene>();
    s->id = e.id;
    s->source = fs::absolute(e.path).lexically_normal().string();
    s->cloud = r.cloud;
    s->sensor_origin = {0, 0, 0};  // points are in the sensor frame; VIEWPOINT is the sensor pose
    // The VIEWPOINT pose (sensor -> file frame); the transform stage decides how to use it.
    Mat4 vp = identity4();
    {
      double w = r.orientation[0], x = r.orientation[1], y = r.orientation[2], z = r.orientation[3];
      vp[0] = 1 - 2 * (y * y + z * z); vp[1] = 2 * (x * y - w * z); vp[2] = 2 * (x * z + w * y);
      vp[4] = 2 * (x * y + w * z); vp[5] = 1 - 2 * (x * x + z * z); vp[6] = 2 * (y * z - w * x);
      vp[8] = 2 * (x * z - w * y); vp[9] = 2 * (y * z + w * x); vp[10] = 1 - 2 * (x * x + y * y);
      vp[3] = r.origin[0]; vp[7] = r.origin[1]; vp[11] = r.origin[2];
    }
    std::ostringstream vps;
    for (int k = 0; k < 16; ++k) vps << (k ? " " : "") << vp[k];
    s->info["viewpoint"] = vps.str();
    s->info["nan_dropped"] = std::to_string(r.nan_dropped);
    s->info["points_in_file"] = std::to_string(r.total);
    s->info["fields"] = [&] { std::string f; for (auto& x : r.fields) f += (f.empty() ? "" : " ") + x; return f; }();
    if (r.height > 1) s->info["organised"] = std::to_string(r.width) + "x" + std::to_string(r.height);
    if (!e.annotations.empty()) s->info["annotations"] = e.annotations;
    if (!e.pose.empty()) s->info["pose_file"] = e.pose;

    std::string scheme = e.labels.empty() ? st.labels : e.labels;
    std::map<uint32_t, std::string> legend;
    std::string side_room, side_dataset;
    bool has_side = read_sidecar(e.path, legend, side_room, side_dataset);
    if (scheme == "auto") scheme = has_side ? "nyu" : "raw";
    if (!r.has_label && scheme != "none") scheme = "none";
    if (scheme == "none") {
      for (auto& p : *s->cloud) p.label = 0;
    } else {
      std::map<uint32_t, std::size_t> present;
      for (auto& p : *s->cloud) ++present[p.label];
      present.erase(0);
      for (auto& kv : present) {
        uint32_t l = kv.first;
        if (scheme == "mosd") {
          if (l >= 1 && l <= 9) s->classes[l] = "table";
          else if (l >= 20) s->classes[l] = "object";
          else throw Error("label " + std::to_string(l) + " does not fit the mOSD scheme (1-9 table, 20+ objects)");
        } else if (scheme == "nyu") {
          if (!has_side) throw Error("labels=nyu but there is no sidecar '" + fs::path(e.path).replace_extension(".txt").string() + "'");
          auto it = legend.find(l);
          if (it == legend.end()) throw Error("label " + std::to_string(l) + " is not in the sidecar legend");
          s->classes[l] = it->second;
        } else {
          s->classes[l] = std::to_string(l);
        }
      }
    }
    s->info["label_scheme"] = scheme;
    // NYU sidecars name NYU40 classes; a sidecar's "dataset" line may say otherwise.
    std::string dataset = scheme == "nyu" ? (side_dataset.empty() ? "nyu40" : side_dataset) : scheme;
    s->info["dataset"] = dataset;
    datasets::apply_class_map(*s, dataset, &maps.classes);
    s->room_type = !e.room.empty() ? e.room
                   : !side_room.empty() ? datasets::map_place(dataset, side_room, &maps.places)
                                        : st.room_type;
    return s;
  }

  // Any PLY with faces (a reconstructed room): its surface sampled; a per-vertex "label"
  // property is not read (PCL drops it from meshes), so such a scene is unlabelled.
  static std::shared_ptr<Scene> load_mesh(const Entry& e, const datasets::Options& o) {
    auto m = mesh::read_ply(e.path);
    uint64_t seed = 1469598103934665603ull;
    for (unsigned char c : e.path) seed = (seed ^ c) * 1099511628211ull;
    auto pts = mesh::sample_surface(m, o.sample_spacing, seed, o.max_points);
    auto s = std::make_shared<Scene>();
    s->id = e.id.empty() ? fs::path(e.path).stem().string() : e.id;
    s->source = fs::absolute(e.path).lexically_normal().string();
    s->cloud->reserve(pts.size());
    for (auto& p : pts) {
      pcl::PointXYZRGBL q;
      q.x = p.x; q.y = p.y; q.z = p.z;
      q.rgba = p.rgb;
      q.a = 255;
      q.label = 0;
      s->cloud->push_back(q);
    }
    s->cloud->width = static_cast<uint32_t>(s->cloud->size());
    s->cloud->height = 1;
    s->cloud->is_dense = true;
    s->info["mesh"] = std::to_string(m.vertex.size()) + " vertices, " + std::to_string(m.face.size()) + " triangles";
    s->info["mesh_sampled"] = std::to_string(pts.size()) + " points at " + std::to_string(o.sample_spacing) + " m";
    s->info["label_scheme"] = "none";
    s->info["nan_dropped"] = "0";
    s->info["points_in_file"] = std::to_string(m.vertex.size());
    datasets::set_virtual_sensor(*s);  // a mesh has no sensor position either
    return s;
  }
};

}  // namespace

CTX3D_PLUGIN("reader", "1.0", Read)
