// place.score — the thesis's place classifier (eqs. 4.3, 4.4). For a room and each context
// class i, with C_i the candidates predicted as context of i (p >= threshold):
//   Sc_i = mean p(C_i) · |C_i| / |candidates|                                 (4.3)
// and for each place category j, with w_ij = p(place j | object i) from the knowledge base:
//   Spc_j = Σ_i w_ij · Sc_i, normalised by Σ_i w_ij so every place's score lies in [0, 1]
//   and places described by more objects are not favoured                     (4.4)
// The category is the arg max. With known room types: accuracy and a confusion matrix.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "../common/csv.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;
using json = nlohmann::json;

namespace {

using Weights = std::map<std::string, std::map<std::string, double>>;  // object -> place -> w

Weights weights_from(const std::vector<std::string>& columns, const std::vector<std::vector<std::string>>& rows,
                     const std::string& where) {
  int co = -1, cp = -1, cw = -1;
  for (std::size_t k = 0; k < columns.size(); ++k) {
    if (columns[k] == "object") co = static_cast<int>(k);
    if (columns[k] == "place") cp = static_cast<int>(k);
    if (columns[k] == "weight") cw = static_cast<int>(k);
  }
  if (co < 0 || cp < 0 || cw < 0) throw Error(where + ": a knowledge base needs the columns object, place, weight");
  Weights w;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    double v;
    try {
      v = std::stod(rows[r][cw]);
    } catch (...) {
      throw Error(where + ": row " + std::to_string(r + 1) + ": weight '" + rows[r][cw] + "' is not a number");
    }
    if (!std::isfinite(v) || v < 0) throw Error(where + ": row " + std::to_string(r + 1) + ": weight must be >= 0");
    w[rows[r][co]][rows[r][cp]] = v;
  }
  if (w.empty()) throw Error(where + ": the knowledge base is empty");
  return w;
}

class PlaceScore : public Stage {
 public:
  static StageSpec spec() {
    auto s = StageSpec("place.score",
                       "Place category of each room from its context predictions (thesis eqs. 4.3, 4.4) and a "
                       "knowledge base p(place | object); accuracy and confusion matrix when room types are known.")
                 .gather_input("probabilities", "probabilities", "per-candidate context probabilities: one source per object class")
                 .gather_input("scenes", "scene", "optional: the rooms, for their true place category")
                 .input("kb", "table", "optional: knowledge base (object, place, weight) from place.kb")
                 .output("places", "table", "per room: true and predicted place, Sc per class, score per place")
                 .output("metrics", "metrics", "accuracy and rooms scored")
                 .param(Param::Path("kb_file", "").describe("knowledge-base CSV (object,place,weight), used when input kb is unconnected"))
                 .param(Param::Float("threshold", 0.5).range(0, 1).describe("p at or above which a candidate is predicted as context"))
                 .param(Param::String("prefix", "").describe("prefix of the written files (places.csv, places.json)"));
    s.inputs[1].optional = true;
    s.inputs[2].optional = true;
    return s;
  }

  void run(Context& ctx) override {
    Weights w;
    if (ctx.connected("kb")) {
      auto t = ctx.input<Table>("kb");
      w = weights_from(t->columns, t->rows, "input 'kb'");
    } else {
      auto path = ctx.get<std::string>("kb_file");
      if (path.empty()) throw Error("no knowledge base: connect input 'kb' or set kb_file");
      ctx.read_file(path);
      auto f = csv::read(path);
      w = weights_from(f.header, f.rows, path);
    }
    std::set<std::string> places;
    for (auto& [o, row] : w)
      for (auto& [p, v] : row) places.insert(p);
    double thr = ctx.get<double>("threshold");

    // Rooms -> class -> Sc.
    std::map<std::string, std::map<std::string, double>> sc;
    std::set<std::string> classes;
    for (auto& [key, pr] : ctx.gather<Probabilities>("probabilities")) {
      std::string room = pr->scene_id.empty() ? key : pr->scene_id;
      if (pr->object_class.empty()) throw Error("scene '" + room + "': the probabilities name no object class (set svm.predict's object_class)");
      if (sc[room].count(pr->object_class))
        throw Error("scene '" + room + "': two sources of probabilities for class '" + pr->object_class + "'");
      if (pr->p.empty()) throw Error("scene '" + room + "': no candidates for class '" + pr->object_class + "'");
      double sum = 0, n = 0;
      for (float p : pr->p) {
        if (!std::isfinite(p)) throw Error("scene '" + room + "': a non-finite probability for class '" + pr->object_class + "'");
        if (p >= thr) sum += p, n += 1;
      }
      sc[room][pr->object_class] = n > 0 ? (sum / n) * (n / pr->p.size()) : 0.0;
      classes.insert(pr->object_class);
    }
    if (sc.empty()) throw Error("no probabilities to score");
    std::vector<std::string> used;
    for (auto& c : classes) {
      if (w.count(c)) used.push_back(c);
      else ctx.warn("class '" + c + "' is not in the knowledge base: it does not vote");
    }
    if (used.empty()) throw Error("none of the predicted classes is in the knowledge base");
    for (auto& [o, row] : w)
      if (!classes.count(o)) ctx.warn("knowledge-base class '" + o + "' has no context predictions: it does not vote");

    std::map<std::string, std::string> truth;
    for (auto& [key, s] : ctx.gather<Scene>("scenes")) truth[s->id] = s->room_type;

    auto table = std::make_shared<Table>();
    table->columns = {"scene", "true_place", "predicted_place"};
    for (auto& c : used) table->columns.push_back("Sc." + c);
    for (auto& p : places) table->columns.push_back("score." + p);
    json j;
    std::map<std::string, std::map<std::string, int>> confusion;  // truth -> predicted -> rooms
    int known = 0, correct = 0;
    for (auto& [room, per] : sc) {
      std::map<std::string, double> score;
      for (auto& p : places) {
        double num = 0, den = 0;
        for (auto& c : used) {
          double wij = w[c].count(p) ? w[c][p] : 0.0;
          num += wij * (per.count(c) ? per[c] : 0.0);
          den += wij;
        }
        score[p] = den > 0 ? num / den : 0.0;
      }
      // Arg max; exact ties go to the alphabetically first place (deterministic).
      std::string best;
      for (auto& [p, v] : score)
        if (best.empty() || v > score[best]) best = p;
      std::string t = truth.count(room) ? truth[room] : "";
      std::vector<std::string> row = {room, t, best};
      for (auto& c : used) row.push_back(Param::format_number(per.count(c) ? per[c] : 0.0));
      for (auto& p : places) row.push_back(Param::format_number(score[p]));
      table->rows.push_back(row);
      j["rooms"][room] = {{"true_place", t}, {"predicted_place", best}, {"Sc", per}, {"score", score}};
      if (!t.empty()) {
        ++known;
        correct += t == best;
        confusion[t][best] += 1;
        if (!places.count(t)) ctx.warn("room '" + room + "' is a '" + t + "', a place the knowledge base does not have");
      }
    }
    auto m = std::make_shared<Metrics>();
    m->set("rooms", static_cast<double>(sc.size()));
    if (known > 0) {
      m->set("accuracy", static_cast<double>(correct) / known);
      m->set("rooms_with_truth", known);
      j["accuracy"] = static_cast<double>(correct) / known;
      j["confusion"] = confusion;
      std::set<std::string> labels(places);
      for (auto& [t, row] : confusion) labels.insert(t);
      std::ofstream cm(ctx.output_file(ctx.get<std::string>("prefix") + "confusion.csv"));
      cm << "true\\predicted";
      for (auto& l : labels) cm << "," << l;
      cm << "\n";
      for (auto& t : labels) {
        cm << t;
        for (auto& l : labels) cm << "," << (confusion.count(t) && confusion[t].count(l) ? confusion[t][l] : 0);
        cm << "\n";
      }
    } else if (ctx.connected("scenes")) {
      ctx.warn("no room has a known place category: no accuracy");
    }
    auto prefix = ctx.get<std::string>("prefix");
    std::ofstream(ctx.output_file(prefix + "places.csv")) << table->to_csv();
    std::ofstream(ctx.output_file(prefix + "places.json")) << j.dump(2) << "\n";
    for (auto& kv : m->values) ctx.metric(kv.first, kv.second);
    ctx.output("places", table);
    ctx.output("metrics", m);
  }
};

}  // namespace

CTX3D_PLUGIN("place_score", "1.0", PlaceScore)
