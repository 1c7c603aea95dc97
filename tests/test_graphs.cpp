// The fixed graphs in graphs/: each validates, and the demo (a tabletop context model on
// real mOSD scans) reaches its recorded metric floors, beside its baselines.
#include <catch2/catch.hpp>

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

TEST_CASE("demo graph: a tabletop context model on real scans beats its baselines", "[graphs][slow]") {
  auto p = plan_file(std::string(CTX3D_SOURCE_DIR) + "/graphs/demo.xml", {}, stage_registry());
  INFO(p.all());
  REQUIRE(p.ok);
  TempDir t;
  RunOptions opt;
  opt.out_dir = t / "demo";
  opt.use_cache = false;
  opt.keep_outputs = true;
  opt.progress = 0;
  std::ostringstream log;
  opt.log = &log;
  auto res = run_plan(p.plan, opt);
  INFO(res.error << log.str());
  REQUIRE(res.ok);
  auto m = data_cast<Metrics>(res.outputs["evaluate"]["metrics"][0].second);
  REQUIRE(m);
  // Floors recorded from the run in docs/results.md (E(5%) 0.42, AUROC 0.96 there).
  CHECK(m->at("model.E(5%)") >= 0.30);
  CHECK(m->at("model.AUROC") >= 0.90);
  CHECK(m->at("model.AP") >= 0.25);
  CHECK(m->at("model.E(5%)") > 3 * m->at("random.E(5%)"));
  CHECK(m->at("model.E(5%)") > 2 * m->at("height_prior.E(5%)"));
  CHECK(m->at("model.E(5%).ci_low") < m->at("model.E(5%)"));
  CHECK(fs::exists(t / "demo/metrics.json"));
  CHECK(fs::exists(t / "demo/e_curve.csv"));
  CHECK(fs::exists(t / "demo/heatmaps/test10.ply"));
}
