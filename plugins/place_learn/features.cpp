// place.features — one feature vector per room, for place.train / place.classify:
//   ctx.<c>.*   statistics of class c's context probabilities over the room's candidates
//               (thesis eq. 4.3's Sc at threshold 0.5, coverage at 0.5/0.7/0.9, mean of the
//               10 and 100 highest, max, mean), over the reached candidates only;
//   geom.*      the room's size and shape from its points alone (never its labels);
//   present.<c> ground truth: the cloud or its removed points hold >= min_points points
//               labelled c (an upper bound to compare context with, never a feature to
//               deploy).
#include <fstream>
#include <map>
#include <set>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/kernel/util.hpp"
#include "room_features.hpp"
#include "stages.hpp"

namespace ctx3d::place_learn {

namespace pf = place_features;

StageSpec Features::spec() {
  auto s = StageSpec("place.features",
                     "Per-room feature vectors for learned place classification: context statistics per class "
                     "(ctx.<class>.sc|cov50|cov70|cov90|top10|top100|max|mean), geometry from the points "
                     "(geom.floor_area|footprint_area|aspect|length|width|ceiling|free_floor) and ground-truth "
                     "presence (present.<class>); writes <prefix>room_features.csv.")
               .optional_gather_input(kProbabilities,
                             "optional: per-candidate context probabilities, one source per object class, every room")
               .optional_gather_input(kScenes,
                             "optional: the rooms in the world frame, for geom.*, present.* and the true place")
               .output(kFeatures, "scene, place, then one numeric column per feature")
               .param(Param::String(kPrefix, "").describe("prefix of the written file (room_features.csv)"))
               .param(Param::Int(kMinPoints, 30).range(1, 1e9).describe(
                   "a class is present in a room when its cloud and removed points hold at least this many points of it"))
               .param(Param::List(kClasses, "").describe(
                   "object classes to describe, in this order ('': every class of the probabilities, or without "
                   "probabilities every class named by the scenes)"));
  return s;
}

void Features::run(Context& ctx) {
  auto probs = ctx.all(kProbabilities);
  auto scenes = ctx.all(kScenes);
  if (probs.empty() && scenes.empty())
    throw Error("nothing to describe: connect 'probabilities' (ctx.* columns) and/or 'scenes' (geom.*, present.*)");

  // Room -> class -> probabilities; rooms in order of first appearance.
  std::map<std::string, std::map<std::string, std::shared_ptr<const Probabilities>>> by_room;
  std::vector<std::string> prob_rooms;
  std::set<std::string> prob_classes;
  for (auto& [key, pr] : probs) {
    std::string room = pr->scene_id.empty() ? key : pr->scene_id;
    if (pr->object_class.empty())
      throw Error("room '" + room + "': the probabilities name no object class (set svm.predict's object_class)");
    if (!pr->reached.empty() && pr->reached.size() != pr->p.size())
      throw Error("room '" + room + "', class '" + pr->object_class + "': " + std::to_string(pr->reached.size()) +
                  " reached flags for " + std::to_string(pr->p.size()) + " candidates");
    for (float p : pr->p)
      if (!std::isfinite(p))
        throw Error("room '" + room + "': a non-finite probability for class '" + pr->object_class + "'");
    if (!by_room.count(room)) prob_rooms.push_back(room);
    auto& slot = by_room[room][pr->object_class];
    if (slot) throw Error("room '" + room + "': two sources of probabilities for class '" + pr->object_class + "'");
    slot = pr;
    prob_classes.insert(pr->object_class);
  }

  std::map<std::string, std::shared_ptr<const Scene>> scene_of;
  std::vector<std::string> scene_rooms;
  std::set<std::string> scene_classes;
  for (auto& [key, s] : scenes) {
    std::string room = s->id.empty() ? key : s->id;
    if (scene_of.count(room)) throw Error("two scenes with the id '" + room + "'");
    if (!s->world_frame)
      throw Error("scene '" + room + "' is not in the world frame (z up, floor at z = 0): put scene.transform before place.features");
    scene_of[room] = s;
    scene_rooms.push_back(room);
    for (auto& [label, name] : s->classes)
      if (label != 0) scene_classes.insert(name);
  }

  // The classes and their column tokens.
  std::vector<std::string> classes = ctx.get(kClasses);
  if (!classes.empty()) {
    std::set<std::string> seen;
    for (auto& c : classes)
      if (!seen.insert(c).second) throw Error("classes: '" + c + "' is listed twice");
    if (!probs.empty())
      for (auto& c : classes)
        if (!prob_classes.count(c))
          throw Error("classes: no probabilities for class '" + c + "' (the probabilities are of: " +
                      join(std::vector<std::string>(prob_classes.begin(), prob_classes.end()), ", ") + ")");
  } else if (!probs.empty()) {
    classes.assign(prob_classes.begin(), prob_classes.end());
  } else {
    classes.assign(scene_classes.begin(), scene_classes.end());
  }
  std::map<std::string, std::string> owner;  // token -> class
  std::vector<std::string> tokens;
  for (auto& c : classes) {
    auto t = pf::token(c);
    if (t.empty()) throw Error("class '" + c + "' has no letters or digits to name its columns");
    if (owner.count(t)) throw Error("classes '" + owner[t] + "' and '" + c + "' both fold to the column token '" + t + "'");
    owner[t] = c;
    tokens.push_back(t);
  }

  // The rooms: the scenes when connected (every room with probabilities must be one).
  std::vector<std::string> rooms = scenes.empty() ? prob_rooms : scene_rooms;
  if (!scenes.empty())
    for (auto& r : prob_rooms)
      if (!scene_of.count(r)) throw Error("room '" + r + "' has probabilities but is not among the scenes");
  if (!probs.empty())
    for (auto& r : rooms)
      for (auto& c : classes)
        if (!by_room.count(r) || !by_room[r].count(c))
          throw Error("room '" + r + "' has no probabilities for class '" + c + "'");

  auto table = std::make_shared<Table>();
  table->columns = {"scene", "place"};
  static const char* kCtx[] = {"sc", "cov50", "cov70", "cov90", "top10", "top100", "max", "mean"};
  static const char* kGeom[] = {"floor_area", "footprint_area", "aspect", "length", "width", "ceiling", "free_floor"};
  if (!probs.empty())
    for (auto& t : tokens)
      for (auto* f : kCtx) table->columns.push_back("ctx." + t + "." + f);
  if (!scenes.empty()) {
    for (auto* f : kGeom) table->columns.push_back(std::string("geom.") + f);
    for (auto& t : tokens) table->columns.push_back("present." + t);
  }

  const std::size_t min_points = static_cast<std::size_t>(ctx.get(kMinPoints));
  std::map<std::string, std::size_t> present_rooms;
  std::size_t unreached = 0;
  for (std::size_t r = 0; r < rooms.size(); ++r) {
    ctx.progress(static_cast<double>(r), static_cast<double>(rooms.size()));
    const auto& room = rooms[r];
    std::shared_ptr<const Scene> scene = scene_of.count(room) ? scene_of[room] : nullptr;
    std::vector<std::string> row = {room, scene ? scene->room_type : ""};
    auto num = [&](double v) { row.push_back(Param::format_number(v)); };
    if (!probs.empty())
      for (auto& c : classes) {
        auto& pr = by_room[room][c];
        auto st = pf::class_stats(pr->p, pr->reached);
        if (st.reached == 0) {
          ++unreached;
          ctx.warn("room '" + room + "', class '" + c + "': no candidate was reached: its ctx columns are 0");
        }
        for (double v : {st.sc, st.cov50, st.cov70, st.cov90, st.top10, st.top100, st.max, st.mean}) num(v);
      }
    if (scene) {
      auto g = pf::room_geometry(*scene->cloud);
      if (g.points == 0) ctx.warn("scene '" + room + "' has no finite points: its geom columns are 0");
      for (double v : {g.floor_area, g.footprint_area, g.aspect, g.length, g.width, g.ceiling, g.free_floor}) num(v);
      for (auto& c : classes) {
        bool present = pf::labelled_points(*scene, scene->labels_of(c)) >= min_points;
        present_rooms[c] += present;
        num(present ? 1 : 0);
      }
    }
    table->rows.push_back(std::move(row));
  }
  ctx.progress(static_cast<double>(rooms.size()), static_cast<double>(rooms.size()));

  std::ofstream(ctx.output_file(ctx.get(kPrefix) + "room_features.csv")) << table->to_csv();
  ctx.metric("rooms", static_cast<double>(rooms.size()));
  ctx.metric("classes", static_cast<double>(classes.size()));
  ctx.metric("columns", static_cast<double>(table->columns.size() - 2));
  if (!probs.empty()) ctx.metric("unreached_room_classes", static_cast<double>(unreached));
  if (!scenes.empty()) {
    std::string note;
    for (auto& c : classes) note += (note.empty() ? "" : ", ") + c + " " + std::to_string(present_rooms[c]);
    ctx.info("present", "rooms with each class present: " + note);
  }
  ctx.out(kFeatures, table);
}

}  // namespace ctx3d::place_learn
