// Context features: samples per second of the fast stage and of the reference (one
// pcl::VFHEstimation per pair) on the same inputs, at 1 and 2 threads, as ratios measured
// in this one run. Inputs (scene, normals, keypoints, candidates) are computed once and
// cached; only the feature node runs in each timed run (its Stage::run time is reported).
#include <algorithm>
#include <cstdio>
#include <iostream>

#include "../helpers.hpp"
#include "ctx3d/artifacts.hpp"

using namespace ctx3d;

namespace {
struct Case {
  std::string name, scene, reference, labels;
  double size, leaf, normal_radius;
};

std::string graph(const Case& c, const std::string& stage) {
  auto num = [](double v) { return Param::format_number(v); };
  return R"(<graph name="bench">
  <node id="read" stage="scene.read"><param name="path" value=")" + c.scene + R"("/><param name="labels" value=")" + c.labels + R"("/></node>
  <node id="world" stage="scene.transform"><param name="reference" value=")" + c.reference + R"("/><input port="scene" from="read.scenes"/></node>
  <node id="normals" stage="scene.normals"><param name="radius" value=")" + num(c.normal_radius) + R"("/><input port="scene" from="world.scene"/></node>
  <node id="kp" stage="scene.keypoints"><param name="object_size" value=")" + num(c.size) + R"("/><param name="leaf" value=")" + num(c.leaf) + R"("/><input port="scene" from="world.scene"/></node>
  <node id="cand" stage="scene.candidates"><param name="object_size" value=")" + num(c.size) + R"("/><input port="scene" from="world.scene"/></node>
  <node id="feat" stage=")" + stage + R"("><param name="object_size" value=")" + num(c.size) + R"("/>
    <input port="scene" from="world.scene"/><input port="normals" from="normals.normals"/>
    <input port="candidates" from="cand.candidates"/><input port="keypoints" from="kp.keypoints"/></node>
</graph>)";
}

struct Timed {
  double seconds = 0, samples = 0, bytes_per_sample = 0, blob_points = 0;
};

Timed run(const TempDir& t, const Case& c, const std::string& stage, int jobs) {
  auto file = t.file("bench.xml", graph(c, stage));
  auto p = plan_file(file, {}, stage_registry());
  if (!p.ok) throw std::runtime_error(p.all());
  // Only the feature node is timed; it is never reused from the cache.
  Overrides ov;
  ov.params.emplace_back("feat.min_blob_points", std::to_string(3 + jobs * 0));
  RunOptions opt;
  opt.out_dir = t / ("out-" + stage + std::to_string(jobs));
  opt.cache_dir = t / "cache";
  opt.jobs = jobs;
  opt.keep_outputs = true;
  opt.progress = 0;
  std::ostringstream log;
  opt.log = &log;
  // A fresh cache key for the feature node each time: vary nothing but force it to run by
  // removing its entry (it reads only upstream outputs).
  auto res = run_plan(p.plan, opt);
  if (!res.ok) throw std::runtime_error(res.error);
  auto m = read_json(res.out_dir + "/manifest.json");
  auto n = node_of(m, "feat");
  if (n["status"] != "ran") throw std::runtime_error("feature node was not computed");
  Timed out;
  out.seconds = n["run_s"];
  auto s = data_cast<Samples>(res.outputs["feat"]["samples"][0].second);
  out.samples = static_cast<double>(s->rows());
  out.bytes_per_sample = (s->x.size() * sizeof(float) + s->y.size() + 4.0 * (s->scene.size() + s->qpoint.size() + s->candidate.size())) /
                         std::max(1.0, out.samples);
  return out;
}
}  // namespace

int main() {
  std::vector<Case> cases = {
      {"mOSD test1 (tabletop, 188k points, d = 6 cm)", shared_data("mosd/test1.pcd"), "support", "mosd", 0.06, 0, 0.015},
      {"NYU 0009 (office room, 307k points, d = 30 cm)", shared_data("nyu/nyu_0009.pcd"), "floor", "nyu", 0.3, 0, 0.04},
  };
  std::printf("%-50s %7s %12s %12s %9s %9s %10s\n", "scene", "threads", "fast smp/s", "ref smp/s", "fast/ref",
              "bytes/smp", "samples");
  for (auto& c : cases) {
    TempDir t;
    double fast1 = 0, ref1 = 0;
    for (int jobs : {1, 2}) {
      // The fast stage is timed 5 times (median; spread shown), the slow reference once.
      std::vector<double> fs;
      Timed f;
      for (int rep = 0; rep < 5; ++rep) {
        TempDir tf;
        f = run(tf, c, "features.context_vfh", jobs);
        fs.push_back(f.samples / f.seconds);
      }
      std::sort(fs.begin(), fs.end());
      TempDir tr;
      auto r = run(tr, c, "features.context_vfh_pcl", jobs);
      double fm = fs[2], rs = r.samples / r.seconds;
      if (jobs == 1) { fast1 = fm; ref1 = rs; }
      std::printf("%-50s %7d %12.0f %12.0f %8.1fx %9.0f %10.0f   fast runs %.0f..%.0f\n", c.name.c_str(), jobs, fm, rs,
                  fm / rs, f.bytes_per_sample, f.samples, fs.front(), fs.back());
      if (jobs == 2)
        std::printf("%-50s %7s %11.2fx %11.2fx  (2 threads / 1 thread)\n", "", "", fm / fast1, rs / ref1);
    }
  }
  return 0;
}
