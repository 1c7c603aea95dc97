// evaluate.context on hand-computed cases: perfect and reversed rankings, ties, a scene
// with no positives, and the pooled metrics over two scenes.
#include <random>
#include <sstream>

#include <catch2/catch.hpp>

#include "../plugins/evaluate/competitors.hpp"

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"
#include "../plugins/evaluate/ranking.hpp"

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

TEST_CASE("evaluate: a scene without positives is reported, never a NaN, pooling over scenes", "[evaluate][bad-input]") {
  TempDir t;
  std::string err, log;
  auto m = evaluate(t, {{"0.9,0.8,0.1,0.2", "1,-1,-1,-1"}, {"0.3,0.2,0.1,0.4", "-1,-1,-1,-1"}}, &err, &log);
  INFO(err);
  REQUIRE(m);
  CHECK(log.find("scene 'p1' has no labelled-positive candidates") != std::string::npos);
  // Pooled: 8 candidates, one positive with the top score.
  CHECK(m->at("model.E(10%)") == Approx(0.8));  // top 0.8 candidates: 0.8 of the positive
  // Pooled, the top 5% is 0.4 of a candidate; in scene p0 alone (the only one with a
  // positive) 0.2 of one: the per-scene mean is the thesis's per-cloud ranking.
  CHECK(m->at("model.E(5%)") == Approx(0.4));
  CHECK(m->at("model.scene_mean.E(5%)") == Approx(0.2));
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

// ---- competitors, paired differences, instances, success@k, calibration ----------------
namespace {
ctx3d::Registry& evaluation_registry() {
  static ctx3d::Registry reg;
  static bool loaded = false;
  if (!loaded) {
    reg.load_path(ctx3d::default_plugin_dir());
    reg.load_path(test_plugin("evaluation"));
    loaded = true;
  }
  return reg;
}

// Train scenes (seeds 1..n_train) and test scenes (seeds 100..) of one rule; evaluate with
// every competitor fitted on the training scenes. `extra` and `train_extra`: parameters of
// the test and of the training worlds.
GraphRun known_world(const TempDir& t, const std::string& rule, int n_train = 4, int n_test = 6,
                     const std::string& extra = "", int jobs = 2, const std::string& eval_params = "",
                     const std::string& train_extra = "") {
  std::string g = "<graph seed=\"3\">\n";
  std::string tr, probs, cands, geo;
  for (int k = 0; k < n_train; ++k) {
    std::string id = "train" + std::to_string(k);
    g += "  <node id=\"" + id + "\" stage=\"test.known_world\"><param name=\"rule\" value=\"" + rule + "\"/><param name=\"seed\" value=\"" +
         std::to_string(k + 1) + "\"/><param name=\"scene\" value=\"" + id + "\"/>" + train_extra + "</node>\n";
    tr += id + ".geometry ";
  }
  for (int k = 0; k < n_test; ++k) {
    std::string id = "test" + std::to_string(k);
    g += "  <node id=\"" + id + "\" stage=\"test.known_world\"><param name=\"rule\" value=\"" + rule + "\"/><param name=\"seed\" value=\"" +
         std::to_string(k + 100) + "\"/><param name=\"scene\" value=\"" + id + "\"/>" + extra + "</node>\n";
    probs += id + ".probabilities ";
    cands += id + ".candidates ";
    geo += id + ".geometry ";
  }
  g += "  <node id=\"eval\" stage=\"evaluate.context\"><param name=\"bootstrap\" value=\"300\"/>" + eval_params +
       "<input port=\"probabilities\" from=\"" + probs + "\"/><input port=\"candidates\" from=\"" + cands +
       "\"/><input port=\"geometry\" from=\"" + geo + "\"/><input port=\"train_geometry\" from=\"" + tr + "\"/></node>\n</graph>\n";
  return run_graph_on(evaluation_registry(), t, g, rule + ".xml", {}, jobs);
}
double metric(const GraphRun& r, const std::string& k) {
  auto m = r.get<Metrics>("eval", "metrics");
  REQUIRE(m);
  return m->at(k);
}
}  // namespace

TEST_CASE("evaluate: a bin beside a wall — height_wall wins and the paired difference says the model loses", "[evaluate][competitors]") {
  TempDir t;
  auto r = known_world(t, "wall");
  INFO(r.res.error);
  REQUIRE(r.res.ok);
  // Positives are low and within 0.3 m of a wall: height alone cannot tell the low
  // candidates apart, height x wall distance can; the model's scores are noise.
  CHECK(metric(r, "height_wall.E(5%)") > 0.9);
  CHECK(metric(r, "height_wall.E(5%)") > metric(r, "height.E(5%)") + 0.2);
  CHECK(metric(r, "geometry.AUROC") > 0.9);  // the squared terms learn the two bands
  CHECK(metric(r, "model.AUROC") == Approx(0.5).margin(0.08));
  CHECK(metric(r, "paired.height_wall.E(5%)") < -0.7);
  CHECK(metric(r, "paired.height_wall.E(5%).ci_high") < 0);
  CHECK(metric(r, "paired.strongest.E(5%).ci_high") < 0);
  auto j = read_json(t / "wall.xml.out/metrics.json");
  CHECK(j["verdict"].get<std::string>().find("the model loses to it") != std::string::npos);
  // The first table of the report: model vs competitors.
  std::ifstream comp(t / "wall.xml.out/competitors.csv");
  std::string head;
  std::getline(comp, head);
  CHECK(head.find("paired 95% CI") != std::string::npos);
}

TEST_CASE("evaluate: a mug on a desk top — height_support wins over height and height_wall", "[evaluate][competitors]") {
  TempDir t;
  auto r = known_world(t, "support");
  INFO(r.res.error);
  REQUIRE(r.res.ok);
  // Positives stand on a horizontal surface (within 0.1 m of it) at 0.6-0.9 m: height alone
  // ranks every cell of that band alike, most of them in the air; height x distance to a
  // horizontal surface finds the positives, and is the strongest competitor.
  CHECK(metric(r, "height_support.E(5%)") > 0.9);
  CHECK(metric(r, "height_support.E(5%)") > metric(r, "height.E(5%)") + 0.3);
  CHECK(metric(r, "height_support.E(5%)") > metric(r, "height_wall.E(5%)") + 0.3);
  CHECK(metric(r, "paired.height_support.E(5%).ci_high") < 0);
  auto j = read_json(t / "support.xml.out/metrics.json");
  CHECK(j["strongest_competitor"] == "height_support");
}

TEST_CASE("evaluate: objects on surfaces at heights that were rare in training — support_band keeps up, the fitted tables do not",
          "[evaluate][competitors]") {
  TempDir t;
  auto r = known_world(t, "band", 4, 6, "<param name=\"shifted\" value=\"true\"/>");
  INFO(r.res.error);
  REQUIRE(r.res.ok);
  // Training objects stand at 0.6-0.9 m, most of them below 0.8 m; test objects stand only
  // at 0.8-0.9 m, and every test cell at 0.6-0.8 m is an empty surface. height_support
  // learned "0.6-0.8 m, on a surface" and ranks the empty surfaces first; the band rule
  // ranks all surfaces of 0.6-0.9 m alike and finds about half of the positives.
  CHECK(metric(r, "support_band.band_low") == Approx(0.6).margin(0.02));
  CHECK(metric(r, "support_band.band_high") == Approx(0.9).margin(0.05));
  CHECK(metric(r, "support_band.E(5%)") > 0.4);
  CHECK(metric(r, "height_support.E(5%)") < 0.15);
  CHECK(metric(r, "paired.support_band.E(5%).ci_high") < 0);
  auto j = read_json(t / "band.xml.out/metrics.json");
  CHECK(j["strongest_competitor"] == "support_band");
}

TEST_CASE("evaluate: the gap below tells a surface beneath from one above (support_band, geometry)", "[evaluate][competitors]") {
  // Every cell of the band has a horizontal surface within 0.1 m; only a quarter stand on it.
  TempDir t, u;
  auto any = known_world(t, "beneath");
  auto below = known_world(u, "beneath", 4, 6, "", 2, "<param name=\"band_surface\" value=\"below\"/>");
  INFO(any.res.error << below.res.error);
  REQUIRE(any.res.ok);
  REQUIRE(below.res.ok);
  // The positives (3% of the cells) are the ones whose gap below is under 0.1 m (all but
  // those beyond the band's quantiles, about 5%); nearest horizontal point first, the top 5%
  // holds under half of them.
  CHECK(metric(below, "support_band.E(5%)") > 0.85);
  CHECK(metric(any, "support_band.E(5%)") < 0.6);
  CHECK(metric(any, "support_band.band_low") == metric(below, "support_band.band_low"));
  CHECK(read_json(u / "beneath.xml.out/metrics.json")["support_band_surface"] == "below");
  CHECK(read_json(t / "beneath.xml.out/metrics.json")["support_band_surface"] == "horizontal");
  // The other rankings do not read the column.
  for (std::string c : {"height", "height_wall", "height_support", "geometry"})
    CHECK(metric(any, c + ".E(5%)") == metric(below, c + ".E(5%)"));
  // The geometry competitor with it (and its square) learns "a small gap below" too.
  TempDir w;
  auto geo = known_world(w, "beneath", 4, 6, "", 2, "<param name=\"geometry_below\" value=\"true\"/>");
  INFO(geo.res.error);
  REQUIRE(geo.res.ok);
  CHECK(metric(geo, "geometry.E(5%)") > metric(any, "geometry.E(5%)") + 0.3);
  CHECK(metric(geo, "support_band.E(5%)") == metric(any, "support_band.E(5%)"));
  CHECK(read_json(w / "beneath.xml.out/metrics.json")["geometry_columns"] == "height,vertical,horizontal,free,count,below");
  CHECK(read_json(t / "beneath.xml.out/metrics.json")["geometry_columns"] == "height,vertical,horizontal,free,count");
}

TEST_CASE("evaluate: two height bands on a surface near a wall — geometry_bins finds them, geometry and the tables do not",
          "[evaluate][competitors]") {
  TempDir t;
  auto r = known_world(t, "bands", 8, 6);
  INFO(r.res.error);
  REQUIRE(r.res.ok);
  // 0.4% of the cells are positive; the cells on a surface in either band are 2% and
  // height_support ranks them alike (a fifth positive); the logistic regression's parabola
  // in height covers one band and the air between them.
  CHECK(metric(r, "geometry_bins.AP") > 0.6);
  CHECK(metric(r, "geometry_bins.AP") > metric(r, "height_support.AP") + 0.3);
  CHECK(metric(r, "geometry_bins.AP") > metric(r, "geometry.AP") + 0.3);
  CHECK(metric(r, "geometry_bins.E(1%)") > metric(r, "geometry.E(1%)"));
  CHECK(metric(r, "paired.geometry_bins.AP.ci_high") < 0);
  auto j = read_json(t / "bands.xml.out/metrics.json");
  CHECK(j["geometry_bins_columns"] == "height,vertical,horizontal,free,count,below");
  // Without the 'below' column in the test scenes' geometry, it fits on the other five.
  TempDir u;
  auto old = known_world(u, "bands", 8, 6, "<param name=\"below_column\" value=\"false\"/>");
  INFO(old.res.error);
  REQUIRE(old.res.ok);
  CHECK(read_json(u / "bands.xml.out/metrics.json")["geometry_bins_columns"] == "height,vertical,horizontal,free,count");
  // The same when only the training scenes lack it.
  TempDir v;
  auto train_old = known_world(v, "bands", 8, 6, "", 2, "", "<param name=\"below_column\" value=\"false\"/>");
  INFO(train_old.res.error);
  REQUIRE(train_old.res.ok);
  CHECK(read_json(v / "bands.xml.out/metrics.json")["geometry_bins_columns"] == "height,vertical,horizontal,free,count");
  CHECK(metric(train_old, "geometry_bins.AP") > metric(train_old, "geometry.AP"));
}

TEST_CASE("evaluate: small tops among desks at the same heights — geometry_bins_extent reads the surface's extent",
          "[evaluate][competitors]") {
  TempDir t;
  auto r = known_world(t, "tops", 8, 6);
  INFO(r.res.error);
  REQUIRE(r.res.ok);
  auto j = read_json(t / "tops.xml.out/metrics.json");
  CHECK(j["geometry_bins_columns"] == "height,vertical,horizontal,free,count,below");
  CHECK(j["geometry_bins_extent_columns"] == "height,vertical,horizontal,free,count,below,extent");
  // Without the column every top in the band ranks alike: about one in eight is small.
  CHECK(metric(r, "geometry_bins_extent.AP") > 0.8);
  CHECK(metric(r, "geometry_bins_extent.AP") > metric(r, "geometry_bins.AP") + 0.5);
  CHECK(metric(r, "geometry_bins_extent.E(1%)") > metric(r, "geometry_bins.E(1%)"));
  // 'extent' in the training scenes only: no geometry_bins_extent (not every input has
  // it); with geometry_below, geometry keeps its six columns.
  TempDir v;
  auto part = known_world(v, "bands", 8, 6, "", 2, "<param name=\"geometry_below\" value=\"true\"/>",
                          "<param name=\"extent_column\" value=\"true\"/>");
  INFO(part.res.error);
  REQUIRE(part.res.ok);
  auto pj = read_json(v / "bands.xml.out/metrics.json");
  CHECK(pj["geometry_columns"] == "height,vertical,horizontal,free,count,below");
  CHECK(pj["geometry_bins_columns"] == "height,vertical,horizontal,free,count,below");
  CHECK_FALSE(pj.contains("geometry_bins_extent_columns"));
  CHECK_THROWS(metric(part, "geometry_bins_extent.AP"));
  CHECK(metric(part, "geometry_bins.AP") > 0);
}

TEST_CASE("evaluate: band_surface=below needs the column", "[evaluate][competitors][bad-input]") {
  // Geometry as features.geometry wrote it before version 3 (no 'below'): the error names
  // the scene and the column; the default band_surface runs on it.
  TempDir t, u;
  const std::string old = "<param name=\"below_column\" value=\"false\"/>";
  auto r = known_world(t, "band", 2, 1, old, 2, "<param name=\"band_surface\" value=\"below\"/>");
  REQUIRE_FALSE(r.res.ok);
  CHECK(r.res.error.find("band_surface=below needs the geometry column 'below'") != std::string::npos);
  CHECK(r.res.error.find("scene '") != std::string::npos);
  TempDir v;
  auto g = known_world(v, "band", 2, 1, old, 2, "<param name=\"geometry_below\" value=\"true\"/>");
  REQUIRE_FALSE(g.res.ok);
  CHECK(g.res.error.find("geometry_below needs the geometry column 'below'") != std::string::npos);
  auto fine = known_world(u, "band", 2, 1, old);
  INFO(fine.res.error);
  CHECK(fine.res.ok);
}

TEST_CASE("evaluate: a world where only context can find the object — the model must win", "[evaluate][competitors]") {
  TempDir t;
  auto r = known_world(t, "context");
  INFO(r.res.error);
  REQUIRE(r.res.ok);
  // The descriptors are independent of the labels: every competitor is near random.
  for (std::string c : {"proximity", "height", "height_wall", "height_support", "geometry", "support_band", "geometry_bins"}) {
    INFO(c);
    CHECK(metric(r, c + ".AUROC") == Approx(0.5).margin(0.1));
    CHECK(metric(r, "paired." + c + ".E(5%).ci_low") > 0.5);
  }
  CHECK(metric(r, "model.E(5%)") > 0.9);
  CHECK(metric(r, "paired.strongest.E(5%).ci_low") > 0.5);
}

TEST_CASE("evaluate: a world that needs both geometry and context — model_plus_bins beats the strongest competitor and the model",
          "[evaluate][competitors]") {
  TempDir t;
  auto r = known_world(t, "both");
  INFO(r.res.error);
  REQUIRE(r.res.ok);
  // 1.5% of the cells are on a surface in the band and half of those are positive: a
  // geometric competitor ranks the band first, unable to tell the halves apart; the model
  // sees only the latent half, over the whole room.
  CHECK(metric(r, "geometry_bins.AP") == Approx(0.5).margin(0.15));
  CHECK(metric(r, "model.AP") < 0.1);
  CHECK(metric(r, "model_plus_bins.AP") > metric(r, "geometry_bins.AP") + 0.2);
  CHECK(metric(r, "model_plus_bins.E(1%)") > metric(r, "geometry_bins.E(1%)") + 0.2);
  CHECK(metric(r, "model_plus_bins.minus_strongest.AP.ci_low") > 0);
  // paired.strongest is model − strongest, so this is model_plus_bins − strongest.
  CHECK(metric(r, "model_plus_bins.minus_strongest.AP") ==
        Approx(metric(r, "model_plus_bins.AP") - metric(r, "model.AP") + metric(r, "paired.strongest.AP")).margin(1e-9));
  auto j = read_json(t / "both.xml.out/metrics.json");
  // Not a competitor: never the strongest; without the 'extent' column it adds geometry_bins.
  CHECK(j["strongest_competitor"] != "model_plus_bins");
  CHECK(j["model_plus_bins"]["adds"] == "geometry_bins");
  CHECK(j["model_plus_bins"]["against"] == j["strongest_competitor"]);
  // With the column, geometry_bins_extent is the one it adds.
  TempDir u;
  auto e = known_world(u, "both", 4, 6, "<param name=\"extent_column\" value=\"true\"/>", 2, "",
                       "<param name=\"extent_column\" value=\"true\"/>");
  INFO(e.res.error);
  REQUIRE(e.res.ok);
  CHECK(read_json(u / "both.xml.out/metrics.json")["model_plus_bins"]["adds"] == "geometry_bins_extent");
}

TEST_CASE("evaluate: with the object present, proximity finds it without training", "[evaluate][competitors]") {
  TempDir t;
  auto r = known_world(t, "proximity");
  INFO(r.res.error);
  REQUIRE(r.res.ok);
  CHECK(metric(r, "proximity.E(5%)") == Approx(1.0).margin(0.02));
  CHECK(metric(r, "proximity.AUROC") > 0.99);
  CHECK(metric(r, "paired.proximity.E(5%).ci_high") < 0);
}

TEST_CASE("evaluate: bootstrap intervals and paired differences do not depend on the thread count", "[evaluate][competitors]") {
  TempDir a, b;
  auto r1 = known_world(a, "wall", 4, 6, "", 1), r2 = known_world(b, "wall", 4, 6, "", 2);
  REQUIRE(r1.res.ok);
  REQUIRE(r2.res.ok);
  for (std::string k : {"model.E(5%).ci_low", "paired.height_wall.E(5%).ci_high", "geometry.AP", "paired.geometry.AUROC.ci_low"})
    CHECK(metric(r1, k) == metric(r2, k));
}

TEST_CASE("evaluate: unreached candidates leave the ranking and are counted apart", "[evaluate]") {
  TempDir t;
  auto r = known_world(t, "proximity", 2, 3, "<param name=\"unreached\" value=\"1000\"/>");
  INFO(r.res.error);
  REQUIRE(r.res.ok);
  CHECK(metric(r, "candidates") == 3 * 3000);
  CHECK(metric(r, "unreached_candidates") == 3 * 1000);
  CHECK(metric(r, "unreached_positives") > 0);
}

TEST_CASE("evaluate: objects are instances, hit rate and success@k count every instance", "[evaluate][instances]") {
  TempDir t;
  // Scene 1: two bins of one class 2 m apart (one label, two instances), the model's best
  // scores at the first; scene 2: one bin the model misses. Grid candidates 0.2 m apart.
  auto score_at = [](std::vector<int> hot) {
    std::string s;
    for (int k = 0; k < 400; ++k) {
      double v = 0.01 * ((k * 37) % 11);  // low background, few ties
      for (int h : hot)
        if (k == h) v = 1.0;
      s += (k ? "," : "") + std::to_string(v);
    }
    return s;
  };
  // Centres on the grid at z = 0.1: (0.4, 0.4), (2.4, 0.4); grid index = y/0.2 * 20 + x/0.2.
  std::string g = "<graph seed=\"1\">\n"
                  "  <node id=\"a\" stage=\"test.known_world\"><param name=\"rule\" value=\"objects\"/><param name=\"scene\" value=\"a\"/>"
                  "<param name=\"objects\" value=\"0.4,0.4,0.1,2.4,0.4,0.1\"/><param name=\"scores\" value=\"" + score_at({42}) + "\"/></node>\n"
                  "  <node id=\"b\" stage=\"test.known_world\"><param name=\"rule\" value=\"objects\"/><param name=\"scene\" value=\"b\"/>"
                  "<param name=\"objects\" value=\"3.0,3.0,0.1\"/><param name=\"scores\" value=\"" + score_at({0}) + "\"/></node>\n"
                  "  <node id=\"eval\" stage=\"evaluate.context\"><param name=\"bootstrap\" value=\"0\"/><param name=\"object_size\" value=\"0.3\"/>"
                  "<input port=\"probabilities\" from=\"a.probabilities b.probabilities\"/><input port=\"candidates\" from=\"a.candidates b.candidates\"/>"
                  "<input port=\"scenes\" from=\"a.scene b.scene\"/></node>\n</graph>\n";
  auto r = run_graph_on(evaluation_registry(), t, g, "objects.xml", {}, 2);
  INFO(r.res.error);
  REQUIRE(r.res.ok);
  CHECK(metric(r, "instances") == 3);
  // The first bin is found by the first proposal; the other two are not among the top 1.
  CHECK(metric(r, "model.success@1") == Approx(1.0 / 3));
  auto ci = ctx3d::eval::wilson(1, 3);
  CHECK(metric(r, "model.success@1.ci_low") == Approx(ci.first));
  CHECK(metric(r, "model.success@1.ci_high") == Approx(ci.second));
  // Hit rate: the top 5% (20 of 400) of scene a holds the first bin's positives only.
  CHECK(metric(r, "model.object_hit_rate") <= 2.0 / 3 + 1e-9);
  CHECK(metric(r, "model.object_hit_rate") >= 1.0 / 3 - 1e-9);
  auto j = read_json(t / "objects.xml.out/metrics.json");
  CHECK(j["scenes"]["a"]["instances"] == 2);
  CHECK(j["scenes"]["a"]["model_proposal_rank"][0] == 1);
  CHECK(j["scenes"]["b"]["instances"] == 1);
}

TEST_CASE("evaluate: proposal_smooth averages scores or their ranks, and E curves do not change", "[evaluate][instances]") {
  // One bin at (3.0, 3.0); a decoy cross of 0.9 at (1.0, 1.0) with one arm at -0.1, and a
  // cross of 0.3 around the bin, among zeros. Smoothed within 0.25 m (a cell and its four
  // neighbours): by scores the decoy's centre averages 0.70 against the bin's 0.30, by ranks
  // the -0.1 costs it only one low rank and the bin's cross of ranks just below the decoy's
  // wins. (The -0.1 stands for a scale such as support_band's offset outside its band.)
  std::string scores;
  for (int k = 0; k < 400; ++k) {
    double v = 0;
    for (int c : {105, 104, 106, 85}) v = k == c ? 0.9 : v;
    if (k == 125) v = -0.1;
    for (int c : {315, 314, 316, 295, 335}) v = k == c ? 0.3 : v;
    scores += (k ? "," : "") + std::to_string(v);
  }
  auto run_with = [&](const TempDir& t, const std::string& params) {
    std::string g = "<graph seed=\"1\">\n"
                    "  <node id=\"a\" stage=\"test.known_world\"><param name=\"rule\" value=\"objects\"/><param name=\"scene\" value=\"a\"/>"
                    "<param name=\"objects\" value=\"3.0,3.0,0.1\"/><param name=\"scores\" value=\"" + scores + "\"/></node>\n"
                    "  <node id=\"eval\" stage=\"evaluate.context\"><param name=\"bootstrap\" value=\"0\"/><param name=\"object_size\" value=\"0.3\"/>" +
                    params +
                    "<input port=\"probabilities\" from=\"a.probabilities\"/><input port=\"candidates\" from=\"a.candidates\"/>"
                    "<input port=\"scenes\" from=\"a.scene\"/></node>\n</graph>\n";
    auto r = run_graph_on(evaluation_registry(), t, g, "smooth.xml", {}, 2);
    INFO(r.res.error);
    REQUIRE(r.res.ok);
    return r;
  };
  TempDir t0, t1, t2, t3;
  auto raw = run_with(t0, "");
  auto by_score = run_with(t1, "<param name=\"proposal_smooth\" value=\"0.25\"/>");
  auto by_rank = run_with(t2, "<param name=\"proposal_smooth\" value=\"0.25\"/><param name=\"proposal_smooth_by\" value=\"rank\"/>");
  auto rank_off = run_with(t3, "<param name=\"proposal_smooth_by\" value=\"rank\"/>");  // no radius: nothing to average
  CHECK(metric(raw, "model.success@1") == 0);
  CHECK(metric(by_score, "model.success@1") == 0);
  CHECK(metric(by_score, "model.success@3") == 1);
  CHECK(metric(by_rank, "model.success@1") == 1);
  CHECK(metric(rank_off, "model.success@1") == 0);
  for (auto* r : {&by_score, &by_rank, &rank_off}) {
    CHECK(metric(*r, "model.E(5%)") == metric(raw, "model.E(5%)"));
    CHECK(metric(*r, "model.AUROC") == metric(raw, "model.AUROC"));
  }
}

TEST_CASE("evaluate: Brier score and reliability table of the model's probabilities", "[evaluate][calibration]") {
  TempDir t;
  // Probabilities 0.9 on the two positives, 0.1 on 8 negatives: Brier = (2*0.01 + 8*0.01)/10.
  auto m = evaluate(t, {{"0.9,0.9,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1", "1,1,-1,-1,-1,-1,-1,-1,-1,-1"}});
  REQUIRE(m);
  CHECK(m->at("model.brier") == Approx(0.01));
  std::ifstream rel(t / "eval1.xml.out/reliability.csv");
  std::string line;
  std::vector<std::string> top, low;
  while (std::getline(rel, line)) {
    auto cells = ctx3d::split_csv_line(line);
    if (cells[0] == "0.9") top = cells;
    if (cells[0] == "0.1") low = cells;
  }
  // The top bin: 2 candidates at 0.9, all positive; the 0.1 bin: 8 candidates, none positive.
  REQUIRE(top.size() == 5);
  CHECK(top[2] == "2");
  CHECK(std::stod(top[3]) == Approx(0.9));
  CHECK(std::stod(top[4]) == 1);
  REQUIRE(low.size() == 5);
  CHECK(low[2] == "8");
  CHECK(std::stod(low[4]) == 0);
}

// ---- stacking: geometry.fit_bins and features.join_geometry's geo_bins ------------------
namespace {
// Scenes of rule `tops` (small tops among desks at the same heights: geometry_bins_extent's
// world), the binned model fitted on the training scenes (with and without its leave-one-out
// fits, and on all but train0), and each scene's geo_bins column from each.
GraphRun stacked(const TempDir& t, int n_train, int n_test, const std::string& fit_params = "") {
  std::string g = "<graph seed=\"3\">\n", tr, tr_but0;
  std::vector<std::string> ids;
  for (int k = 0; k < n_train + n_test; ++k) {
    const bool train = k < n_train;
    std::string id = train ? "train" + std::to_string(k) : "test" + std::to_string(k - n_train);
    g += "  <node id=\"" + id + "\" stage=\"test.known_world\"><param name=\"rule\" value=\"tops\"/><param name=\"seed\" value=\"" +
         std::to_string(train ? k + 1 : k + 100) + "\"/><param name=\"scene\" value=\"" + id + "\"/></node>\n";
    if (train) tr += id + ".geometry ";
    if (train && k > 0) tr_but0 += id + ".geometry ";
    ids.push_back(id);
  }
  g += "  <node id=\"fit\" stage=\"geometry.fit_bins\">" + fit_params + "<input port=\"geometry\" from=\"" + tr + "\"/></node>\n";
  g += "  <node id=\"fit_all\" stage=\"geometry.fit_bins\"><param name=\"leave_one_out\" value=\"false\"/><input port=\"geometry\" from=\"" + tr +
       "\"/></node>\n";
  g += "  <node id=\"fit_but0\" stage=\"geometry.fit_bins\"><param name=\"leave_one_out\" value=\"false\"/><input port=\"geometry\" from=\"" +
       tr_but0 + "\"/></node>\n";
  // fit_<id>: a training scene out of fold, a test scene from the fit on all (as the graphs
  // set bins_fold); all_<id>: every scene with bins_fold=all, from `fit`; fit_all_ and
  // fit_but0_: the models without leave-out fits, bins_fold=all.
  auto join = [&](const std::string& node, const std::string& id, const std::string& model, const std::string& fold) {
    g += "  <node id=\"" + node + "\" stage=\"features.join_geometry\"><param name=\"columns\" value=\"height\"/>"
         "<param name=\"keep_context\" value=\"false\"/><param name=\"bins_fold\" value=\"" + fold + "\"/><input port=\"samples\" from=\"" +
         id + ".geometry\"/><input port=\"geometry\" from=\"" + id + ".geometry\"/><input port=\"bins\" from=\"" + model + ".model\"/></node>\n";
  };
  for (auto& id : ids) {
    join("fit_" + id, id, "fit", id.rfind("train", 0) == 0 ? "out_of_fold" : "all");
    join("all_" + id, id, "fit", "all");
    join("fit_all_" + id, id, "fit_all", "all");
    join("fit_but0_" + id, id, "fit_but0", "all");
  }
  g += "</graph>\n";
  return run_graph_on(evaluation_registry(), t, g, "stack.xml", {}, 2);
}
std::vector<float> bins_column(const GraphRun& r, const std::string& node) {
  auto s = r.get<Samples>(node, "samples");
  REQUIRE(s);
  REQUIRE(s->dim == 2);
  REQUIRE(s->blocks.back().name == "geo_bins");
  std::vector<float> v;
  for (std::size_t k = 0; k < s->rows(); ++k) v.push_back(s->row(k)[1]);
  return v;
}
}  // namespace

TEST_CASE("stacking: a training scene's geo_bins comes from the fit without it, a test scene's from the fit on all",
          "[evaluate][stacking]") {
  TempDir t;
  auto r = stacked(t, 6, 3);
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  auto man = read_json(t / "stack.xml.out/manifest.json");
  CHECK(node_of(man, "fit")["metrics"]["_"]["fits"] == 7);
  CHECK(node_of(man, "fit_all")["metrics"]["_"]["fits"] == 1);
  // Out of fold: train0's column from `fit` is the fit on the five other scenes, bit for bit,
  // and not the fit on all six.
  CHECK(bins_column(r, "fit_train0") == bins_column(r, "fit_but0_train0"));
  CHECK(bins_column(r, "fit_train0") != bins_column(r, "fit_all_train0"));
  CHECK(node_of(man, "fit_train0")["metrics"]["_"]["bins_out_of_fold"] == 1);
  // bins_fold=all never takes a leave-out fit, even for a scene whose id has one.
  CHECK(bins_column(r, "all_train0") == bins_column(r, "fit_all_train0"));
  CHECK(node_of(man, "all_train0")["metrics"]["_"]["bins_out_of_fold"] == 0);
  for (int k = 0; k < 3; ++k) {
    const std::string id = "test" + std::to_string(k);
    CHECK(bins_column(r, "fit_" + id) == bins_column(r, "fit_all_" + id));
    CHECK(node_of(man, "fit_" + id)["metrics"]["_"]["bins_out_of_fold"] == 0);
  }
  // The column is the competitor's score: on the test scenes it ranks the small tops first
  // (evaluate's geometry_bins_extent.AP > 0.8 on this world).
  double pos = 0, neg = 0, above = 0;
  for (int k = 0; k < 3; ++k) {
    const std::string id = "test" + std::to_string(k);
    auto v = bins_column(r, "fit_" + id);
    auto geo = r.get<Samples>(id, "geometry");
    std::vector<float> p, n;
    for (std::size_t i = 0; i < v.size(); ++i) (geo->y[i] > 0 ? p : n).push_back(v[i]);
    for (float a : p)
      for (float b : n) above += a > b;
    pos += static_cast<double>(p.size());
    neg += static_cast<double>(n.size()) * static_cast<double>(p.size());
  }
  REQUIRE(pos > 0);
  CHECK(above / neg > 0.95);  // AUROC over the test scenes' pairs within a scene
  CHECK(r.get<Samples>("fit_test0", "samples")->provenance.at("geometry.bins_columns") ==
        "height,vertical,horizontal,free,count,below,extent");
}

TEST_CASE("stacking: bad input — an unknown column, a column the geometry lacks", "[evaluate][stacking][bad-input]") {
  TempDir t;
  auto r = stacked(t, 2, 1, "<param name=\"columns\" value=\"height,hieght\"/>");
  CHECK_FALSE(r.res.ok);
  CHECK(r.res.error.find("scene 'train0': the geometry has no column 'hieght'") != std::string::npos);
  CHECK(r.res.error.find("height, proximity, vertical") != std::string::npos);
  // A model that bins 'extent' applied to geometry without it: the column and the scene named.
  TempDir u;
  std::string g = R"(<graph>
  <node id="a" stage="test.known_world"><param name="rule" value="tops"/><param name="scene" value="a"/></node>
  <node id="b" stage="test.known_world"><param name="rule" value="wall"/><param name="scene" value="b"/></node>
  <node id="fit" stage="geometry.fit_bins"><input port="geometry" from="a.geometry"/></node>
  <node id="j" stage="features.join_geometry"><input port="samples" from="b.geometry"/><input port="geometry" from="b.geometry"/>
    <input port="bins" from="fit.model"/></node>
</graph>)";
  auto bad = run_graph_on(evaluation_registry(), u, g, "bad.xml", {}, 1);
  CHECK_FALSE(bad.res.ok);
  CHECK(bad.res.error.find("scene 'b': the bins model reads geometry column 'extent', which this geometry lacks") != std::string::npos);
  // out_of_fold where the model has no fit without the scene (one training scene): refused,
  // never the fit that saw the scene's labels.
  TempDir v;
  std::string g1 = R"(<graph>
  <node id="a" stage="test.known_world"><param name="rule" value="tops"/><param name="scene" value="a"/></node>
  <node id="fit" stage="geometry.fit_bins"><input port="geometry" from="a.geometry"/></node>
  <node id="j" stage="features.join_geometry"><param name="bins_fold" value="out_of_fold"/><input port="samples" from="a.geometry"/>
    <input port="geometry" from="a.geometry"/><input port="bins" from="fit.model"/></node>
</graph>)";
  auto one = run_graph_on(evaluation_registry(), v, g1, "one.xml", {}, 1);
  CHECK_FALSE(one.res.ok);
  CHECK(one.res.error.find("scene 'a': input bins: no fit was made without this scene") != std::string::npos);
  CHECK(one.log.find("one training scene: no leave-one-out fit") != std::string::npos);
}

TEST_CASE("stacking: a binned model written and read back scores bit for bit as fitted, and malformed text is refused",
          "[evaluate][stacking][bad-input]") {
  using ctx3d::eval::BinnedModel;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-3.f, 3.f);
  std::vector<std::vector<float>> rows;
  std::vector<uint8_t> pos;
  for (int k = 0; k < 5000; ++k) {
    std::vector<float> r = {u(rng), u(rng) * 1e-3f, u(rng) * 1e4f};
    pos.push_back(r[0] > 1.f && r[1] < 0.f);
    rows.push_back(std::move(r));
  }
  BinnedModel m;
  m.fit(rows, pos, 10, 1e-3);
  REQUIRE(m.fitted());
  std::stringstream text;
  m.write(text);
  auto back = BinnedModel::read(text);
  std::size_t differ = 0;
  for (auto& r : rows) differ += m.logit(r) != back.logit(r);
  CHECK(differ == 0);
  auto refused = [](const std::string& t) {
    std::istringstream in(t);
    try {
      BinnedModel::read(in);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  CHECK(refused("columns 1\ncolumn x 1 2\nbeta 1 0x1p+0\n").find("expected 'column N'") != std::string::npos);
  CHECK(refused("columns 1\ncolumn 2 0x1p+1 0x1p+0\nbeta 4 0 0 0 0\n").find("not sorted") != std::string::npos);
  CHECK(refused("columns 1\ncolumn 1 0x1p+0\nbeta 2 0 0\n").find("2 coefficients for 3 bins") != std::string::npos);
  CHECK(refused("columns 1\ncolumn 1 nan\nbeta 3 0 0 0\n").find("not finite") != std::string::npos);
  CHECK(refused("columns 1\ncolumn 1 0x1p+0\n").find("ends before 'beta'") != std::string::npos);
}
