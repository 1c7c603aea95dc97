// The fixed graphs in graphs/: each validates; the tabletop graph (real mOSD scans) and the
// demo (synthetic rooms) reach their recorded metric floors, beside their baselines.
#include <catch2/catch.hpp>

#include <set>

#include <algorithm>
#include <memory>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"

using namespace ctx3d;

TEST_CASE("every graph in graphs/ validates", "[graphs]") {
  std::size_t n = 0;
  for (auto& e : fs::directory_iterator(std::string(CTX3D_SOURCE_DIR) + "/graphs")) {
    if (e.path().extension() != ".xml") continue;
    auto p = plan_file(e.path().string(), {}, stage_registry());
    INFO(e.path() << "\n" << p.all());
    CHECK(p.ok);
    ++n;
  }
  CHECK(n >= 4);
}

namespace {
// Runs one of graphs/ without the cache, keeping every output.
struct FixedRun {
  TempDir t;
  RunResult res;
  std::string log;
};
std::unique_ptr<FixedRun> run_fixed(const std::string& name, const std::string& out, const Overrides& ov = {}) {
  auto r = std::make_unique<FixedRun>();
  auto p = plan_file(std::string(CTX3D_SOURCE_DIR) + "/graphs/" + name, ov, stage_registry());
  if (!p.ok) {
    r->res.error = p.all();
    return r;
  }
  RunOptions opt;
  opt.out_dir = r->t / out;
  opt.use_cache = false;
  opt.keep_outputs = true;
  opt.progress = 0;
  std::ostringstream log;
  opt.log = &log;
  r->res = run_plan(p.plan, opt);
  r->log = log.str();
  return r;
}
}  // namespace

TEST_CASE("tabletop graph: a tabletop context model on real scans beats its baselines", "[graphs][slow]") {
  auto run = run_fixed("tabletop.xml", "demo");
  auto& res = run->res;
  auto& t = run->t;
  INFO(res.error << run->log);
  REQUIRE(res.ok);
  auto m = data_cast<Metrics>(res.outputs["evaluate"]["metrics"][0].second);
  REQUIRE(m);
  // Floors recorded from the run in docs/results.md (E(5%) 0.42, AUROC 0.96 there).
  CHECK(m->at("model.E(5%)") >= 0.30);
  CHECK(m->at("model.AUROC") >= 0.90);
  CHECK(m->at("model.AP") >= 0.25);
  CHECK(m->at("model.E(5%)") > 3 * m->at("random.E(5%)"));
  CHECK(m->at("model.E(5%)") > 2 * m->at("height.E(5%)"));
  CHECK(m->at("model.E(5%).ci_low") < m->at("model.E(5%)"));
  // With the objects present, the no-training detector rule finds them: present-object
  // numbers measure detection, not context (docs/evaluation.md).
  // (Positives are 6% of the reached candidates, so E(5%) cannot exceed about 0.8.)
  CHECK(m->at("proximity.AUROC") >= 0.99);
  CHECK(m->at("proximity.E(10%)") >= 0.95);
  CHECK(m->at("paired.proximity.E(5%).ci_high") < 0);
  CHECK(fs::exists(t / "demo/metrics.json"));
  CHECK(fs::exists(t / "demo/e_curve.csv"));
  CHECK(fs::exists(t / "demo/heatmaps/test10.ply"));
}

TEST_CASE("demo graph: a trash-bin context model on unseen synthetic rooms, with and without the bins", "[graphs][slow]") {
  auto run = run_fixed("demo.xml", "demo");
  auto& res = run->res;
  auto& t = run->t;
  INFO(res.error << run->log);
  REQUIRE(res.ok);
  // Floors below the run recorded in docs/results.md.
  auto m = data_cast<Metrics>(res.outputs["evaluate"]["metrics"][0].second);
  REQUIRE(m);
  CHECK(m->at("model.E(5%)") >= 0.6);
  CHECK(m->at("model.AUROC") >= 0.9);
  CHECK(m->at("model.E(5%)") > 3 * m->at("random.E(5%)"));
  CHECK(m->at("model.E(5%)") > m->at("height.E(5%)"));
  CHECK(m->at("model.object_hit_rate") >= 0.5);
  // Every competitor is there, with its paired difference.
  for (std::string c : {"proximity", "height", "height_wall", "geometry"}) {
    INFO(c);
    auto key = "paired." + c + ".E(5%).ci_low";
    CHECK(std::any_of(m->values.begin(), m->values.end(), [&](auto& kv) { return kv.first == key; }));
  }
  // The thesis's central case: the bins' points were taken out, their context stays.
  // Recorded (docs/results.md): the model does NOT beat height_wall here (paired
  // difference -0.078, interval spanning 0); the floors below guard against regressions.
  auto r = data_cast<Metrics>(res.outputs["removed_evaluate"]["metrics"][0].second);
  REQUIRE(r);
  CHECK(r->at("instances") == 3);
  CHECK(r->at("model.AUROC") >= 0.8);
  CHECK(r->at("model.E(5%)") >= 0.05);
  CHECK(r->at("paired.height_wall.E(5%)") >= -0.2);
  CHECK(r->at("paired.height_wall.AUROC") >= -0.05);
  for (std::string f : {"metrics.json", "removed_metrics.json", "competitors.csv", "removed_competitors.csv",
                        "plots/reliability.png", "plots/e_curve.svg", "plots/e_curve.png", "model.ctx3d",
                        "pictures/test_1000_office_top.png", "pictures/removed_2002_bathroom_perspective.png", "heatmaps/test_1001_kitchen.ply"}) {
    INFO(f);
    CHECK(fs::exists(t / ("demo/" + f)));
  }
}

TEST_CASE("removed_context graph: present, removed and filled objects on real labelled scans in one run", "[graphs][slow]") {
  // Small: 3 training scans, 2 test scans evaluated three times (the same scenes: their
  // files must not collide).
  TempDir lists;
  auto mosd = shared_data("mosd/");
  auto train = lists.file("train.txt", mosd + "learn10.pcd\n" + mosd + "learn11.pcd\n" + mosd + "learn12.pcd\n");
  auto test = lists.file("test.txt", mosd + "test10.pcd\n" + mosd + "test11.pcd\n");
  Overrides ov;
  ov.vars = {{"train", train}, {"test", test}, {"max_train_samples", "1500"}};
  auto run = run_fixed("removed_context.xml", "removed", ov);
  auto& res = run->res;
  INFO(res.error << run->log);
  REQUIRE(res.ok);
  auto present = data_cast<Metrics>(res.outputs["evaluate"]["metrics"][0].second);
  auto removed = data_cast<Metrics>(res.outputs["removed_evaluate"]["metrics"][0].second);
  auto filled = data_cast<Metrics>(res.outputs["filled_evaluate"]["metrics"][0].second);
  REQUIRE(present);
  REQUIRE(removed);
  REQUIRE(filled);
  // The same objects in all three: their instances, and positives from the removed points.
  CHECK(removed->at("instances") == present->at("instances"));
  CHECK(filled->at("instances") == present->at("instances"));
  CHECK(removed->at("positives") > 0);
  // With the objects present the detector rule finds them; with them removed it cannot.
  CHECK(present->at("proximity.AUROC") > 0.95);
  CHECK(removed->at("proximity.AUROC") < present->at("proximity.AUROC") - 0.2);
  for (std::string f : {"metrics.json", "removed_metrics.json", "filled_metrics.json", "filled_competitors.csv",
                        "pictures/removed_test10_top.png", "pictures/filled_test11_perspective.png"}) {
    INFO(f);
    CHECK(fs::exists(run->t / ("removed/" + f)));
  }
}

TEST_CASE("removed_context graph with removed_training=surroundings: each removed set has a model trained on scans cut the same way",
          "[graphs][slow]") {
  TempDir lists;
  auto mosd = shared_data("mosd/");
  auto train = lists.file("train.txt", mosd + "learn10.pcd\n" + mosd + "learn11.pcd\n");
  auto test = lists.file("test.txt", mosd + "test10.pcd\n");
  Overrides ov;
  ov.vars = {{"train", train}, {"test", test}, {"max_train_samples", "1500"}, {"removed_training", "surroundings"}};
  auto run = run_fixed("removed_context.xml", "surr", ov);
  auto& res = run->res;
  INFO(res.error << run->log);
  REQUIRE(res.ok);
  // Two more trainings on the same scans: cut, and cut and filled. Neither sees an object.
  for (std::string chain : {"surr_train_remove", "surr_filled_train_remove"}) {
    INFO(chain);
    REQUIRE(res.outputs[chain]["scene"].size() == 2);
    auto sc = data_cast<Scene>(res.outputs[chain]["scene"][0].second);
    REQUIRE(sc);
    std::size_t objects_left = 0;
    for (auto id : sc->labels_of("object"))
      for (auto& q : *sc->cloud) objects_left += q.label == id;
    CHECK(objects_left == 0);
    CHECK(sc->removed->size() > 0);
  }
  auto cut = data_cast<Scene>(res.outputs["surr_train_remove"]["scene"][0].second);
  auto filled = data_cast<Scene>(res.outputs["surr_filled_train_remove"]["scene"][0].second);
  CHECK(filled->cloud->size() > cut->cloud->size());  // the support under the objects filled
  // Each model has the geometric descriptors beside VFH, and is written under its own name.
  auto as_is = data_cast<Samples>(res.outputs["train_features"]["samples"][0].second);
  auto surr = data_cast<Samples>(res.outputs["surr_train_features"]["samples"][0].second);
  REQUIRE(as_is);
  REQUIRE(surr);
  CHECK(surr->dim > as_is->dim);
  for (std::string f : {"model.ctx3d", "surroundings_model.ctx3d", "surroundings_filled_model.ctx3d", "removed_metrics.json",
                        "filled_metrics.json"}) {
    INFO(f);
    CHECK(fs::exists(run->t / ("surr/" + f)));
  }
}

TEST_CASE("train_objects=mixed: each training scan once as it is and once with the objects cut, in one balanced set", "[graphs][slow]") {
  TempDir lists;
  auto mosd = shared_data("mosd/");
  auto train = lists.file("train.txt", mosd + "learn10.pcd\n" + mosd + "learn11.pcd\n");
  auto test = lists.file("test.txt", mosd + "test10.pcd\n");
  Overrides ov;
  ov.vars = {{"train", train}, {"test", test}, {"max_train_samples", "1500"}, {"train_objects", "mixed"}};
  auto run = run_fixed("removed_context.xml", "mixed", ov);
  auto& res = run->res;
  INFO(res.error << run->log);
  REQUIRE(res.ok);
  // Two chains over the same two scans: the cut one has no object points left.
  REQUIRE(res.outputs["train_features"]["samples"].size() == 2);
  REQUIRE(res.outputs["train_cut_features"]["samples"].size() == 2);
  auto as_is = data_cast<Scene>(res.outputs["train_remove"]["scene"][0].second);
  auto cut = data_cast<Scene>(res.outputs["train_cut_remove"]["scene"][0].second);
  REQUIRE(as_is);
  REQUIRE(cut);
  CHECK(cut->cloud->size() < as_is->cloud->size());
  std::size_t objects_left = 0;
  for (auto id : cut->labels_of("object"))
    for (auto& q : *cut->cloud) objects_left += q.label == id;
  CHECK(objects_left == 0);
  // One balanced set from both: four items, positives from each chain.
  auto bal = data_cast<Samples>(res.outputs["balance"]["samples"][0].second);
  REQUIRE(bal);
  CHECK(bal->scene_ids.size() == 4);
  std::set<uint32_t> with_pos;
  for (std::size_t r = 0; r < bal->rows(); ++r)
    if (bal->y[r] > 0) with_pos.insert(bal->scene[r]);
  CHECK(with_pos.size() >= 3);
  CHECK(fs::exists(run->t / "mixed/removed_metrics.json"));
}

TEST_CASE("place_classify graph: every place method and competitor runs, with accuracy floors on a small set", "[graphs][slow]") {
  Overrides ov;
  // Five training rooms hold no bathtub (one bathroom, too small for one): the mirror,
  // another bathroom-only class, stands in for it.
  ov.vars = {{"train_rooms", "5"}, {"val_rooms", "10"}, {"test_rooms", "10"}, {"removed_rooms", "5"}, {"max_train_samples", "1000"},
             {"class_9", "mirror"}};
  auto run = run_fixed("place_classify.xml", "place", ov);
  auto& res = run->res;
  INFO(res.error << run->log);
  REQUIRE(res.ok);
  auto acc = [&](const std::string& node) {
    auto m = data_cast<Metrics>(res.outputs.at(node).at("metrics").at(0).second);
    REQUIRE(m);
    return m->at("accuracy");
  };
  // Chance is 0.2 (five places, two rooms each). Floors well below the measured values
  // (docs/results.md) so they catch breakage, not noise.
  CHECK(acc("geometry") >= 0.5);
  CHECK(acc("presence") >= 0.5);
  for (std::string n : {"thesis", "calibrated", "learned", "combined", "thesis_removed", "calibrated_removed",
                        "learned_removed", "combined_removed"}) {
    INFO(n);
    double a = acc(n);
    CHECK(a >= 0);
    CHECK(a <= 1);
  }
  for (std::string f : {"learned_places.csv", "learned_confusion.csv", "geometry_confusion.csv", "thesis_places.csv",
                        "calibrated_places.csv", "presence_places.csv", "test_room_features.csv", "kb.csv"}) {
    INFO(f);
    CHECK(fs::exists(run->t / ("place/" + f)));
  }
}
