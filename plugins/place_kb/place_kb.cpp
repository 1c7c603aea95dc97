// place.kb — the place scorer's knowledge base: w_ij = p(place j | object i), written as
// kb.csv (columns object,place,weight; docs/stages.md#place-kb). Two sources:
//  * rooms:   estimated from annotated training rooms (object present = at least min_points
//             labelled points), counts with add-alpha smoothing over the places seen;
//  * sunrgbd: from the SUN RGB-D statistics (../shared/data/kb): by Bayes,
//             p(type | class present) ∝ freq_in_type(class, type) · p(type), with p(type) the
//             frame counts of scene_labels.csv, normalised over the lift table's scene types.
// `classes` names the object classes to keep; "ours=theirs" maps a class name onto the
// source's name (e.g. "trash bin=bin").
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include "../common/csv.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

using Weights = std::map<std::string, std::map<std::string, double>>;  // object -> place -> w

// "ours=theirs" pairs; a bare name maps onto itself.
std::vector<std::pair<std::string, std::string>> class_pairs(const std::vector<std::string>& list) {
  std::vector<std::pair<std::string, std::string>> out;
  for (auto& s : list) {
    auto eq = s.find('=');
    if (eq == std::string::npos) out.emplace_back(s, s);
    else out.emplace_back(s.substr(0, eq), s.substr(eq + 1));
  }
  return out;
}

Weights from_sunrgbd(Context& ctx, const std::string& dir, const std::vector<std::pair<std::string, std::string>>& pairs) {
  auto lift_path = dir + "/scene_type_class_lift.csv", labels_path = dir + "/scene_labels.csv";
  ctx.read_file(lift_path);
  ctx.read_file(labels_path);
  auto lift = csv::read(lift_path);
  int c_class = lift.column("class"), c_type = lift.column("scene_type"), c_freq = lift.column("freq_in_type");
  std::map<std::string, std::map<std::string, double>> freq;  // class -> type -> p(class | type)
  std::set<std::string> types;
  for (std::size_t r = 0; r < lift.rows.size(); ++r) {
    freq[lift.rows[r][c_class]][lift.rows[r][c_type]] = csv::number(lift, r, c_freq);
    types.insert(lift.rows[r][c_type]);
  }
  auto labels = csv::read(labels_path);
  int c_st = labels.column("scene_type");
  std::map<std::string, double> count;
  for (auto& row : labels.rows) count[row[c_st]] += 1;
  std::vector<std::pair<std::string, std::string>> use = pairs;
  if (use.empty())
    for (auto& kv : freq) use.emplace_back(kv.first, kv.first);
  Weights w;
  for (auto& [ours, theirs] : use) {
    auto it = freq.find(theirs);
    if (it == freq.end()) {
      std::string have;
      for (auto& kv : freq) have += (have.empty() ? "" : ", ") + kv.first;
      throw Error(lift_path + ": no class '" + theirs + "' (it has: " + have + ")");
    }
    double z = 0;
    for (auto& t : types) z += it->second.count(t) ? it->second.at(t) * count[t] : 0;
    if (z <= 0) throw Error(lift_path + ": class '" + theirs + "' occurs in no scene type");
    for (auto& t : types) w[ours][t] = (it->second.count(t) ? it->second.at(t) * count[t] : 0) / z;
  }
  ctx.info("places", std::to_string(types.size()) + " SUN RGB-D scene types from " + lift_path);
  return w;
}

Weights from_rooms(Context& ctx, const std::vector<std::pair<std::string, std::shared_ptr<const Scene>>>& scenes,
                   const std::vector<std::pair<std::string, std::string>>& pairs, std::size_t min_points, double alpha) {
  std::map<std::string, std::map<std::string, double>> n;  // class -> place -> rooms with it
  std::set<std::string> places, classes;
  for (auto& [key, s] : scenes) {
    if (s->room_type.empty()) throw Error("scene '" + s->id + "' has no room type: place.kb needs annotated rooms");
    places.insert(s->room_type);
    std::map<uint32_t, std::size_t> count;
    for (auto& p : s->cloud->points) ++count[p.label];
    std::set<std::string> present;
    for (auto& [label, name] : s->classes)
      if (label != 0 && count[label] >= min_points) present.insert(name);
    for (auto& c : present) {
      n[c][s->room_type] += 1;
      classes.insert(c);
    }
  }
  std::vector<std::pair<std::string, std::string>> use = pairs;
  if (use.empty())
    for (auto& c : classes) use.emplace_back(c, c);
  Weights w;
  for (auto& [ours, theirs] : use) {
    double total = 0;
    for (auto& p : places) total += n[theirs][p];
    if (total == 0) ctx.warn("class '" + theirs + "' is in none of the " + std::to_string(scenes.size()) + " rooms: uniform weights");
    for (auto& p : places) w[ours][p] = (n[theirs][p] + alpha) / (total + alpha * places.size());
  }
  return w;
}

class PlaceKb : public Stage {
 public:
  static StageSpec spec() {
    auto s = StageSpec("place.kb",
                       "Knowledge base for place scoring: w = p(place | object), from annotated rooms or the SUN RGB-D "
                       "statistics; writes kb.csv (object,place,weight).")
                 .gather_input("scenes", "scene", "annotated training rooms (source=rooms)")
                 .output("kb", "table", "object, place, weight rows")
                 .param(Param::Enum("source", "rooms", {"rooms", "sunrgbd"}).describe("estimate from rooms, or derive from SUN RGB-D"))
                 .param(Param::Path("sunrgbd", "").describe("folder with scene_type_class_lift.csv and scene_labels.csv"))
                 .param(Param::List("classes", "").describe("object classes to keep; 'ours=theirs' renames (empty: all)"))
                 .param(Param::Int("min_points", 50).range(1, 1e9).describe("labelled points for an object to count as present"))
                 .param(Param::Float("alpha", 1).range(0, 1e6).describe("add-alpha smoothing of the room counts"))
                 .param(Param::String("file", "kb.csv").describe("file written in the run folder"));
    s.inputs[0].optional = true;
    return s;
  }

  void run(Context& ctx) override {
    auto pairs = class_pairs(ctx.get<std::vector<std::string>>("classes"));
    Weights w;
    if (ctx.get<std::string>("source") == "sunrgbd") {
      auto dir = ctx.get<std::string>("sunrgbd");
      if (dir.empty()) throw Error("source=sunrgbd needs the parameter 'sunrgbd' (the SUN RGB-D statistics folder)");
      w = from_sunrgbd(ctx, dir, pairs);
    } else {
      auto scenes = ctx.gather<Scene>("scenes");
      if (scenes.empty()) throw Error("source=rooms needs annotated rooms on input 'scenes'");
      w = from_rooms(ctx, scenes, pairs, ctx.get<std::size_t>("min_points"), ctx.get<double>("alpha"));
    }
    auto t = std::make_shared<Table>();
    t->columns = {"object", "place", "weight"};
    for (auto& [o, row] : w)
      for (auto& [p, v] : row) t->rows.push_back({o, p, Param::format_number(v)});
    std::ofstream out(ctx.output_file(ctx.get<std::string>("file")));
    out << "# p(place | object) for ctx3d place.score; source=" << ctx.get<std::string>("source") << "\n" << t->to_csv();
    ctx.metric("objects", static_cast<double>(w.size()));
    ctx.output("kb", t);
  }
};

}  // namespace

CTX3D_PLUGIN("place_kb", "1.0", PlaceKb)
