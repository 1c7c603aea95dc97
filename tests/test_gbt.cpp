// Gradient-boosted trees (plugins/gbt: gbt.train, gbt.predict) against their oracle,
// XGBoost's own C API called here on the same rows: probabilities, learning, determinism,
// refusals, and the fixed graphs with the classifier swapped by a variable.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iterator>
#include <limits>

#include <catch2/catch.hpp>
#include <xgboost/c_api.h>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"
#include "stage_context.hpp"

using namespace ctx3d;

namespace {

// data (training) and test are test.samples of the testing plugin: 10 features, two
// Gaussian classes `separation` apart, one labelled candidate per sample.
std::string gbt_graph(const std::string& train_params = "", const std::string& data_params = "",
                      const std::string& predict_params = "") {
  const bool sized = data_params.find("name=\"n\"") != std::string::npos;
  return std::string(R"(<graph seed="5">
  <node id="data" stage="test.samples">)") + (sized ? "" : "<param name=\"n\" value=\"1500\"/>") + data_params + R"(</node>
  <node id="test" stage="test.samples">)" + (sized ? "" : "<param name=\"n\" value=\"800\"/>") + data_params + R"(</node>
  <node id="train" stage="gbt.train"><param name="rounds" value="60"/>)" + train_params + R"(<input port="samples" from="data.samples"/></node>
  <node id="predict" stage="gbt.predict">)" + predict_params + R"(<input port="model" from="train.model"/>
    <input port="samples" from="test.samples"/><input port="candidates" from="test.candidates"/></node>
</graph>)";
}

void xgb(int rc) {
  if (rc != 0) FAIL("XGBoost: " << XGBGetLastError());
}

// XGBoost's own predictor: the model loaded from the payload, a DMatrix of the rows,
// XGBoosterPredictFromDMatrix.
std::vector<float> oracle(const Model& model, const Samples& s) {
  BoosterHandle b = nullptr;
  xgb(XGBoosterCreate(nullptr, 0, &b));
  xgb(XGBoosterLoadModelFromBuffer(b, model.payload.data(), model.payload.size()));
  DMatrixHandle d = nullptr;
  xgb(XGDMatrixCreateFromMat(s.x.data(), s.rows(), s.dim, std::numeric_limits<float>::quiet_NaN(), &d));
  const bst_ulong* shape = nullptr;
  bst_ulong ndim = 0;
  const float* out = nullptr;
  xgb(XGBoosterPredictFromDMatrix(b, d, R"({"type": 0, "training": false, "iteration_begin": 0, "iteration_end": 0, "strict_shape": false})",
                                  &shape, &ndim, &out));
  REQUIRE(ndim == 1);
  REQUIRE(shape[0] == s.rows());
  std::vector<float> p(out, out + s.rows());
  XGDMatrixFree(d);
  XGBoosterFree(b);
  return p;
}

// Mann-Whitney AUROC of scores against +1/-1 labels (ties count half).
double auroc(const std::vector<float>& p, const std::vector<int8_t>& label) {
  double pairs = 0, wins = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (label[i] > 0)
      for (std::size_t j = 0; j < p.size(); ++j)
        if (label[j] < 0) {
          pairs += 1;
          wins += p[i] > p[j] ? 1 : p[i] == p[j] ? 0.5 : 0;
        }
  return pairs ? wins / pairs : 0;
}

// FakeContext with gathered inputs (for gbt.train run directly).
struct GatherContext : FakeContext {
  using FakeContext::FakeContext;
  std::vector<std::pair<std::string, DataPtr>> items;
  std::vector<std::pair<std::string, DataPtr>> gather_data(const std::string&) const override { return items; }
  bool connected(const std::string& port) const override { return port == "samples" ? !items.empty() : in.count(port) > 0; }
};

const StageInfo& stage(const std::string& name) {
  auto* info = full_registry().find(name);
  REQUIRE(info);
  return *info;
}

}  // namespace

TEST_CASE("gbt.predict's probabilities are XGBoost's own predictor's, bit for bit", "[gbt]") {
  TempDir t;
  auto g = run_graph_with(full_registry(), t, gbt_graph());
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto model = g.get<Model>("train", "model");
  auto test = g.get<Samples>("test", "samples");
  auto probs = g.get<Probabilities>("predict", "probabilities");
  REQUIRE(model->format == "ctx3d-gbt/1");
  const auto ref = oracle(*model, *test);
  // One sample per candidate, so each candidate's probability (max over its one sample) is
  // that sample's: gbt.predict's in-place prediction on the Samples buffer and XGBoost's
  // DMatrix predictor walk the same trees on the same floats and must agree exactly (==,
  // not to a tolerance; both are float).
  std::size_t differ = 0;
  double worst = 0;
  for (std::size_t r = 0; r < test->rows(); ++r) {
    float ours = probs->p[test->candidate[r]];
    differ += ours != ref[r];
    worst = std::max(worst, std::fabs(double(ours) - ref[r]));
  }
  INFO("max |ours - XGBoost| = " << worst);
  CHECK(differ == 0);
  CHECK(probs->reached.size() == test->rows());
  CHECK(std::all_of(probs->reached.begin(), probs->reached.end(), [](uint8_t r) { return r == 1; }));
  CHECK(probs->label == g.get<Candidates>("test", "candidates")->label);

  SECTION("the per-candidate reduction and the reached convention are svm.predict's") {
    // Samples reaching candidate r % 5 of 6 (candidate 5: none): max and mean per candidate.
    auto s = std::make_shared<Samples>(*test);
    for (std::size_t r = 0; r < s->rows(); ++r) s->candidate[r] = static_cast<uint32_t>(r % 5);
    auto cand = std::make_shared<Candidates>();
    cand->points.assign(6, {0, 0, 0});
    cand->label = {1, -1, 1, -1, 1, -1};
    for (std::string aggregate : {"max", "mean"}) {
      FakeContext ctx(stage("gbt.predict"));
      ctx.set("aggregate", aggregate);
      ctx.set("threads", "2");
      ctx.in["model"] = model;
      ctx.in["samples"] = s;
      ctx.in["candidates"] = cand;
      ctx.run();
      auto out = data_cast<Probabilities>(ctx.out["probabilities"]);
      REQUIRE(out);
      for (uint32_t c = 0; c < 5; ++c) {
        float mx = 0, sum = 0;
        uint32_t hits = 0;
        for (std::size_t r = c; r < s->rows(); r += 5) mx = std::max(mx, ref[r]), sum += ref[r], ++hits;
        INFO(aggregate << " candidate " << c);
        CHECK(out->p[c] == (aggregate == "max" ? mx : sum / static_cast<float>(hits)));
        CHECK(out->reached[c] == 1);
      }
      CHECK(out->p[5] == 0);
      CHECK(out->reached[5] == 0);
      CHECK(ctx.metrics.at("candidates_without_samples") == 1);
      CHECK(ctx.metrics.at("samples") == static_cast<double>(s->rows()));
      CHECK(out->label == cand->label);
    }
  }
}

TEST_CASE("gbt.train learns a separable synthetic problem (and not a problem without signal)", "[gbt]") {
  TempDir t;
  // Default separation 1: the histogram bins differ by 5 between the classes (sd 4), so
  // held-out AUROC is high; separation 0: the same data without a class difference.
  auto sep = run_graph_with(full_registry(), t, gbt_graph(), "sep.xml");
  auto none = run_graph_with(full_registry(), t, gbt_graph("", "<param name=\"separation\" value=\"0\"/>"), "none.xml");
  INFO(sep.res.error << none.res.error);
  REQUIRE(sep.res.ok);
  REQUIRE(none.res.ok);
  auto a = sep.get<Probabilities>("predict", "probabilities");
  auto b = none.get<Probabilities>("predict", "probabilities");
  double auc = auroc(a->p, a->label), auc0 = auroc(b->p, b->label);
  INFO("held-out AUROC: separable " << auc << ", no signal " << auc0);
  CHECK(auc >= 0.97);
  CHECK(auc0 > 0.4);
  CHECK(auc0 < 0.6);
  // Probabilities: the positives' mean well above the negatives'.
  double pos = 0, neg = 0, np = 0, nn = 0;
  for (std::size_t k = 0; k < a->p.size(); ++k) (a->label[k] > 0 ? (pos += a->p[k], np += 1) : (neg += a->p[k], nn += 1));
  CHECK(pos / np > neg / nn + 0.5);
  for (float p : a->p) REQUIRE((p >= 0 && p <= 1));
  auto model = sep.get<Model>("train", "model");
  CHECK(model->meta.at("trees") == "60");
  CHECK(model->meta.at("objective") == "binary:logistic");
  CHECK(model->meta.at("dim") == "10");
  CHECK(model->meta.at("blocks") == "height:0:1,orientation:1:1,vfh_viewpoint:2:8");
}

TEST_CASE("gbt.train is deterministic: identical runs, any thread count, give byte-identical models", "[gbt]") {
  TempDir t;
  const std::string sampled = "<param name=\"subsample\" value=\"0.7\"/><param name=\"colsample\" value=\"0.6\"/>";
  auto one = run_graph_with(full_registry(), t, gbt_graph(sampled + "<param name=\"threads\" value=\"1\"/>"), "a.xml");
  auto again = run_graph_with(full_registry(), t, gbt_graph(sampled + "<param name=\"threads\" value=\"1\"/>"), "b.xml");
  auto two = run_graph_with(full_registry(), t, gbt_graph(sampled + "<param name=\"threads\" value=\"2\"/>"), "c.xml");
  auto other_seed = run_graph_with(full_registry(), t, gbt_graph(sampled + "<param name=\"seed\" value=\"2\"/>"), "d.xml");
  REQUIRE(one.res.ok);
  REQUIRE(again.res.ok);
  REQUIRE(two.res.ok);
  REQUIRE(other_seed.res.ok);
  const auto& p1 = one.get<Model>("train", "model")->payload;
  CHECK(p1.size() > 1000);
  CHECK(p1 == again.get<Model>("train", "model")->payload);
  CHECK(p1 == two.get<Model>("train", "model")->payload);
  // The seed is what subsample and colsample draw from: another seed, another model.
  CHECK(p1 != other_seed.get<Model>("train", "model")->payload);
  CHECK(one.get<Probabilities>("predict", "probabilities")->p == two.get<Probabilities>("predict", "probabilities")->p);
}

TEST_CASE("gbt.predict refuses another family's model and samples made otherwise, naming the problem", "[gbt][bad-input]") {
  TempDir t;
  // An SVM model given to gbt.predict.
  auto svm = run_graph_with(full_registry(), t, R"(<graph>
  <node id="data" stage="test.samples"/>
  <node id="train" stage="svm.train"><input port="samples" from="data.samples"/></node>
  <node id="predict" stage="gbt.predict"><input port="model" from="train.model"/>
    <input port="samples" from="data.samples"/><input port="candidates" from="data.candidates"/></node>
</graph>)", "svm.xml");
  INFO(svm.res.error);
  CHECK(svm.res.error.find("node 'predict' (stage gbt.predict)") != std::string::npos);
  CHECK(svm.res.error.find("model format 'ctx3d-svm/1' is not 'ctx3d-gbt/1'") != std::string::npos);
  CHECK(svm.res.error.find("svm.predict") != std::string::npos);
  // And the other way round: svm.predict names gbt.predict.
  auto gbt = run_graph_with(full_registry(), t, R"(<graph>
  <node id="data" stage="test.samples"/>
  <node id="train" stage="gbt.train"><param name="rounds" value="5"/><input port="samples" from="data.samples"/></node>
  <node id="predict" stage="svm.predict"><input port="model" from="train.model"/>
    <input port="samples" from="data.samples"/><input port="candidates" from="data.candidates"/></node>
</graph>)", "gbt_to_svm.xml");
  INFO(gbt.res.error);
  CHECK(gbt.res.error.find("model format 'ctx3d-gbt/1' is not 'ctx3d-svm/1'") != std::string::npos);
  CHECK(gbt.res.error.find("predict it with gbt.predict") != std::string::npos);
  // Another feature layout.
  auto layout = run_graph_with(full_registry(), t, gbt_graph("", "", ""), "ok.xml");
  REQUIRE(layout.res.ok);
  auto model = layout.get<Model>("train", "model");
  auto other = run_graph_with(full_registry(), t, R"(<graph>
  <node id="data" stage="test.samples"/>
  <node id="test" stage="test.samples"><param name="other_layout" value="true"/></node>
  <node id="train" stage="gbt.train"><param name="rounds" value="5"/><input port="samples" from="data.samples"/></node>
  <node id="predict" stage="gbt.predict"><input port="model" from="train.model"/>
    <input port="samples" from="test.samples"/><input port="candidates" from="test.candidates"/></node>
</graph>)", "layout.xml");
  CHECK(other.res.error.find("the model was trained on features [height(1), orientation(1), vfh_viewpoint(8) = 10] but the "
                             "samples have [height(1), orientation(1), shape(8) = 10]") != std::string::npos);

  // The preprocessing: samples with a provenance record, trained directly.
  auto base = layout.get<Samples>("data", "samples");
  auto made = [&](const std::string& object_size, const std::string& normal_radius) {
    auto s = std::make_shared<Samples>(*base);
    s->provenance = {{"object_size", object_size}, {"spacing", "keep"}, {"normal_radius", normal_radius},
                     {"descriptor", "context_vfh"}, {"feature_blocks", "height:1,orientation:1,vfh_viewpoint:8"}};
    return s;
  };
  GatherContext train(stage("gbt.train"));
  train.set("rounds", "10");
  train.items = {{"a", made("0.3", "0.03")}, {"b", made("0.3", "0.03")}};
  train.run();
  auto m = data_cast<Model>(train.out["model"]);
  REQUIRE(m);
  CHECK(m->meta.at("pre.object_size") == "0.3");
  CHECK(m->meta.at("pre.normal_radius") == "0.03");
  CHECK(m->meta.at("training_samples") == std::to_string(2 * base->rows()));
  CHECK(train.warnings.empty());
  auto cand = layout.get<Candidates>("data", "candidates");
  auto predict = [&](std::shared_ptr<Samples> s) {
    FakeContext ctx(stage("gbt.predict"));
    ctx.in["model"] = m;
    ctx.in["samples"] = s;
    ctx.in["candidates"] = cand;
    ctx.run();
    return data_cast<Probabilities>(ctx.out["probabilities"]);
  };
  CHECK(predict(made("0.3", "0.03")) != nullptr);
  CHECK_THROWS_WITH(predict(made("0.2", "0.05")),
                    Catch::Contains("the model was trained with object_size 0.3, these samples were made with 0.2; normal_radius 0.03 vs 0.05"));
  // Training samples of two preprocessings are refused too (provenance::merge).
  GatherContext mixed(stage("gbt.train"));
  mixed.items = {{"a", made("0.3", "0.03")}, {"b", made("0.2", "0.03")}};
  CHECK_THROWS_WITH(mixed.run(), Catch::Contains("the samples were made with different preprocessing: object_size 0.3 ('a') vs 0.2 ('b')"));
  // A truncated payload: XGBoost's own error, named.
  auto broken = std::make_shared<Model>(*m);
  broken->payload.resize(broken->payload.size() / 2);
  FakeContext ctx(stage("gbt.predict"));
  ctx.in["model"] = broken;
  ctx.in["samples"] = made("0.3", "0.03");
  ctx.in["candidates"] = cand;
  CHECK_THROWS_WITH(ctx.run(), Catch::Contains("XGBoost XGBoosterLoadModelFromBuffer failed"));
}

TEST_CASE("bad training inputs of gbt.train are clear errors", "[gbt][bad-input]") {
  TempDir t;
  auto empty = run_graph_with(full_registry(), t, gbt_graph("", "<param name=\"n\" value=\"0\"/>"), "empty.xml");
  INFO(empty.res.error);
  CHECK(empty.res.error.find("the training set is empty") != std::string::npos);
  auto single = run_graph_with(full_registry(), t, gbt_graph("", "<param name=\"positive_share\" value=\"0\"/>"), "single.xml");
  CHECK(single.res.error.find("the training set holds a single class (0 positive of 1500)") != std::string::npos);
  auto nan = run_graph_with(full_registry(), t, gbt_graph("", "<param name=\"with_nan\" value=\"true\"/>"), "nan.xml");
  CHECK(nan.res.error.find("has a non-finite feature 0") != std::string::npos);
  CHECK(nan.res.error.find("node 'train' (stage gbt.train)") != std::string::npos);
}

TEST_CASE("graphs: classifier=gbt swaps train and predict in every graph using the shared parts", "[gbt][graphs]") {
  for (std::string name : {"demo.xml", "train_context.xml", "evaluate_context.xml", "synthetic_removed.xml", "removed_context.xml"}) {
    INFO(name);
    const std::string file = std::string(CTX3D_SOURCE_DIR) + "/graphs/" + name;
    auto svm = plan_file(file, {}, stage_registry());
    INFO(svm.all());
    REQUIRE(svm.ok);
    Overrides ov;
    ov.vars["classifier"] = "gbt";
    auto gbt = plan_file(file, ov, stage_registry());
    INFO(gbt.all());
    REQUIRE(gbt.ok);
    for (auto& n : gbt.plan.nodes) {
      const auto& id = n.decl.id;
      if (id == "train") {
        CHECK(n.decl.stage == "gbt.train");
        CHECK(svm.plan.nodes[svm.plan.index_of(id)].decl.stage == "svm.train");
      }
      if (id == "predict" || (id.size() > 8 && id.compare(id.size() - 8, 8, "_predict") == 0)) {
        CHECK(n.decl.stage == "gbt.predict");
        CHECK(svm.plan.nodes[svm.plan.index_of(id)].decl.stage == "svm.predict");
      }
    }
    CHECK(gbt.plan.index_of("train") != std::string::npos);
  }
  // An unknown family: the include names the missing part.
  Overrides bad;
  bad.vars["classifier"] = "forest";
  auto p = plan_file(std::string(CTX3D_SOURCE_DIR) + "/graphs/demo.xml", bad, stage_registry());
  CHECK_FALSE(p.ok);
  CHECK(p.has("classifier_forest.xml"));
}

TEST_CASE("demo graph with classifier=gbt through the command line: metrics with a real E(5%)", "[gbt][graphs][slow]") {
  TempDir t;
  const std::string cmd = std::string(CTX3D_BINARY_DIR) + "/ctx3d run " + CTX3D_SOURCE_DIR +
                          "/graphs/demo.xml --set classifier=gbt --no-cache --out " + (t / "demo") + " > " + (t / "log.txt") + " 2>&1";
  int rc = std::system(cmd.c_str());
  std::ifstream logf(t / "log.txt");
  std::string log((std::istreambuf_iterator<char>(logf)), std::istreambuf_iterator<char>());
  INFO(cmd << "\n" << log);
  REQUIRE(rc == 0);
  REQUIRE(fs::exists(t / "demo/metrics.json"));
  REQUIRE(fs::exists(t / "demo/removed_metrics.json"));
  auto m = read_json(t / "demo/metrics.json");
  INFO(m.dump(1));
  // evaluate.context writes pooled.model.E(5%) as a number (null when not finite).
  REQUIRE(m["pooled"]["model"]["E(5%)"].is_number());
  const double e5 = m["pooled"]["model"]["E(5%)"].get<double>();
  CHECK(std::isfinite(e5));
  CHECK(e5 >= 0);
  CHECK(e5 <= 1);
  auto manifest = read_json(t / "demo/manifest.json");
  CHECK(node_of(manifest, "train")["stage"] == "gbt.train");
  CHECK(node_of(manifest, "predict")["stage"] == "gbt.predict");
  CHECK(node_of(manifest, "removed_predict")["stage"] == "gbt.predict");
}
