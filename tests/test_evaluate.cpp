// evaluate.context on hand-computed cases: perfect and reversed rankings, ties, a scene
// with no positives, and the pooled metrics over two scenes.
#include <catch2/catch.hpp>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"

using namespace ctx3d;

namespace {
std::shared_ptr<const Metrics> evaluate(const TempDir& t, const std::vector<std::pair<std::string, std::string>>& scenes,
                                        std::string* error = nullptr, std::string* log = nullptr) {
  std::string g = "<graph>\n";
  std::string probs, cands;
  int k = 0;
  for (auto& s : scenes) {
    std::string id = "p" + std::to_string(k++);
    g += "  <node id=\"" + id + "\" stage=\"test.probabilities\"><param name=\"scene\" value=\"" + id +
         "\"/><param name=\"scores\" value=\"" + s.first + "\"/><param name=\"labels\" value=\"" + s.second + "\"/></node>\n";
    probs += id + ".probabilities ";
    cands += id + ".candidates ";
  }
  g += "  <node id=\"eval\" stage=\"evaluate.context\"><param name=\"bootstrap\" value=\"200\"/>"
       "<input port=\"probabilities\" from=\"" + probs + "\"/><input port=\"candidates\" from=\"" + cands + "\"/></node>\n</graph>\n";
  auto r = run_graph_with(full_registry(), t, g, "eval" + std::to_string(scenes.size()) + ".xml");
  if (error) *error = r.res.error;
  if (log) *log = r.log;
  return r.get<Metrics>("eval", "metrics");
}
}  // namespace

TEST_CASE("evaluate: a perfect ranking", "[evaluate]") {
  TempDir t;
  // 20 candidates, the 2 best-scored are the positives.
  std::string scores, labels;
  for (int k = 0; k < 20; ++k) {
    scores += (k ? "," : "") + std::to_string(1.0 - k * 0.05);
    labels += (k ? "," : "") + std::string(k < 2 ? "1" : "-1");
  }
  auto m = evaluate(t, {{scores, labels}});
  REQUIRE(m);
  CHECK(m->at("model.E(5%)") == Approx(0.5));   // top 1 of 20 holds one of the two positives
  CHECK(m->at("model.E(10%)") == Approx(1.0));  // top 2
  CHECK(m->at("model.lift(10%)") == Approx(10));
  CHECK(m->at("model.AUROC") == Approx(1.0));
  CHECK(m->at("model.AP") == Approx(1.0));
  CHECK(m->at("random.E(5%)") == Approx(0.05));
  CHECK(m->at("random.AP") == Approx(0.1));
}

TEST_CASE("evaluate: a reversed ranking", "[evaluate]") {
  TempDir t;
  std::string scores, labels;
  for (int k = 0; k < 20; ++k) {
    scores += (k ? "," : "") + std::to_string(1.0 - k * 0.05);
    labels += (k ? "," : "") + std::string(k >= 18 ? "1" : "-1");
  }
  auto m = evaluate(t, {{scores, labels}});
  REQUIRE(m);
  CHECK(m->at("model.E(10%)") == Approx(0));
  CHECK(m->at("model.AUROC") == Approx(0));
  // AP: positives at ranks 19 and 20 -> (1/19 + 2/20) / 2
  CHECK(m->at("model.AP") == Approx((1.0 / 19 + 2.0 / 20) / 2));
}

TEST_CASE("evaluate: ties get their expected value", "[evaluate]") {
  TempDir t;
  // All ten scores equal, 2 positives: any top k holds 2k/10 positives on average.
  auto m = evaluate(t, {{"0.5,0.5,0.5,0.5,0.5,0.5,0.5,0.5,0.5,0.5", "1,-1,-1,1,-1,-1,-1,-1,-1,-1"}});
  REQUIRE(m);
  CHECK(m->at("model.E(10%)") == Approx(0.1));
  CHECK(m->at("model.E(20%)") == Approx(0.2));
  CHECK(m->at("model.AUROC") == Approx(0.5));
  CHECK(m->at("model.AP") == Approx(0.2));
  // A tie straddling the cut: scores 1, .5, .5, .5, 0 with positives at the first and one of the .5s.
  TempDir u;
  auto n = evaluate(u, {{"1,0.5,0.5,0.5,0,0,0,0,0,0", "1,1,-1,-1,-1,-1,-1,-1,-1,-1"}});
  REQUIRE(n);
  // top 20% = 2 candidates: the 1.0 and one of three tied .5s (1/3 positive): (1 + 1/3) / 2
  CHECK(n->at("model.E(20%)") == Approx((1 + 1.0 / 3) / 2));
}

TEST_CASE("evaluate: a scene without positives is reported, never a NaN; pooling over scenes", "[evaluate][bad-input]") {
  TempDir t;
  std::string err, log;
  auto m = evaluate(t, {{"0.9,0.8,0.1,0.2", "1,-1,-1,-1"}, {"0.3,0.2,0.1,0.4", "-1,-1,-1,-1"}}, &err, &log);
  INFO(err);
  REQUIRE(m);
  CHECK(log.find("scene 'p1' has no labelled-positive candidates") != std::string::npos);
  // Pooled: 8 candidates, one positive with the top score.
  CHECK(m->at("model.E(10%)") == Approx(0.8));  // top 0.8 candidates: 0.8 of the positive
  CHECK(m->at("model.AUROC") == Approx(1.0));
  auto metrics = read_json(t / "eval2.xml.out/metrics.json");
  CHECK(metrics["scenes"]["p1"]["note"] == "no labelled-positive candidates");
  CHECK(metrics["scenes"]["p0"]["AUROC"] == Approx(1.0));
  // Only scenes without positives: a clear error.
  TempDir u;
  std::string err2;
  evaluate(u, {{"0.3,0.2", "-1,-1"}}, &err2);
  CHECK(err2.find("none of the 1 scenes has a labelled-positive candidate") != std::string::npos);
}
