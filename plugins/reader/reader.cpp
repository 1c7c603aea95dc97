// scene.read — PCD/PLY files, folders and scene lists into Scenes (thesis 3.2.2, PreProcess input).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "../common/cloud_io.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

namespace fs = std::filesystem;
using namespace ctx3d;

namespace {

struct Entry {
  std::string path, id, room, annotations, pose, labels;
};

bool glob_match(const std::string& pat, const std::string& s) {
  // '*' any run, '?' one character.
  std::size_t p = 0, i = 0, star = std::string::npos, mark = 0;
  while (i < s.size()) {
    if (p < pat.size() && (pat[p] == '?' || pat[p] == s[i])) { ++p; ++i; }
    else if (p < pat.size() && pat[p] == '*') { star = p++; mark = i; }
    else if (star != std::string::npos) { p = star + 1; i = ++mark; }
    else return false;
  }
  while (p < pat.size() && pat[p] == '*') ++p;
  return p == pat.size();
}

// "learn10" after "learn9": numbers inside names sort by value.
bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(a[i]) && std::isdigit(b[j])) {
      std::size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit(a[i2])) ++i2;
      while (j2 < b.size() && std::isdigit(b[j2])) ++j2;
      auto na = std::stoull(a.substr(i, i2 - i)), nb = std::stoull(b.substr(j, j2 - j));
      if (na != nb) return na < nb;
      i = i2; j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i; ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

bool is_cloud(const fs::path& p) {
  auto e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), ::tolower);
  return e == ".pcd" || e == ".ply";
}

std::vector<Entry> list_entries(Context& ctx, const std::string& path, const std::string& glob) {
  std::vector<Entry> out;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    std::vector<std::string> files;
    for (auto& e : fs::directory_iterator(path))
      if (e.is_regular_file() && is_cloud(e.path()) && glob_match(glob, e.path().filename().string()))
        files.push_back(e.path().string());
    std::sort(files.begin(), files.end(), [](auto& a, auto& b) { return natural_less(a, b); });
    for (auto& f : files) out.push_back({f});
    if (out.empty()) throw Error("folder '" + path + "' holds no file matching '" + glob + "'");
    return out;
  }
  if (!fs::exists(path, ec)) throw Error("'" + path + "' does not exist");
  if (is_cloud(path)) return {{path}};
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
      if (e.path.empty() && eq == std::string::npos) { e.path = rel(tok); continue; }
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

// The NYU sidecar beside a cloud: "scene_type T" and "label N name" lines.
bool read_sidecar(const std::string& cloud, std::map<uint32_t, std::string>& names, std::string& room) {
  auto side = fs::path(cloud).replace_extension(".txt");
  std::ifstream in(side);
  if (!in) return false;
  std::string line;
  bool any = false;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (key == "scene_type") ss >> room;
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
  static StageSpec spec() {
    return StageSpec("scene.read",
                     "Reads PCD/PLY clouds (a file, a folder, or a scene list) into scenes with labels, class "
                     "names and room types; drops NaN points and reports how many.")
        .many_output("scenes", "scene", "one scene per file, keyed by its id (file stem unless the list says id=)")
        .param(Param::Path("path", "").required().describe("a .pcd/.ply file, a folder, or a scene list file"))
        .param(Param::String("glob", "*.pcd").describe("file-name pattern for a folder ('*' and '?')"))
        .param(Param::Enum("labels", "auto", {"auto", "none", "mosd", "nyu", "raw"})
                   .describe("label scheme: mosd (1-9 table, 20+ objects), nyu (sidecar legend), raw (class = number), "
                             "none (drop labels), auto (sidecar if present, else raw)"))
        .param(Param::String("room_type", "").describe("room type for scenes whose list line or sidecar gives none"))
        .param(Param::Int("max_scenes", 0).range(0, 1000000).describe("read at most this many (0: all)"))
        .param(Param::Int("min_points", 100).range(1, 1000000000).describe("fewer valid points than this is an error"));
  }

  void run(Context& ctx) override {
    auto entries = list_entries(ctx, ctx.get<std::string>("path"), ctx.get<std::string>("glob"));
    if (int m = ctx.get<int>("max_scenes"); m > 0 && static_cast<int>(entries.size()) > m) entries.resize(m);
    std::map<std::string, int> used;
    for (auto& e : entries) {
      if (e.id.empty()) e.id = fs::path(e.path).stem().string();
      if (used[e.id]++) e.id += "_" + std::to_string(used[e.id]);
    }
    std::vector<std::shared_ptr<Scene>> scenes(entries.size());
    std::vector<std::string> errors(entries.size());
#pragma omp parallel for schedule(dynamic) num_threads(ctx.threads())
    for (std::size_t k = 0; k < entries.size(); ++k) {
      try {
        scenes[k] = load(ctx, entries[k]);
      } catch (const std::exception& ex) {
        errors[k] = "scene '" + entries[k].id + "' (" + entries[k].path + "): " + ex.what();
      }
    }
    for (auto& e : errors)
      if (!e.empty()) throw Error(e);
    std::size_t dropped = 0;
    for (std::size_t k = 0; k < entries.size(); ++k) {
      ctx.read_file(entries[k].path);
      if (!entries[k].annotations.empty()) ctx.read_file(entries[k].annotations);
      if (!entries[k].pose.empty()) ctx.read_file(entries[k].pose);
      auto side = fs::path(entries[k].path).replace_extension(".txt");
      if (fs::exists(side) && side.string() != entries[k].path) ctx.read_file(side.string());
      dropped += std::stoull(scenes[k]->info["nan_dropped"]);
      ctx.metric(entries[k].id + ".points", static_cast<double>(scenes[k]->cloud->size()));
      ctx.emit("scenes", entries[k].id, scenes[k]);
    }
    ctx.metric("scenes", static_cast<double>(entries.size()));
    ctx.metric("nan_dropped", static_cast<double>(dropped));
    ctx.log("read " + std::to_string(entries.size()) + " scenes; dropped " + std::to_string(dropped) + " NaN points");
  }

 private:
  static std::shared_ptr<Scene> load(Context& ctx, const Entry& e) {
    auto r = cloudio::read_cloud(e.path);
    if (r.cloud->empty())
      throw Error(r.total == 0 ? "the cloud is empty" : "all " + std::to_string(r.total) + " points are NaN");
    if (static_cast<long long>(r.cloud->size()) < ctx.get<int>("min_points"))
      throw Error("only " + std::to_string(r.cloud->size()) + " valid points (min_points " +
                  std::to_string(ctx.get<int>("min_points")) + ")");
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

    std::string scheme = e.labels.empty() ? ctx.get<std::string>("labels") : e.labels;
    std::map<uint32_t, std::string> legend;
    std::string side_room;
    bool has_side = read_sidecar(e.path, legend, side_room);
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
    s->room_type = !e.room.empty() ? e.room : !side_room.empty() ? side_room : ctx.get<std::string>("room_type");
    return s;
  }
};

}  // namespace

CTX3D_PLUGIN("reader", "1.0", Read)
