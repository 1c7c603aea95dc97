// place.classify — a place.train model on held-out rooms: per room the probability of each
// place and the arg max; with true places, accuracy with its Wilson 95% interval, recall
// per place, a confusion matrix and the chance baseline (share of the most frequent true
// place: what always guessing that place would score).
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/kernel/util.hpp"
#include "logistic.hpp"
#include "stages.hpp"

namespace ctx3d::place_learn {

namespace lr = place_lr;
using json = nlohmann::json;

StageSpec Classify::spec() {
  return StageSpec("place.classify",
                   "Place category of held-out rooms from a place.train model and their place.features rows; "
                   "accuracy (Wilson 95% interval), recall per place, confusion matrix and the most-frequent-place "
                   "chance baseline when true places are known; writes places.csv, confusion.csv, places.json.")
      .input("model", "model", "from place.train (format ctx3d-place-lr/1)")
      .input("features", "table", "held-out rooms: scene, place (may be empty), the model's columns")
      .output("places", "table", "scene, true_place, predicted_place, p.<place> per place of the model")
      .output("metrics", "metrics", "accuracy, accuracy_lo, accuracy_hi, rooms, rooms_with_truth, recall.<place>, chance")
      .param(Param::String("prefix", "").describe("prefix of the written files (places.csv, confusion.csv, places.json)"));
}

void Classify::run(Context& ctx) {
  auto model = ctx.input<Model>("model");
  if (model->format != lr::kFormat)
    throw Error("input 'model' is a '" + model->format + "' model, not a place.train model (" + lr::kFormat + ")");
  lr::Model m;
  try {
    m = lr::from_payload(model->payload);
  } catch (const lr::LrError& e) {
    throw Error(std::string("input 'model': ") + e.what());
  }
  auto t = ctx.input<Table>("features");
  int c_scene = column_index(*t, "scene"), c_place = column_index(*t, "place");
  if (c_scene < 0) throw Error("input 'features' needs the column scene (place.features makes it)");
  std::vector<std::size_t> cols;
  std::vector<std::string> missing;
  for (auto& c : m.columns) {
    int k = column_index(*t, c);
    if (k < 0) missing.push_back(c);
    else cols.push_back(static_cast<std::size_t>(k));
  }
  if (!missing.empty())
    throw Error("input 'features' lacks " + std::to_string(missing.size()) + " of the model's columns: " + join(missing, ", "));
  std::set<std::string> known(m.places.begin(), m.places.end());

  auto table = std::make_shared<Table>();
  table->columns = {"scene", "true_place", "predicted_place"};
  for (auto& p : m.places) table->columns.push_back("p." + p);
  json j;
  j["model"] = {{"places", m.places}, {"columns", m.columns}, {"lambda", m.lambda}};
  if (model->meta.count("cv_accuracy")) j["model"]["cv_accuracy"] = std::stod(model->meta.at("cv_accuracy"));
  j["rooms"] = json::object();
  std::map<std::string, std::map<std::string, int>> confusion;  // truth -> predicted -> rooms
  std::map<std::string, int> truth_count, truth_correct;
  std::set<std::string> unseen;
  int known_rooms = 0, correct = 0;
  for (std::size_t r = 0; r < t->rows.size(); ++r) {
    if (t->rows[r].size() != t->columns.size())
      throw Error("input 'features': row " + std::to_string(r + 1) + " has " + std::to_string(t->rows[r].size()) +
                  " cells for " + std::to_string(t->columns.size()) + " columns");
    std::vector<double> x;
    for (auto c : cols) x.push_back(cell_number(*t, r, c, "input 'features'"));
    auto p = lr::predict(m, x);
    const std::string& room = t->rows[r][static_cast<std::size_t>(c_scene)];
    std::string truth = c_place >= 0 ? t->rows[r][static_cast<std::size_t>(c_place)] : "";
    const std::string& best = m.places[static_cast<std::size_t>(lr::argmax(p))];
    std::vector<std::string> row = {room, truth, best};
    json pj;
    for (std::size_t k = 0; k < p.size(); ++k) {
      row.push_back(Param::format_number(p[k]));
      pj[m.places[k]] = p[k];
    }
    table->rows.push_back(std::move(row));
    j["rooms"][room] = {{"true_place", truth}, {"predicted_place", best}, {"p", pj}};
    if (truth.empty()) continue;
    ++known_rooms;
    ++truth_count[truth];
    confusion[truth][best] += 1;
    if (truth == best) ++correct, ++truth_correct[truth];
    if (!known.count(truth)) {
      unseen.insert(truth);
      ctx.warn("room '" + room + "' is a '" + truth + "', a place the model was never trained on: counted wrong");
    }
  }
  if (t->rows.empty()) ctx.warn("input 'features' has no rooms");

  auto metrics = std::make_shared<Metrics>();
  metrics->set("rooms", static_cast<double>(t->rows.size()));
  metrics->set("rooms_with_truth", known_rooms);
  auto prefix = ctx.get<std::string>("prefix");
  if (known_rooms > 0) {
    double acc = static_cast<double>(correct) / known_rooms;
    auto ci = lr::wilson(correct, known_rooms);
    metrics->set("accuracy", acc);
    metrics->set("accuracy_lo", ci.first);
    metrics->set("accuracy_hi", ci.second);
    // Chance: always answering the most frequent true place (ties: alphabetically first).
    std::string mode;
    for (auto& [p, n] : truth_count)
      if (mode.empty() || n > truth_count[mode]) mode = p;
    double chance = static_cast<double>(truth_count[mode]) / known_rooms;
    metrics->set("chance_most_frequent_place", chance);
    for (auto& [p, n] : truth_count) metrics->set("recall." + p, static_cast<double>(truth_correct[p]) / n);
    metrics->set("rooms_unseen_place", static_cast<double>([&] {
      int n = 0;
      for (auto& u : unseen) n += truth_count[u];
      return n;
    }()));
    j["accuracy"] = {{"value", acc}, {"wilson95", {ci.first, ci.second}}, {"correct", correct}, {"rooms", known_rooms}};
    j["chance"] = {{"kind", "share of the most frequent true place (always answering it)"},
                   {"place", mode},
                   {"value", chance}};
    json rec;
    for (auto& [p, n] : truth_count)
      rec[p] = {{"value", static_cast<double>(truth_correct[p]) / n}, {"rooms", n}, {"seen_in_training", known.count(p) > 0}};
    j["recall"] = rec;
    j["confusion"] = confusion;
    ctx.info("chance", "most frequent true place '" + mode + "': " + std::to_string(truth_count[mode]) + " of " +
                           std::to_string(known_rooms) + " rooms");
  } else {
    ctx.warn("no room has a known place: no accuracy");
  }
  // The confusion matrix over the model's places and every true place (rows true).
  {
    std::set<std::string> labels(known);
    for (auto& [p, n] : truth_count) labels.insert(p);
    std::ofstream cm(ctx.output_file(prefix + "confusion.csv"));
    cm << "true\\predicted";
    for (auto& l : labels) cm << "," << l;
    cm << "\n";
    for (auto& tr : labels) {
      cm << tr;
      for (auto& l : labels) cm << "," << (confusion.count(tr) && confusion[tr].count(l) ? confusion[tr][l] : 0);
      cm << "\n";
    }
  }
  std::ofstream(ctx.output_file(prefix + "places.csv")) << table->to_csv();
  std::ofstream(ctx.output_file(prefix + "places.json")) << j.dump(2) << "\n";
  for (auto& kv : metrics->values) ctx.metric(kv.first, kv.second);
  ctx.output("places", table);
  ctx.output("metrics", metrics);
}

}  // namespace ctx3d::place_learn
