// Prediction: the batched predictor (decision values from the model, one matrix product
// per block of samples for RBF) against LIBSVM's svm_predict_probability loop, on the same
// model and the same real samples (graphs/evaluate_context.xml on the mOSD scans), at 1
// and 2 threads, as ratios in this run. Upstream nodes come from a cache; only svm.predict
// is timed (the node's wall time: its items run in parallel). Also reports the training time of that model.
#include <algorithm>
#include <chrono>
#include <cstdio>

#include "../helpers.hpp"

using namespace ctx3d;

int main(int argc, char** argv) {
  std::string cache = argc > 1 ? argv[1] : (std::filesystem::temp_directory_path() / "ctx3d-bench-predict-cache").string();
  // graphs/evaluate_context.xml up to svm.predict (same node ids, so the same cache
  // entries), without the evaluation and pictures downstream of it.
  std::string src = CTX3D_SOURCE_DIR;
  TempDir gdir;
  std::string graph = gdir.file("bench_predict.xml", R"(<graph name="bench_predict" seed="1">
  <var name="data" value=")" + src + R"(/../shared/data"/>
  <var name="labels" value="mosd"/>
  <var name="reference" value="support"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.1"/>
  <var name="normal_radius" value="0.015"/>
  <var name="max_train_samples" value="6000"/>
  <var name="train_negative_share" value="1"/>
  <node id="train_read" stage="scene.read"><param name="path" value="${data}/mosd"/><param name="glob" value="learn*.pcd"/>
    <param name="labels" value="${labels}"/></node>
  <node id="test_read" stage="scene.read"><param name="path" value="${data}/mosd"/><param name="glob" value="test*.pcd"/>
    <param name="labels" value="${labels}"/></node>
  <include file=")" + src + R"(/graphs/parts/train_core.xml"><var name="train_source" value="train_read.scenes"/></include>
  <include file=")" + src + R"(/graphs/parts/preprocess.xml" prefix="test_"><var name="source" value="test_read.scenes"/></include>
  <node id="predict" stage="svm.predict">
    <input port="model" from="train.model"/>
    <input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/>
  </node>
</graph>
)");
  std::printf("graph %s, cache %s\n", graph.c_str(), cache.c_str());
  auto run = [&](const std::string& method, int jobs, const std::string& train_samples) {
    Overrides ov;
    ov.vars["max_train_samples"] = train_samples;
    ov.params.emplace_back("predict.method", method);
    // A fresh cache key for predict in every timed run, also across runs of this bench on
    // the same cache (else a later run would time a cache hit).
    static int counter = 0;
    static const auto nonce = std::to_string(std::chrono::system_clock::now().time_since_epoch().count());
    ov.params.emplace_back("predict.object_class", "bench" + nonce + "_" + std::to_string(counter++));
    auto p = plan_file(graph, ov, stage_registry());
    if (!p.ok) throw std::runtime_error(p.all());
    TempDir t;
    RunOptions opt;
    opt.out_dir = t / "out";
    opt.cache_dir = cache;
    opt.jobs = jobs;
    opt.progress = 0;
    std::ostringstream log;
    opt.log = &log;
    auto res = run_plan(p.plan, opt);
    if (!res.ok) throw std::runtime_error(res.error);
    return read_json(res.out_dir + "/manifest.json");
  };
  // Training-set sizes from the command line (default: the thesis-sized 7500).
  std::vector<std::string> sizes;
  for (int a = 2; a < argc; ++a) sizes.push_back(argv[a]);
  if (sizes.empty()) sizes = {"7500"};
  for (const auto& n : sizes) {
    // Warm the cache (features, model), then time predict only.
    auto warm = run("fast", 2, n);
    auto train = node_of(warm, "train");
    double total = 0;
    auto pm = node_of(warm, "predict")["metrics"];
    for (auto& kv : pm.items())
      if (kv.value().contains("samples")) total += kv.value()["samples"].get<double>();
    if (total == 0) throw std::runtime_error("no prediction samples: " + pm.dump());
    std::printf("\ntraining set %s samples x 310 features: %s support vectors, train %.1f s, peak RSS %.0f MiB\n", n.c_str(),
                train["metrics"]["_"]["support_vectors"].dump().c_str(), train["metrics"]["_"]["train_s"].get<double>(),
                train["peak_rss_mb"].get<double>());
    std::printf("%-8s %12s %12s %9s   (%0.f test samples; medians of 3 rounds)\n", "threads", "fast smp/s", "libsvm smp/s",
                "ratio", total);
    // This VM's speed drifts from minute to minute (other tenants), so every figure is a
    // ratio of runs made next to each other: in each of 3 rounds, for 1 then 2 threads,
    // fast, LIBSVM, fast again (the two fast runs averaged around the LIBSVM one). The
    // reported ratios are the medians over the rounds.
    auto speed = [&](const std::string& method, int jobs) {
      return total / node_of(run(method, jobs, n), "predict")["wall_s"].get<double>();
    };
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    std::vector<double> fast[3], lib[3], ratio[3], gain_fast, gain_lib;
    for (int round = 0; round < 3; ++round) {
      for (int jobs : {1, 2}) {
        double a = speed("fast", jobs), l = speed("libsvm", jobs), b = speed("fast", jobs);
        fast[jobs].push_back((a + b) / 2);
        lib[jobs].push_back(l);
        ratio[jobs].push_back((a + b) / 2 / l);
      }
      gain_fast.push_back(fast[2].back() / fast[1].back());
      gain_lib.push_back(lib[2].back() / lib[1].back());
    }
    for (int jobs : {1, 2}) {
      auto r = ratio[jobs];
      std::sort(r.begin(), r.end());
      std::printf("%-8d %12.0f %12.0f %8.1fx   (rounds %.1f..%.1f)\n", jobs, median(fast[jobs]), median(lib[jobs]),
                  median(ratio[jobs]), r.front(), r.back());
    }
    auto g = gain_fast;
    std::sort(g.begin(), g.end());
    std::printf("%-8s %11.2fx %11.2fx  (2 threads / 1 thread; fast rounds %.2f..%.2f)\n", "", median(gain_fast),
                median(gain_lib), g.front(), g.back());
  }
  return 0;
}
