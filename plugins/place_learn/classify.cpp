// place.classify — a place.train model on held-out rooms: per room the probability of each
// place and the arg max; with true places, accuracy with its Wilson 95% interval, recall
// per place, a confusion matrix and the chance baseline (share of the most frequent true
// place: what always guessing that place would score).
// place.compare (below) — methods paired on the same rooms: McNemar and a paired interval.
#include <cstdio>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/kernel/util.hpp"
#include "logistic.hpp"
#include "paired.hpp"
#include "stages.hpp"

namespace ctx3d::place_learn {

namespace lr = place_lr;
using json = nlohmann::json;

StageSpec Classify::spec() {
  return StageSpec("place.classify",
                   "Place category of held-out rooms from a place.train model and their place.features rows; "
                   "accuracy (Wilson 95% interval), recall per place, confusion matrix and the most-frequent-place "
                   "chance baseline when true places are known; writes places.csv, confusion.csv, places.json.")
      .input(kModel, "from place.train (format ctx3d-place-lr/1)")
      .input(kFeatures, "held-out rooms: scene, place (may be empty), the model's columns")
      .output(kPlaces, "scene, true_place, predicted_place, p.<place> per place of the model")
      .output(kMetrics, "accuracy, accuracy_lo, accuracy_hi, rooms, rooms_with_truth, recall.<place>, chance")
      .param(Param::String(kPrefix, "").describe("prefix of the written files (places.csv, confusion.csv, places.json)"));
}

void Classify::run(Context& ctx) {
  auto model = ctx.in(kModel);
  if (model->format != lr::kFormat)
    throw Error("input 'model' is a '" + model->format + "' model, not a place.train model (" + lr::kFormat + ")");
  lr::Model m;
  try {
    m = lr::from_payload(model->payload);
  } catch (const lr::LrError& e) {
    throw Error(std::string("input 'model': ") + e.what());
  }
  auto t = ctx.in(kFeatures);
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
  j["model"] = {{"places", m.places}, {"columns", m.columns}, {"lambda", m.lambda}, {"clip", m.clip}};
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
  auto prefix = ctx.get(kPrefix);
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
  ctx.out(kPlaces, table);
  ctx.out(kMetrics, metrics);
}

}  // namespace ctx3d::place_learn

// ---- place.compare ---------------------------------------------------------------------
// Paired comparison of place methods on the same rooms (issue #16): per pair of methods the
// accuracies, their difference with a paired bootstrap interval over rooms, the discordant
// rooms b (only A right) and c (only B right) and McNemar's exact test (paired.hpp).
// It lives in this file because the plugin's sources are listed in plugins/CMakeLists.txt.
namespace ctx3d::place_learn {

namespace pp = place_paired;

StageSpec Compare::spec() {
  auto s = StageSpec("place.compare",
                     "Paired comparison of place methods on the same rooms: per pair of methods the accuracies, the "
                     "difference with a paired bootstrap 95% interval over rooms, the discordant rooms b (only A right) "
                     "and c (only B right) and McNemar's exact two-sided p-value, with the verdict in words; writes "
                     "place_paired.csv.").uses_seed()
               .gather_input(kPlaces,
                             "one places table per method (place.classify or place.score: scene, true_place, "
                             "predicted_place), in the order of 'methods'")
               .output(kPaired,
                       "method_a, method_b, rooms, acc_a, acc_b, diff, ci_lo, ci_hi, b, c, p_mcnemar, verdict")
               .output(kMetrics, "<a>_vs_<b>.{acc_a,acc_b,diff,ci_lo,ci_hi,b,c,p_mcnemar,significant}, rooms")
               .param(Param::List(kMethods, "").required().describe(
                   "a name per places source, in the order they are wired (e.g. learned,geometry)"))
               .param(Param::String(kReference, "").describe(
                   "a method compared with every other one (B of those pairs; e.g. the strongest competitor)"))
               .param(Param::List(kPairs, "").describe(
                   "further pairs A:B (e.g. learned:combined); with neither reference nor pairs, every pair"))
               .param(Param::Float(kAlpha, 0.05).range(1e-6, 0.5).describe(
                   "level of McNemar's test for the verdict; the interval is the 1 - alpha one"))
               .param(Param::Enum(kInterval, "exact", {"exact", "bootstrap"})
                          .describe("exact: the percentile interval of the exact paired-bootstrap distribution (what "
                                    "infinitely many resamples give, no seed); bootstrap: from 'resamples' seeded "
                                    "resamples of the rooms"))
               .param(Param::Int(kResamples, 10000).range(1, 10000000).describe("interval=bootstrap: resamples"))
               .param(Param::String(kPrefix, "").describe("prefix of the written file (place_paired.csv)"));
  return s;
}

void Compare::run(Context& ctx) {
  auto methods = ctx.get(kMethods);
  auto items = ctx.all(kPlaces);
  if (methods.empty()) throw Error("methods is empty: name the method of each places source");
  {
    std::set<std::string> u(methods.begin(), methods.end());
    if (u.size() != methods.size()) throw Error("methods names a method twice");
  }
  if (items.size() != methods.size())
    throw Error("methods names " + std::to_string(methods.size()) + " methods (" + join(methods, ", ") + ") for " +
                std::to_string(items.size()) + " places sources: give one name per source, in wiring order");
  std::map<std::string, std::size_t> index;
  for (std::size_t k = 0; k < methods.size(); ++k) index[methods[k]] = k;

  // Per method: room -> (true place, right?).
  std::vector<std::map<std::string, std::pair<std::string, bool>>> outcome(methods.size());
  for (std::size_t k = 0; k < methods.size(); ++k) {
    const Table& t = *items[k].second;
    int cs = column_index(t, "scene"), ct = column_index(t, "true_place"), cp = column_index(t, "predicted_place");
    if (cs < 0 || ct < 0 || cp < 0)
      throw Error("places of method '" + methods[k] + "' need the columns scene, true_place and predicted_place");
    std::size_t unknown = 0;
    for (auto& r : t.rows) {
      if (r.size() != t.columns.size())
        throw Error("places of method '" + methods[k] + "': a row of " + std::to_string(r.size()) + " cells for " +
                    std::to_string(t.columns.size()) + " columns");
      const auto& room = r[static_cast<std::size_t>(cs)];
      const auto& truth = r[static_cast<std::size_t>(ct)];
      if (truth.empty()) {
        ++unknown;
        continue;
      }
      if (!outcome[k].emplace(room, std::make_pair(truth, truth == r[static_cast<std::size_t>(cp)])).second)
        throw Error("places of method '" + methods[k] + "': room '" + room + "' appears twice");
    }
    if (unknown) ctx.warn("method '" + methods[k] + "': " + std::to_string(unknown) + " room(s) without a true place left out");
    if (outcome[k].empty()) throw Error("method '" + methods[k] + "' has no room with a true place");
  }
  // The same rooms, with the same truth, for every method.
  for (std::size_t k = 1; k < methods.size(); ++k) {
    for (auto& [room, o] : outcome[0]) {
      auto it = outcome[k].find(room);
      if (it == outcome[k].end())
        throw Error("room '" + room + "' is scored by '" + methods[0] + "' but not by '" + methods[k] +
                    "': a paired comparison needs the same rooms for every method");
      if (it->second.first != o.first)
        throw Error("room '" + room + "' is a '" + o.first + "' for '" + methods[0] + "' but a '" + it->second.first +
                    "' for '" + methods[k] + "'");
    }
    for (auto& [room, o] : outcome[k])
      if (!outcome[0].count(room))
        throw Error("room '" + room + "' is scored by '" + methods[k] + "' but not by '" + methods[0] +
                    "': a paired comparison needs the same rooms for every method");
  }

  // The pairs: every method against the reference, then the listed ones; each once.
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  std::set<std::pair<std::size_t, std::size_t>> seen;
  auto add = [&](std::size_t a, std::size_t b) {
    if (a == b || seen.count({a, b}) || seen.count({b, a})) return;
    seen.insert({a, b});
    pairs.emplace_back(a, b);
  };
  auto of = [&](const std::string& name, const std::string& where) {
    auto it = index.find(name);
    if (it == index.end()) throw Error(where + ": '" + name + "' is not among the methods (" + join(methods, ", ") + ")");
    return it->second;
  };
  auto reference = ctx.get(kReference);
  auto listed = ctx.get(kPairs);
  if (!reference.empty()) {
    std::size_t r = of(reference, "reference");
    for (std::size_t k = 0; k < methods.size(); ++k) add(k, r);
  }
  for (auto& p : listed) {
    auto colon = p.find(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == p.size() || p.find(':', colon + 1) != std::string::npos)
      throw Error("pairs: '" + p + "' is not of the form A:B");
    std::size_t a = of(p.substr(0, colon), "pairs"), b = of(p.substr(colon + 1), "pairs");
    if (a == b) throw Error("pairs: '" + p + "' compares a method with itself");
    add(a, b);
  }
  if (reference.empty() && listed.empty())
    for (std::size_t a = 0; a < methods.size(); ++a)
      for (std::size_t b = a + 1; b < methods.size(); ++b) add(a, b);
  if (pairs.empty()) throw Error("no pair to compare: give a reference with another method, or pairs");

  const double alpha = ctx.get(kAlpha);
  const bool exact = ctx.get(kInterval) == "exact";
  const int resamples = ctx.get(kResamples);
  const int level = static_cast<int>(std::lround(100 * (1 - alpha)));
  auto table = std::make_shared<Table>();
  table->columns = {"method_a", "method_b", "rooms", "acc_a", "acc_b", "diff", "ci_lo", "ci_hi", "b", "c", "p_mcnemar", "verdict"};
  auto metrics = std::make_shared<Metrics>();
  metrics->set("rooms", static_cast<double>(outcome[0].size()));
  uint64_t pair_no = 0;
  for (auto [a, b] : pairs) {
    std::vector<bool> ra, rb;  // in room order
    for (auto& [room, o] : outcome[a]) ra.push_back(o.second), rb.push_back(outcome[b].at(room).second);
    auto k = pp::count(ra, rb);
    double p = pp::mcnemar_exact(k.only_a, k.only_b);
    // Each pair its own stream, so adding a pair leaves the others' intervals alone.
    auto ci = exact ? pp::exact_bootstrap_interval(k, alpha)
                    : pp::sampled_bootstrap_interval(ra, rb, alpha, resamples, ctx.seed() ^ (0x9e3779b97f4a7c15ULL * ++pair_no));
    const std::string& A = methods[a];
    const std::string& B = methods[b];
    auto word = pp::verdict(A, B, k, p, alpha);
    auto f = [](double v) { return Param::format_number(v); };
    table->rows.push_back({A, B, std::to_string(k.rooms), f(k.acc_a()), f(k.acc_b()), f(k.diff()), f(ci.lo), f(ci.hi),
                           std::to_string(k.only_a), std::to_string(k.only_b), f(p), word});
    const std::string m = A + "_vs_" + B + ".";
    metrics->set(m + "acc_a", k.acc_a());
    metrics->set(m + "acc_b", k.acc_b());
    metrics->set(m + "diff", k.diff());
    metrics->set(m + "ci_lo", ci.lo);
    metrics->set(m + "ci_hi", ci.hi);
    metrics->set(m + "b", k.only_a);
    metrics->set(m + "c", k.only_b);
    metrics->set(m + "p_mcnemar", p);
    metrics->set(m + "significant", p < alpha ? 1.0 : 0.0);
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%s vs %s on %d rooms: accuracy %.3f vs %.3f, difference %+.3f [%d%% %s interval %+.3f, %+.3f]; "
                  "rooms only %s gets right: %d, only %s: %d; exact McNemar p = %.4g: %s",
                  A.c_str(), B.c_str(), k.rooms, k.acc_a(), k.acc_b(), k.diff(), level,
                  exact ? "exact paired-bootstrap" : "paired-bootstrap", ci.lo, ci.hi, A.c_str(), k.only_a, B.c_str(),
                  k.only_b, p, word.c_str());
    ctx.log(buf);
    ctx.info(A + "_vs_" + B, buf);
  }
  std::ofstream(ctx.output_file(ctx.get(kPrefix) + "place_paired.csv")) << table->to_csv();
  for (auto& kv : metrics->values) ctx.metric(kv.first, kv.second);
  ctx.out(kPaired, table);
  ctx.out(kMetrics, metrics);
}

}  // namespace ctx3d::place_learn
