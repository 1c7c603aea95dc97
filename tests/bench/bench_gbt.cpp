// Prediction with gradient-boosted trees: the gbt.predict stage against XGBoost's own
// predictors on the same model and the same real samples, at 1 and 2 threads, as ratios in
// this run. The references, each a booster loaded from the same payload:
//   dmatrix: XGDMatrixCreateFromMat_omp + XGBoosterPredictFromDMatrix (the classic path);
//   inplace: XGBoosterPredictFromDense on the Samples buffer, one call per scene.
// gbt.predict is XGBoost underneath (in-place prediction in blocks of rows), so it is no
// faster tree walker: ours / inplace measures our overhead (the checks, the blocks, the
// per-candidate reduction), ours / dmatrix adds the DMatrix copy we skip. The model and
// samples come from a graph run (graphs/demo.xml with classifier=gbt by default) through
// the cache; only the predictors are timed, each run directly (no kernel scheduling),
// scene after scene, each ending with the same per-candidate maximum.
//   bench_gbt [CACHE_DIR [GRAPH]]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include <xgboost/c_api.h>

#include "../helpers.hpp"
#include "ctx3d/artifacts.hpp"
#include "../stage_context.hpp"

using namespace ctx3d;

namespace {
void xgb(int rc) {
  if (rc != 0) throw std::runtime_error(std::string("XGBoost: ") + XGBGetLastError());
}
double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  std::string cache = argc > 1 ? argv[1] : "/tmp/gbt-cache";
  std::string graph = argc > 2 ? argv[2] : std::string(CTX3D_SOURCE_DIR) + "/graphs/demo.xml";
  Overrides ov;
  ov.vars["classifier"] = "gbt";
  auto p = plan_file(graph, ov, stage_registry());
  if (!p.ok) throw std::runtime_error(p.all());
  TempDir t;
  RunOptions opt;
  opt.out_dir = t / "out";
  opt.cache_dir = cache;
  opt.jobs = 2;
  opt.progress = 0;
  opt.keep_outputs = true;
  std::ostringstream log;
  opt.log = &log;
  std::printf("graph %s (classifier=gbt), cache %s: running (cached nodes are reused)\n", graph.c_str(), cache.c_str());
  auto res = run_plan(p.plan, opt);
  if (!res.ok) throw std::runtime_error(res.error);
  auto model = data_cast<Model>(res.outputs["train"]["model"].at(0).second);
  std::vector<std::shared_ptr<const Samples>> samples;
  std::vector<std::shared_ptr<const Candidates>> cands;
  for (auto& kv : res.outputs["test_features"]["samples"]) samples.push_back(data_cast<Samples>(kv.second));
  for (auto& kv : res.outputs["test_candidates"]["candidates"]) cands.push_back(data_cast<Candidates>(kv.second));
  if (!model || samples.empty() || samples.size() != cands.size()) throw std::runtime_error("no model or test samples in the run");
  double total = 0;
  for (auto& s : samples) total += static_cast<double>(s->rows());
  std::printf("model: %s trees, %s training samples, %zu-byte payload; %zu test scenes, %.0f samples x %u features\n",
              model->meta.at("trees").c_str(), model->meta.at("training_samples").c_str(), model->payload.size(), samples.size(),
              total, samples[0]->dim);

  const StageInfo* info = stage_registry().find("gbt.predict");
  std::vector<std::vector<float>> ours_p(samples.size()), ref_p(samples.size()), inplace_p(samples.size());
  auto ours = [&](int threads) {
    double t0 = now();
    for (std::size_t k = 0; k < samples.size(); ++k) {
      FakeContext ctx(*info);
      ctx.set("threads", std::to_string(threads));
      ctx.in["model"] = model;
      ctx.in["samples"] = samples[k];
      ctx.in["candidates"] = cands[k];
      ctx.run();
      auto out = data_cast<Probabilities>(ctx.out["probabilities"]);
      ours_p[k] = out->p;  // per candidate, for the agreement check below
    }
    return now() - t0;
  };
  auto ref = [&](int threads) {
    double t0 = now();
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const Samples& s = *samples[k];
      BoosterHandle b = nullptr;
      xgb(XGBoosterCreate(nullptr, 0, &b));
      xgb(XGBoosterLoadModelFromBuffer(b, model->payload.data(), model->payload.size()));
      xgb(XGBoosterSetParam(b, "nthread", std::to_string(threads).c_str()));
      DMatrixHandle d = nullptr;
      xgb(XGDMatrixCreateFromMat_omp(s.x.data(), s.rows(), s.dim, NAN, &d, threads));
      const bst_ulong* shape = nullptr;
      bst_ulong ndim = 0;
      const float* out = nullptr;
      xgb(XGBoosterPredictFromDMatrix(b, d, R"({"type": 0, "training": false, "iteration_begin": 0, "iteration_end": 0, "strict_shape": false})",
                                      &shape, &ndim, &out));
      // The same max per candidate, so both sides end with the same numbers.
      std::vector<float> pc(cands[k]->points.size(), 0.f);
      for (std::size_t r = 0; r < s.rows(); ++r) pc[s.candidate[r]] = std::max(pc[s.candidate[r]], out[r]);
      ref_p[k] = std::move(pc);
      XGDMatrixFree(d);
      XGBoosterFree(b);
    }
    return now() - t0;
  };
  auto inplace = [&](int threads) {
    double t0 = now();
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const Samples& s = *samples[k];
      BoosterHandle b = nullptr;
      xgb(XGBoosterCreate(nullptr, 0, &b));
      xgb(XGBoosterLoadModelFromBuffer(b, model->payload.data(), model->payload.size()));
      xgb(XGBoosterSetParam(b, "nthread", std::to_string(threads).c_str()));
      const std::string values = "{\"data\": [" + std::to_string(reinterpret_cast<std::uintptr_t>(s.x.data())) +
                                 ", true], \"shape\": [" + std::to_string(s.rows()) + ", " + std::to_string(s.dim) +
                                 "], \"typestr\": \"<f4\", \"version\": 3}";
      const bst_ulong* shape = nullptr;
      bst_ulong ndim = 0;
      const float* out = nullptr;
      xgb(XGBoosterPredictFromDense(b, values.c_str(),
                                    R"({"type": 0, "training": false, "iteration_begin": 0, "iteration_end": 0, "strict_shape": false, "missing": NaN, "cache_id": 0})",
                                    nullptr, &shape, &ndim, &out));
      std::vector<float> pc(cands[k]->points.size(), 0.f);
      for (std::size_t r = 0; r < s.rows(); ++r) pc[s.candidate[r]] = std::max(pc[s.candidate[r]], out[r]);
      inplace_p[k] = std::move(pc);
      XGBoosterFree(b);
    }
    return now() - t0;
  };
  // Rounds as bench_predict: at 1 then 2 threads, ours, the two references, ours again
  // (averaged around the references); medians over 3 rounds of ratios of neighbouring runs.
  std::vector<double> sp_ours[3], sp_dm[3], sp_in[3], r_dm[3], r_in[3];
  for (int round = 0; round < 3; ++round)
    for (int threads : {1, 2}) {
      double a = ours(threads), d = ref(threads), i = inplace(threads), b = ours(threads);
      double o = (a + b) / 2;
      sp_ours[threads].push_back(total / o);
      sp_dm[threads].push_back(total / d);
      sp_in[threads].push_back(total / i);
      r_dm[threads].push_back(d / o);
      r_in[threads].push_back(i / o);
    }
  double worst_dm = 0, worst_in = 0;
  for (std::size_t k = 0; k < samples.size(); ++k)
    for (std::size_t c = 0; c < ours_p[k].size(); ++c) {
      worst_dm = std::max(worst_dm, std::fabs(double(ours_p[k][c]) - ref_p[k][c]));
      worst_in = std::max(worst_in, std::fabs(double(ours_p[k][c]) - inplace_p[k][c]));
    }
  auto range = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.2f..%.2f", v.front(), v.back());
    return std::string(buf);
  };
  std::printf("samples/s (medians of 3 rounds; ratio = speed of gbt.predict / speed of the reference, rounds' range)\n");
  std::printf("%-8s %12s %12s %12s %22s %22s\n", "threads", "gbt.predict", "dmatrix", "inplace", "ours/dmatrix", "ours/inplace");
  for (int threads : {1, 2})
    std::printf("%-8d %12.0f %12.0f %12.0f %8.2fx (%s) %8.2fx (%s)\n", threads, median(sp_ours[threads]), median(sp_dm[threads]),
                median(sp_in[threads]), median(r_dm[threads]), range(r_dm[threads]).c_str(), median(r_in[threads]),
                range(r_in[threads]).c_str());
  std::printf("second thread: gbt.predict %.2fx, dmatrix %.2fx, inplace %.2fx\n", median(sp_ours[2]) / median(sp_ours[1]),
              median(sp_dm[2]) / median(sp_dm[1]), median(sp_in[2]) / median(sp_in[1]));
  std::printf("max |gbt.predict - reference| over the candidates' probabilities: dmatrix %g, inplace %g\n", worst_dm, worst_in);
  return 0;
}
