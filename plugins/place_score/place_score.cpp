// place.score — the thesis's place classifier (eqs. 4.3, 4.4) and three variants. For a
// room and each context class i, with C_i the candidates predicted as context of i
// (p >= threshold):
//   Sc_i = mean p(C_i) · |C_i| / |candidates|                                 (4.3)
// and for each place category j, with w_ij = p(place j | object i) from the knowledge base:
//   Spc_j = Σ_i w_ij · Sc_i, normalised by Σ_i w_ij so every place's score lies in [0, 1]
//   and places described by more objects are not favoured                     (4.4)
// Pair rows "a&b" of the knowledge base (eq. 4.2) vote like classes with Sc_ab =
// sqrt(Sc_a · Sc_b). method=calibrated standardises prior-corrected class scores over
// reference rooms and weighs them with centred weights; method=presence and presence_nb
// apply the knowledge base to ground-truth presence (the bound for perfect context). The
// arithmetic is in place_methods.hpp. The category is the arg max. With known room types:
// accuracy with a Wilson interval, recall per place and a confusion matrix.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "../common/csv.hpp"
#include "ctx3d/plugin.hpp"
#include "place_methods.hpp"

using namespace ctx3d;
using namespace ctx3d::place;
using json = nlohmann::json;

namespace {

using Probs = std::map<std::string, std::map<std::string, std::shared_ptr<const Probabilities>>>;  // room -> class -> p

// Every room's probabilities per class, with the checks the scorer has always made.
Probs group(const std::vector<std::pair<std::string, std::shared_ptr<const Probabilities>>>& items, const std::string& what) {
  Probs out;
  for (auto& [key, pr] : items) {
    std::string room = pr->scene_id.empty() ? key : pr->scene_id;
    if (pr->object_class.empty()) throw Error(what + "scene '" + room + "': the probabilities name no object class (set svm.predict's object_class)");
    if (out[room].count(pr->object_class))
      throw Error(what + "scene '" + room + "': two sources of probabilities for class '" + pr->object_class + "'");
    if (pr->p.empty()) throw Error(what + "scene '" + room + "': no candidates for class '" + pr->object_class + "'");
    for (float p : pr->p)
      if (!std::isfinite(p)) throw Error(what + "scene '" + room + "': a non-finite probability for class '" + pr->object_class + "'");
    out[room][pr->object_class] = pr;
  }
  return out;
}

class PlaceScore : public Stage {
 public:
  static constexpr Gather<Probabilities> kProbabilities{"probabilities"};
  static constexpr Gather<Scene> kScenes{"scenes"};
  static constexpr In<Table> kKb{"kb"};
  static constexpr Gather<Probabilities> kReference{"reference"};
  static constexpr Gather<Scene> kReferenceScenes{"reference_scenes"};
  static constexpr Out<Table> kPlaces{"places"};
  static constexpr Out<Metrics> kMetrics{"metrics"};
  static constexpr Par<std::string> kKbFile{"kb_file"};
  static constexpr Par<std::string> kMethod{"method"};
  static constexpr Par<double> kThreshold{"threshold"};
  static constexpr Par<bool> kUsePairs{"use_pairs"};
  static constexpr Par<double> kPiTrain{"pi_train"};
  static constexpr Par<double> kPiRoom{"pi_room"};
  static constexpr Par<double> kPresenceL2{"presence_l2"};
  static constexpr Par<int> kTopK{"top_k"};
  static constexpr Par<std::size_t> kMinPoints{"min_points"};
  static constexpr Par<std::string> kPrefix{"prefix"};

  static StageSpec spec() {
    auto s = StageSpec("place.score",
                       "Place category of each room from its context predictions (thesis eqs. 4.3, 4.4; pairs 4.2) and a "
                       "knowledge base p(place | object), or calibrated scores, or ground-truth presence; accuracy, "
                       "recall per place and confusion matrix when room types are known.")
                 .optional_gather_input(kProbabilities, "per-candidate context probabilities: one source per object class "
                               "(method=presence, presence_nb: optional, only names the classes that vote)")
                 .optional_gather_input(kScenes, "optional: the rooms, for their true place category (method=presence, presence_nb: "
                               "required, the rooms scored)")
                 .optional_input(kKb, "optional: knowledge base (object, place, weight[, likelihood]) from place.kb")
                 .optional_gather_input(kReference, "optional (method=calibrated): probabilities on reference rooms, e.g. "
                               "validation rooms, one source per class; unconnected: the scored rooms themselves")
                 .optional_gather_input(kReferenceScenes, "optional (method=calibrated_nb): the reference rooms, whose "
                               "labels say which hold each class (else the reference probabilities' candidate labels)")
                 .output(kPlaces, "per room: true and predicted place, Sc per class, score per place")
                 .output(kMetrics, "accuracy, its Wilson 95% interval, recall per place, rooms scored")
                 .param(Param::Path(kKbFile, "").describe("knowledge-base CSV (object,place,weight), used when input kb is unconnected"))
                 .param(Param::Enum(kMethod, "thesis", {"thesis", "calibrated", "calibrated_nb", "presence", "presence_nb"})
                            .describe("thesis: eqs. 4.3, 4.4; calibrated: prior-corrected scores standardised over reference "
                                      "rooms, centred weights; calibrated_nb: those scores turned into P(present) on the reference "
                                      "rooms' labels, naive Bayes with the KB's p(object | place); presence: eq. 4.4 on ground-truth "
                                      "presence; presence_nb: naive Bayes on presence and absence with the KB's likelihood"))
                 .param(Param::Float(kThreshold, 0.5).range(0, 1).describe("p at or above which a candidate is predicted as context (thesis)"))
                 .param(Param::Bool(kUsePairs, true).describe("let the knowledge base's pair rows (a&b) vote"))
                 .param(Param::Float(kPiTrain, 1.0 / 3).range(1e-6, 1 - 1e-6).describe(
                     "calibrated: positive share the probabilities were trained at (samples.balance k=2: 1/3)"))
                 .param(Param::Float(kPiRoom, 0.005).range(1e-6, 1 - 1e-6).describe(
                     "calibrated: prior of a candidate being a class's context in a room"))
                 .param(Param::Int(kTopK, 0).range(0, 1e9).describe(
                     "calibrated: 0 scores a class by the mean prior-corrected probability over all the room's candidates; "
                     "k > 0 by the mean of its k highest (a count, not a share, so a small room is not favoured)"))
                 .param(Param::Float(kPresenceL2, 1).range(0, 1e6).describe(
                     "calibrated_nb: L2 penalty on the slope of each class's presence curve (scores standardised)"))
                 .param(Param::Int(kMinPoints, 50).range(1, 1e9).describe(
                     "presence, presence_nb: labelled points (cloud and removed) for a class to count as present"))
                 .param(Param::String(kPrefix, "").describe("prefix of the written files (places.csv, places.json)"))
                 .with_version("2");  // 2: methods, pairs, recall and Wilson interval
    return s;
  }

  void run(Context& ctx) override {
    Kb kb;
    if (ctx.connected(kKb)) {
      auto t = ctx.in(kKb);
      kb = kb_from(t->columns, t->rows, "input 'kb'");
    } else {
      auto path = ctx.get(kKbFile);
      if (path.empty()) throw Error("no knowledge base: connect input 'kb' or set kb_file");
      ctx.read_file(path);
      auto f = csv::read(path);
      kb = kb_from(f.header, f.rows, path);
    }
    const auto method = ctx.get(kMethod);
    const bool from_presence = method == "presence" || method == "presence_nb";
    const bool calibrated = method == "calibrated" || method == "calibrated_nb";
    const bool needs_q = method == "presence_nb" || method == "calibrated_nb";  // the KB's p(object | place)
    double thr = ctx.get(kThreshold);

    Probs probs = group(ctx.all(kProbabilities), "");
    std::map<std::string, std::shared_ptr<const Scene>> scenes;
    for (auto& [key, s] : ctx.all(kScenes)) scenes[s->id] = s;
    std::set<std::string> classes;  // the classes with predictions
    for (auto& [room, per] : probs)
      for (auto& [c, pr] : per) classes.insert(c);

    // The rooms scored and the classes that may vote.
    std::vector<std::string> rooms;
    if (from_presence) {
      if (scenes.empty()) throw Error("method=" + method + " needs the rooms on input 'scenes' (their labels give presence)");
      for (auto& [id, s] : scenes) rooms.push_back(id);
      if (classes.empty())
        for (auto& [o, row] : kb.w) {
          std::string a, b;
          if (!split_pair(o, a, b)) classes.insert(o);
        }
    } else {
      if (probs.empty()) throw Error("no probabilities to score");
      for (auto& [room, per] : probs) rooms.push_back(room);
    }
    std::vector<std::string> used, pairs;  // voting classes, then voting pairs
    for (auto& c : classes) {
      if (!kb.w.count(c)) {
        ctx.warn("class '" + c + "' is not in the knowledge base: it does not vote");
        continue;
      }
      if (needs_q) {
        bool all = kb.q.count(c) > 0;
        for (auto& p : kb.places) all = all && kb.q[c].count(p);
        if (!all) {
          ctx.warn("class '" + c + "' has no likelihood p(object | place) for every place: it does not vote");
          continue;
        }
      }
      used.push_back(c);
    }
    if (used.empty()) {
      if (needs_q)
        throw Error("no class has a likelihood p(object | place) in the knowledge base (column 'likelihood': place.kb "
                    "writes it for source=rooms and nyu40): method=" + method + " needs it");
      throw Error("none of the predicted classes is in the knowledge base");
    }
    const bool with_pairs = ctx.get(kUsePairs) && !needs_q;
    for (auto& [o, row] : kb.w) {
      std::string a, b;
      if (split_pair(o, a, b)) {
        if (!with_pairs) continue;
        if (std::find(used.begin(), used.end(), a) != used.end() && std::find(used.begin(), used.end(), b) != used.end())
          pairs.push_back(o);
        else ctx.warn("knowledge-base pair '" + o + "': a class of it does not vote, so neither does the pair");
      } else if (!classes.count(o)) {
        ctx.warn("knowledge-base class '" + o + "' has no context predictions: it does not vote");
      }
    }
    std::vector<std::string> features = used;
    features.insert(features.end(), pairs.begin(), pairs.end());

    // Per room: the class and pair scores.
    double pi_train = ctx.get(kPiTrain), pi_room = ctx.get(kPiRoom);
    const int top_k = ctx.get(kTopK);
    std::size_t min_points = ctx.get(kMinPoints);
    auto scores_of = [&](const std::map<std::string, std::shared_ptr<const Probabilities>>* per, const Scene* scene) {
      std::map<std::string, double> v;
      for (auto& c : used) {
        if (scene) {
          v[c] = present(*scene, c, min_points) ? 1.0 : 0.0;
        } else if (per && per->count(c)) {
          auto& p = per->at(c)->p;
          v[c] = !calibrated ? thesis_sc(p, thr)
                 : top_k > 0 ? calibrated_top_sc(p, pi_train, pi_room, static_cast<std::size_t>(top_k))
                             : calibrated_sc(p, pi_train, pi_room);
        }
      }
      for (auto& o : pairs) {
        std::string a, b;
        split_pair(o, a, b);
        if (v.count(a) && v.count(b)) v[o] = pair_score(v[a], v[b]);
      }
      return v;
    };
    std::map<std::string, std::map<std::string, double>> sc;
    for (auto& room : rooms)
      sc[room] = from_presence ? scores_of(nullptr, scenes.at(room).get()) : scores_of(&probs.at(room), nullptr);

    // Calibrated: each feature standardised over the reference rooms.
    // The share of labelled candidates that are context: what pi_room stands for.
    double pos = 0, lab = 0;
    for (auto& [room, per] : probs)
      for (auto& [c, pr] : per)
        for (auto l : pr->label)
          if (l != 0) lab += 1, pos += l > 0;
    if (lab > 0)
      ctx.info("positive_share", Param::format_number(pos / lab) + " of " + Param::format_number(lab) +
                                     " labelled candidates are context (pi_room " + Param::format_number(pi_room) + ")");
    std::map<std::string, Standard> ref;
    if (!calibrated && ctx.connected(kReference))
      ctx.warn("input 'reference' is used by method=calibrated and calibrated_nb only; method=" + method + " ignores it");
    if (method == "calibrated_nb" && !ctx.connected(kReference))
      throw Error("method=calibrated_nb needs input 'reference': labelled rooms (not the scored ones) to fit P(present | score) on");
    std::map<std::string, Presence> presence_of;  // calibrated_nb: per class
    if (calibrated) {
      std::map<std::string, std::map<std::string, double>> ref_sc;
      std::map<std::string, std::map<std::string, int>> ref_present;  // room -> class -> holds it
      std::map<std::string, std::shared_ptr<const Scene>> ref_scenes;
      for (auto& [key, sc] : ctx.all(kReferenceScenes)) ref_scenes[sc->id] = sc;
      if (!ref_scenes.empty() && method != "calibrated_nb")
        ctx.warn("input 'reference_scenes' is used by method=calibrated_nb only; method=" + method + " ignores it");
      if (ctx.connected(kReference)) {
        auto refp = group(ctx.all(kReference), "input 'reference': ");
        if (refp.empty()) throw Error("input 'reference' holds no probabilities");
        for (auto& [room, per] : refp) {
          ref_sc[room] = scores_of(&per, nullptr);
          if (method != "calibrated_nb") continue;
          // Presence: the room's own labels (cloud and removed points), else its candidates'.
          auto rs = ref_scenes.find(room);
          for (auto& [c, pr] : per) {
            if (rs != ref_scenes.end()) {
              ref_present[room][c] = present(*rs->second, c, min_points);
            } else if (!pr->label.empty()) {
              ref_present[room][c] = std::any_of(pr->label.begin(), pr->label.end(), [](auto l) { return l > 0; });
            } else {
              throw Error("input 'reference': scene '" + room + "': the probabilities of class '" + c + "' carry no labels" +
                          (ref_scenes.empty() ? std::string(" and input 'reference_scenes' is not connected")
                                              : " and input 'reference_scenes' does not hold this room") +
                          "; method=calibrated_nb needs to know which reference rooms hold each class");
            }
          }
        }
        ctx.info("reference", std::to_string(refp.size()) + " reference rooms");
      } else {
        ref_sc = sc;
        ctx.warn("method=calibrated without input 'reference': the scores are standardised over the " +
                 std::to_string(sc.size()) + " rooms scored themselves");
      }
      for (auto& f : features) {
        std::vector<double> v;
        for (auto& [room, per] : ref_sc)
          if (per.count(f)) v.push_back(per.at(f));
        ref[f] = standard(v);
        if (!ref[f].usable())
          ctx.warn("'" + f + "' varies over fewer than 2 reference rooms (" + std::to_string(v.size()) + " with it): it does not vote");
      }
      if (method == "calibrated_nb") {
        const double l2 = ctx.get(kPresenceL2);
        for (auto& f : features) {
          std::vector<double> z;
          std::vector<int> y;
          for (auto& [room, per] : ref_sc)
            if (per.count(f) && ref_present[room].count(f)) {
              z.push_back(ref[f].z(per.at(f)));
              y.push_back(ref_present[room][f]);
            }
          auto fit = fit_presence(z, y, l2);
          if (!ref[f].usable() || !fit.usable) {
            ctx.warn("'" + f + "': the reference rooms are all with or all without it (or it does not vary): it does not vote");
            continue;
          }
          presence_of[f] = fit;
          ctx.info("presence." + f, "P(present | z) = 1 / (1 + exp(-(" + Param::format_number(fit.a) + " + " +
                                        Param::format_number(fit.b) + " z))) over " + std::to_string(z.size()) + " reference rooms");
        }
      }
    }

    auto table = std::make_shared<Table>();
    table->columns = {"scene", "true_place", "predicted_place"};
    for (auto& f : features) table->columns.push_back("Sc." + f);
    if (calibrated)
      for (auto& f : features) table->columns.push_back("z." + f);
    if (method == "calibrated_nb")
      for (auto& f : features) table->columns.push_back("p_present." + f);
    for (auto& p : kb.places) table->columns.push_back("score." + p);
    json j;
    j["method"] = method;
    std::map<std::string, std::map<std::string, int>> confusion;  // truth -> predicted -> rooms
    std::map<std::string, std::pair<int, int>> per_place;        // truth -> (correct, rooms)
    int known = 0, correct = 0;
    for (auto& room : rooms) {
      auto& per = sc[room];
      std::map<std::string, double> score, z, pi;
      if (calibrated)
        for (auto& f : features)
          if (per.count(f)) z[f] = ref[f].z(per[f]);
      if (method == "calibrated") {
        score = centred_places(kb, z, features);
      } else if (method == "calibrated_nb") {
        for (auto& [f, fit] : presence_of)
          if (z.count(f)) pi[f] = fit.p(z[f]);
        score = soft_nb_places(kb, pi, features);
      } else if (method == "presence_nb") {
        score = nb_places(kb, per, features);
      } else {
        score = thesis_places(kb, per, features);
      }
      std::string best = argmax(score);
      std::string t = scenes.count(room) ? scenes[room]->room_type : "";
      std::vector<std::string> row = {room, t, best};
      for (auto& f : features) row.push_back(Param::format_number(value_of(per, f)));
      if (calibrated)
        for (auto& f : features) row.push_back(Param::format_number(value_of(z, f)));
      if (method == "calibrated_nb")
        for (auto& f : features) row.push_back(pi.count(f) ? Param::format_number(pi[f]) : std::string());
      for (auto& p : kb.places) row.push_back(Param::format_number(score[p]));
      table->rows.push_back(row);
      j["rooms"][room] = {{"true_place", t}, {"predicted_place", best}, {"Sc", per}, {"score", score}};
      if (calibrated) j["rooms"][room]["z"] = z;
      if (method == "calibrated_nb") j["rooms"][room]["p_present"] = pi;
      if (!t.empty()) {
        ++known;
        correct += t == best;
        confusion[t][best] += 1;
        per_place[t].first += t == best;
        per_place[t].second += 1;
        if (!kb.places.count(t)) ctx.warn("room '" + room + "' is a '" + t + "', a place the knowledge base does not have");
      }
    }
    auto m = std::make_shared<Metrics>();
    m->set("rooms", static_cast<double>(rooms.size()));
    if (known > 0) {
      auto ci = wilson(correct, known);
      m->set("accuracy", static_cast<double>(correct) / known);
      m->set("rooms_with_truth", known);
      m->set("accuracy_lo", ci.first);
      m->set("accuracy_hi", ci.second);
      for (auto& [p, cn] : per_place) {
        m->set("recall." + p, static_cast<double>(cn.first) / cn.second);
        j["recall"][p] = static_cast<double>(cn.first) / cn.second;
      }
      j["accuracy"] = static_cast<double>(correct) / known;
      j["accuracy_wilson95"] = {ci.first, ci.second};
      j["confusion"] = confusion;
      std::set<std::string> labels(kb.places);
      for (auto& [t, row] : confusion) labels.insert(t);
      std::ofstream cm(ctx.output_file(ctx.get(kPrefix) + "confusion.csv"));
      cm << "true\\predicted";
      for (auto& l : labels) cm << "," << l;
      cm << "\n";
      for (auto& t : labels) {
        cm << t;
        for (auto& l : labels) cm << "," << (confusion.count(t) && confusion[t].count(l) ? confusion[t][l] : 0);
        cm << "\n";
      }
    } else if (ctx.connected(kScenes)) {
      ctx.warn("no room has a known place category: no accuracy");
    }
    auto prefix = ctx.get(kPrefix);
    std::ofstream(ctx.output_file(prefix + "places.csv")) << table->to_csv();
    std::ofstream(ctx.output_file(prefix + "places.json")) << j.dump(2) << "\n";
    for (auto& kv : m->values) ctx.metric(kv.first, kv.second);
    ctx.out(kPlaces, table);
    ctx.out(kMetrics, m);
  }
};

}  // namespace

CTX3D_PLUGIN("place_score", "1.0", PlaceScore)
