// place.kb — the place scorer's knowledge base: w_ij = p(place j | object i), written as
// kb.csv (columns object,place,weight,source,likelihood; docs/stages.md#place-kb). Sources
// (a list; several merge):
//  * rooms:   estimated from annotated training rooms (object present = at least min_points
//             labelled points), counts with add-alpha smoothing over the places seen;
//  * sunrgbd: from the SUN RGB-D statistics (../shared/data/kb): by Bayes,
//             p(type | class present) ∝ freq_in_type(class, type) · p(type), with p(type) the
//             frame counts of scene_labels.csv, normalised over the lift table's scene types;
//  * nyu40:   from the NYU40 presence per scene type of 646 NYU Depth v2 frames (the same
//             Bayes, p(type) from the frame counts; counts smoothed as for rooms).
// Pairs (thesis eq. 4.2): rows "a&b" with p(place | a and b present) from co-occurrence per
// room (rooms) or frame (nyu40). The arithmetic is in kb_sources.hpp (unit-tested).
// `classes` names the object classes to keep; "ours=theirs" maps a class name onto the
// source's name (e.g. "trash bin=bin").
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include "kb_sources.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;
using namespace ctx3d::placekb;

namespace {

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

std::string trim(const std::string& s) {
  auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

// The source's name for a requested one: as given, else through label_map (so
// "refridgerator" finds nyu40's "refrigerator"); "" when the source has neither.
std::string resolve(const Source& s, const LabelMap* lm, const std::string& theirs) {
  if (s.knows(theirs)) return theirs;
  if (lm && !lm->empty()) {
    auto m = map_class(lm, s.dataset.empty() ? "*" : s.dataset, theirs);
    if (s.knows(m)) return m;
  }
  return "";
}

std::string list_of(const std::set<std::string>& v) {
  std::string out;
  for (auto& x : v) out += (out.empty() ? "" : ", ") + x;
  return out;
}

class PlaceKb : public Stage {
 public:
  static constexpr Gather<Scene> kScenes{"scenes"};
  static constexpr Out<Table> kKb{"kb"};
  static constexpr Par<std::vector<std::string>> kSource{"source"};
  static constexpr Par<std::string> kSunrgbd{"sunrgbd"};
  static constexpr Par<std::string> kNyu40{"nyu40"};
  static constexpr Par<std::vector<std::string>> kClasses{"classes"};
  static constexpr Par<std::vector<std::string>> kPlaces{"places"};
  static constexpr Par<std::string> kLabelMap{"label_map"};
  static constexpr Par<std::string> kPlaceMap{"place_map"};
  static constexpr Par<std::vector<std::string>> kPairs{"pairs"};
  static constexpr Par<std::size_t> kPairsTop{"pairs_top"};
  static constexpr Par<std::size_t> kMinPoints{"min_points"};
  static constexpr Par<double> kAlpha{"alpha"};
  static constexpr Par<std::string> kFile{"file"};

  static StageSpec spec() {
    auto s = StageSpec("place.kb",
                       "Knowledge base for place scoring: w = p(place | object) (and of object pairs, thesis eq. 4.2), "
                       "from annotated rooms, the SUN RGB-D statistics or the NYU40 presence tables, several merged; "
                       "writes kb.csv (object,place,weight,source,likelihood).")
                 .optional_gather_input(kScenes, "annotated training rooms (source=rooms)")
                 .output(kKb, "object, place, weight, source, likelihood rows")
                 .param(Param::List(kSource, "rooms")
                            .elements_from({"rooms", "sunrgbd", "nyu40"})
                            .describe("rooms, sunrgbd, nyu40, or several ('nyu40,sunrgbd,rooms'): per object the "
                                      "weights of the sources that know it, averaged per place over the sources "
                                      "that have the place, renormalised"))
                 .param(Param::Path(kSunrgbd, "").describe("folder with scene_type_class_lift.csv and scene_labels.csv"))
                 .param(Param::Path(kNyu40, "").describe(
                     "folder with nyu40_presence_by_scene_type.csv (and nyu40_frame_classes.csv for pairs), e.g. "
                     "../shared/data/kb"))
                 .param(Param::List(kClasses, "").describe("object classes to keep; 'ours=theirs' renames (empty: all)"))
                 .param(Param::List(kPlaces, "").describe(
                     "place categories to keep, after place_map (empty: all); the weights are renormalised over them"))
                 .param(Param::Path(kLabelMap, "").describe(
                     "class synonyms CSV (dataset,dataset_class,ctx3d_class; e.g. graphs/labels/classes.csv) for the "
                     "nyu40 and sunrgbd names (refridgerator -> refrigerator)"))
                 .param(Param::Path(kPlaceMap, "").describe(
                     "scene-type synonyms CSV (dataset,dataset_place,ctx3d_place; e.g. graphs/labels/places.csv) for the "
                     "nyu40 and sunrgbd scene types (home_office -> office)"))
                 .param(Param::List(kPairs, "").describe(
                     "object pairs 'a&b' (thesis eq. 4.2: p(place | a and b present), from co-occurrence in rooms or "
                     "nyu40 frames), or 'auto': the pairs_top pairs of kept classes with the highest mutual information "
                     "with the place"))
                 .param(Param::Int(kPairsTop, 5).range(1, 10000).describe("pairs chosen by pairs=auto"))
                 .param(Param::Int(kMinPoints, 50).range(1, 1e9).describe("labelled points for an object to count as present"))
                 .param(Param::Float(kAlpha, 1).range(0, 1e6).describe(
                     "add-alpha smoothing of the counts of rooms (rooms) and frames (nyu40), singles and pairs"))
                 .param(Param::String(kFile, "kb.csv").describe("file written in the run folder"))
                 .with_version("2");  // 2: source and likelihood columns, nyu40, pairs, merging
    return s;
  }

  void run(Context& ctx) override {
    auto requested = class_pairs(ctx.get(kClasses));
    std::set<std::string> keep;
    for (auto& p : ctx.get(kPlaces)) keep.insert(p);
    double alpha = ctx.get(kAlpha);
    LabelMap classes, places;
    if (auto p = ctx.get(kLabelMap); !p.empty()) {
      ctx.read_file(p);
      classes.read(p, "dataset_class", "ctx3d_class");
    }
    if (auto p = ctx.get(kPlaceMap); !p.empty()) {
      ctx.read_file(p);
      places.read(p, "dataset_place", "ctx3d_place");
    }

    // Every source, in the order given.
    std::vector<Source> sources;
    std::set<std::string> names;
    for (auto& name : ctx.get(kSource)) {
      if (!names.insert(name).second) throw Error("source '" + name + "' is given twice");
      std::vector<std::string> read;
      if (name == "sunrgbd") {
        auto dir = ctx.get(kSunrgbd);
        if (dir.empty()) throw Error("source=sunrgbd needs the parameter 'sunrgbd' (the SUN RGB-D statistics folder)");
        sources.push_back(sunrgbd_source(dir, &classes, &places, keep, &read));
        ctx.info("places", std::to_string(sources.back().places.size()) + " SUN RGB-D scene types from " + sources.back().where);
      } else if (name == "nyu40") {
        auto dir = ctx.get(kNyu40);
        if (dir.empty()) throw Error("source=nyu40 needs the parameter 'nyu40' (the folder with nyu40_presence_by_scene_type.csv)");
        sources.push_back(nyu40_source(dir, &classes, &places, keep, alpha, &read));
        ctx.info("nyu40_places", list_of(sources.back().places));
      } else if (name == "rooms") {
        std::vector<std::shared_ptr<const Scene>> scenes;
        for (auto& [key, s] : ctx.all(kScenes)) scenes.push_back(s);
        if (scenes.empty()) throw Error("source=rooms needs annotated rooms on input 'scenes'");
        sources.push_back(rooms_source(scenes, ctx.get(kMinPoints), keep, alpha));
        if (sources.back().places.empty()) throw Error("none of the " + std::to_string(scenes.size()) + " rooms is of a kept place");
      } else {
        throw Error("source '" + name + "' is none of rooms, sunrgbd, nyu40");
      }
      for (auto& f : read) ctx.read_file(f);
      auto& s = sources.back();
      for (auto& n : s.notes) ctx.log(s.name + ": " + n);
      for (auto& p : keep)
        if (!s.places.count(p)) ctx.warn(s.name + " has no place '" + p + "'");
    }
    if (sources.empty()) throw Error("no source: set source to rooms, sunrgbd and/or nyu40");
    bool multi = sources.size() > 1;
    const Source* rooms = nullptr;
    for (auto& s : sources)
      if (s.name == "rooms") rooms = &s;

    // Singles.
    if (requested.empty()) {
      std::set<std::string> all;
      for (auto& s : sources)
        for (auto& [c, r] : s.rows) all.insert(c);
      for (auto& c : all) requested.emplace_back(c, c);
    }
    struct Out {
      Row row;
      std::string from;
    };
    std::map<std::string, Out> singles;
    std::map<std::string, std::string> theirs_of;  // ours -> theirs (for pairs)
    for (auto& [ours, theirs] : requested) {
      theirs_of[ours] = theirs;
      std::vector<const Row*> rows;
      std::string from;
      for (auto& s : sources) {
        auto n = resolve(s, &classes, theirs);
        if (n.empty()) continue;
        rows.push_back(&s.rows.at(n));
        from += (from.empty() ? "" : "+") + s.name;
      }
      if (rows.empty()) {
        if (rooms) {  // as rooms has always done: uniform weights, with a warning
          ctx.warn("class '" + theirs + "' is in none of the " + std::to_string(rooms->obs.size()) + " rooms" +
                   (multi ? " nor in the other sources" : "") + ": uniform weights");
          singles[ours] = {from_counts({}, rooms->per_place, alpha), "rooms"};
          continue;
        }
        std::string msg;
        for (auto& s : sources) {
          bool unseen = s.unseen.count(theirs) || s.unseen.count(map_class(&classes, s.dataset.empty() ? "*" : s.dataset, theirs));
          msg += msg.empty() ? "" : "; ";
          if (unseen) msg += s.where + ": class '" + theirs + "' occurs in no " + (keep.empty() ? "" : "kept ") + "scene type";
          else msg += s.where + ": no class '" + theirs + "' (it has: " + list_of(s.vocabulary) + ")";
        }
        throw Error(msg);
      }
      singles[ours] = {merge_rows(rows), from};
    }

    // Pairs.
    std::vector<const Source*> pair_sources;
    for (auto& s : sources)
      if (s.has_pairs()) pair_sources.push_back(&s);
    auto pair_list = ctx.get(kPairs);
    std::vector<std::pair<std::string, std::string>> pairs;  // ours names
    std::vector<std::string> comments;
    bool automatic = pair_list.size() == 1 && pair_list[0] == "auto";
    if (!pair_list.empty() && pair_sources.empty())
      throw Error("pairs need a source with co-occurrence per room or frame (rooms or nyu40); " +
                  std::string(sources.size() == 1 ? "source " : "sources ") + ctx.param("source").text() + " has none");
    auto theirs = [&](const std::string& ours) { return theirs_of.count(ours) ? theirs_of[ours] : ours; };
    if (automatic) {
      std::vector<std::pair<double, std::pair<std::string, std::string>>> ranked;
      for (auto a = singles.begin(); a != singles.end(); ++a)
        for (auto b = std::next(a); b != singles.end(); ++b) {
          double sum = 0;
          int n = 0;
          for (auto* s : pair_sources) {
            auto ra = resolve(*s, &classes, theirs(a->first)), rb = resolve(*s, &classes, theirs(b->first));
            if (ra.empty() || rb.empty()) continue;
            sum += pair_information(*s, ra, rb);
            ++n;
          }
          if (n > 0 && sum > 0) ranked.push_back({sum / n, {a->first, b->first}});
        }
      std::stable_sort(ranked.begin(), ranked.end(), [](auto& x, auto& y) { return x.first > y.first; });
      std::size_t top = ctx.get(kPairsTop);
      if (ranked.size() > top) ranked.resize(top);
      std::string chosen;
      for (auto& [mi, ab] : ranked) {
        pairs.push_back(ab);
        chosen += (chosen.empty() ? "" : "; ") + ab.first + "&" + ab.second + " " + Param::format_number(mi) + " bits";
      }
      if (pairs.empty()) ctx.warn("pairs=auto: no pair of kept classes occurs together and tells places apart");
      ctx.info("pairs", chosen);
      comments.push_back("pairs=auto, mutual information with the place: " + chosen);
    } else {
      for (auto& p : pair_list) {
        auto amp = p.find('&');
        std::string a = amp == std::string::npos ? "" : trim(p.substr(0, amp)), b = amp == std::string::npos ? "" : trim(p.substr(amp + 1));
        if (a.empty() || b.empty() || b.find('&') != std::string::npos)
          throw Error("pairs: '" + p + "' is not 'a&b' (two classes joined by '&') or 'auto'");
        pairs.emplace_back(a, b);
      }
    }
    std::vector<std::pair<std::string, Out>> pair_rows;
    for (auto& [a, b] : pairs) {
      std::vector<Row> rows;
      std::string from;
      for (auto* s : pair_sources) {
        auto ra = resolve(*s, &classes, theirs(a)), rb = resolve(*s, &classes, theirs(b));
        if (ra.empty() || rb.empty()) continue;
        auto r = pair_row(*s, ra, rb, alpha);
        if (r.total <= 0) continue;
        rows.push_back(r);
        from += (from.empty() ? "" : "+") + s->name;
      }
      if (rows.empty()) {
        ctx.warn("pair '" + a + "&" + b + "' never occurs together in " + ctx.param("source").text() + ": no rows");
        continue;
      }
      std::vector<const Row*> ptrs;
      for (auto& r : rows) ptrs.push_back(&r);
      pair_rows.push_back({a + "&" + b, {merge_rows(ptrs), from}});
    }

    auto t = std::make_shared<Table>();
    t->columns = {"object", "place", "weight", "source", "likelihood"};
    auto add = [&](const std::string& o, const Out& out) {
      for (auto& [p, v] : out.row.w)
        t->rows.push_back({o, p, Param::format_number(v), out.from,
                           out.row.q.count(p) ? Param::format_number(out.row.q.at(p)) : ""});
    };
    for (auto& [o, out] : singles) add(o, out);
    for (auto& [o, out] : pair_rows) add(o, out);
    std::ofstream file(ctx.output_file(ctx.get(kFile)));
    file << "# p(place | object) for ctx3d place.score; source=" << ctx.param("source").text() << "\n";
    file << "# likelihood = p(object present | place) (place.score method=presence_nb)\n";
    for (auto& c : comments) file << "# " << c << "\n";
    file << t->to_csv();
    ctx.metric("objects", static_cast<double>(singles.size()));
    ctx.metric("pairs", static_cast<double>(pair_rows.size()));
    ctx.out(kKb, t);
  }
};

}  // namespace

CTX3D_PLUGIN("place_kb", "1.0", PlaceKb)
