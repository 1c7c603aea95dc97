// The fast context-feature stage against the reference (one pcl::VFHEstimation per pair):
// the same samples, the same labels, every bin within 1e-4, on real scans.
#include <algorithm>
#include <cmath>

#include <catch2/catch.hpp>
#include <pcl/features/fpfh.h>
#include <pcl/search/kdtree.h>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"

using namespace ctx3d;

namespace {
std::string features_graph(const std::string& scene, const std::string& reference, double size,
                           const std::string& extra = "") {
  auto s = std::to_string(size);
  return R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + scene + R"("/><param name="labels" value="mosd"/></node>
  <node id="world" stage="scene.transform"><param name="reference" value="support"/><input port="scene" from="read.scenes"/></node>
  <node id="normals" stage="scene.normals"><param name="radius" value="0.015"/><input port="scene" from="world.scene"/></node>
  <node id="kp" stage="scene.keypoints"><param name="object_size" value=")" + s + R"("/><input port="scene" from="world.scene"/></node>
  <node id="cand" stage="scene.candidates"><param name="object_size" value=")" + s + R"("/><param name="object_class" value="object"/>
    <input port="scene" from="world.scene"/></node>
  <node id="fast" stage="features.context_vfh"><param name="object_size" value=")" + s + R"("/>)" + extra + R"(
    <input port="scene" from="world.scene"/><input port="normals" from="normals.normals"/>
    <input port="candidates" from="cand.candidates"/><input port="keypoints" from="kp.keypoints"/></node>
  <node id="ref" stage=")" + reference + R"("><param name="object_size" value=")" + s + R"("/>)" + extra + R"(
    <input port="scene" from="world.scene"/><input port="normals" from="normals.normals"/>
    <input port="candidates" from="cand.candidates"/><input port="keypoints" from="kp.keypoints"/></node>
</graph>)";
}

struct Agreement {
  std::size_t rows = 0, values = 0, exact = 0, over_tolerance = 0, positives = 0;
  double max_diff = 0;
};

Agreement compare(const Samples& a, const Samples& b) {
  Agreement r;
  REQUIRE(a.dim == b.dim);
  REQUIRE(a.rows() == b.rows());
  REQUIRE(a.y == b.y);
  REQUIRE(a.qpoint == b.qpoint);
  REQUIRE(a.candidate == b.candidate);
  r.rows = a.rows();
  std::size_t nonfinite = 0;
  for (std::size_t k = 0; k < a.x.size(); ++k) {
    nonfinite += !std::isfinite(a.x[k]);
    double d = std::fabs(static_cast<double>(a.x[k]) - b.x[k]);
    r.max_diff = std::max(r.max_diff, d);
    r.exact += d == 0;
    r.over_tolerance += d > 1e-4;
  }
  CHECK(nonfinite == 0);
  r.values = a.x.size();
  for (auto y : a.y) r.positives += y > 0;
  return r;
}
}  // namespace

TEST_CASE("context_vfh equals pcl::VFHEstimation bin for bin on real scans", "[features][data]") {
  for (std::string scene : {"mosd/test1.pcd", "mosd/learn33.pcd"}) {
    TempDir t;
    auto g = run_graph(t, features_graph(shared_data(scene), "features.context_vfh_pcl", 0.06));
    INFO(scene << ": " << g.res.error << g.log);
    REQUIRE(g.res.ok);
    auto fast = g.get<Samples>("fast", "samples");
    auto ref = g.get<Samples>("ref", "samples");
    REQUIRE(fast);
    REQUIRE(ref);
    auto a = compare(*fast, *ref);
    INFO(scene << ": " << a.rows << " samples, " << a.exact << " of " << a.values << " values identical, max |diff| "
               << a.max_diff);
    WARN(scene << ": " << a.rows << " samples; " << a.exact << " of " << a.values << " values bit-identical; max |diff| " << a.max_diff);
    CHECK(a.rows > 1000);
    CHECK(a.positives > 0);
    // Bit for bit, as docs/benchmarks.md says: every value equals PCL's exactly.
    CHECK(a.exact == a.values);
    CHECK(a.over_tolerance == 0);
    CHECK(fast->dim == 310);
    REQUIRE(fast->blocks.size() == 4);
    CHECK(fast->blocks[2].name == "vfh_shape");
    CHECK(fast->blocks[3].offset == 182);
    // Every viewpoint histogram sums to 100 (PCL normalises bins to percentages).
    for (std::size_t r = 0; r < fast->rows(); r += 101) {
      double s = 0;
      for (int k = 0; k < 128; ++k) s += fast->row(r)[182 + k];
      CHECK(s == Approx(100).epsilon(1e-4));
    }
  }
}

TEST_CASE("context_vfh: the AVX2 shape bins equal the baseline code's, bit for bit", "[features][data]") {
  for (std::string scene : {"mosd/test1.pcd", "mosd/learn33.pcd"}) {
    TempDir t;
    Overrides ov;
    ov.params.emplace_back("ref.simd", "false");
    auto g = run_graph(t, features_graph(shared_data(scene), "features.context_vfh", 0.06), ov);
    INFO(scene << ": " << g.res.error << g.log);
    REQUIRE(g.res.ok);
    auto simd = g.get<Samples>("fast", "samples");
    auto base = g.get<Samples>("ref", "samples");
    auto a = compare(*simd, *base);
    CHECK(a.exact == a.values);
    // The points the vector code hands back near a bin edge of f0 were binned by atan2f.
    auto m = read_json(g.res.out_dir + "/manifest.json");
    auto fast_metrics = node_of(m, "fast")["metrics"].begin().value();
    CHECK(fast_metrics["shape_points_binned_by_atan2f"].get<double>() > 0);
  }
}

TEST_CASE("context_vfh: blocks can be switched off, and the offset block added", "[features][data]") {
  TempDir t;
  auto g = run_graph(t, features_graph(shared_data("mosd/test2.pcd"), "features.context_vfh_pcl", 0.08,
                                       R"(<param name="blocks" value="height,vfh_viewpoint,offset"/>)"));
  INFO(g.res.error);
  REQUIRE(g.res.ok);
  auto fast = g.get<Samples>("fast", "samples");
  auto ref = g.get<Samples>("ref", "samples");
  CHECK(fast->dim == 1 + 128 + 3);
  CHECK(fast->blocks[2].name == "offset");
  auto a = compare(*fast, *ref);
  CHECK(a.over_tolerance == 0);
  // The offset is OPoint minus blob centroid: never zero, and within S + B of the blob.
  for (std::size_t r = 0; r < fast->rows(); r += 37) {
    auto* o = fast->row(r) + 129;
    double d = std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
    CHECK(d > 0);
    CHECK(d < 0.08 * (1.5 + 0.75) + 1e-6);
  }
}

TEST_CASE("context_vfh: small blobs, missing normals and a class absent from the scene never give NaN", "[features][bad-input]") {
  TempDir t;
  // A sparse cloud: most blobs have fewer than 3 points; every third normal cannot be estimated.
  std::string pcd = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 400\nHEIGHT 1\n"
                    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 400\nDATA ascii\n";
  for (int k = 0; k < 400; ++k) {
    double x = (k % 20) * 0.01, y = (k / 20) * 0.01, z = (k % 7 == 0) ? 0.3 + k * 0.003 : 0.0;
    pcd += std::to_string(x) + " " + std::to_string(y) + " " + std::to_string(z) + "\n";
  }
  auto file = t.file("sparse.pcd", pcd);
  auto g = run_graph(t, R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + file + R"("/></node>
  <node id="normals" stage="scene.normals"><param name="radius" value="0.012"/><param name="max_invalid_fraction" value="1"/>
    <input port="scene" from="read.scenes"/></node>
  <node id="kp" stage="scene.keypoints"><param name="object_size" value="0.05"/><input port="scene" from="read.scenes"/></node>
  <node id="cand" stage="scene.candidates"><param name="object_size" value="0.05"/><param name="object_class" value="mug"/>
    <input port="scene" from="read.scenes"/></node>
  <node id="fast" stage="features.context_vfh"><param name="object_size" value="0.05"/>
    <input port="scene" from="read.scenes"/><input port="normals" from="normals.normals"/>
    <input port="candidates" from="cand.candidates"/><input port="keypoints" from="kp.keypoints"/></node>
</graph>)");
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto s = g.get<Samples>("fast", "samples");
  CHECK(std::all_of(s->x.begin(), s->x.end(), [](float v) { return std::isfinite(v); }));
  for (auto y : s->y) CHECK(y == -1);  // no mug in the scene: all negative, with a warning
  CHECK(g.log.find("has no points of class 'mug'") != std::string::npos);
  auto m = read_json(t / "out/manifest.json");
  auto metrics = node_of(m, "fast")["metrics"]["sparse"];
  CHECK(metrics["blobs_too_small"].get<double>() > 0);
  CHECK(metrics["blob_points_without_normal"].get<double>() > 0);
}

TEST_CASE("context_vfh: the fpfh block is the mean of pcl::FPFHEstimation's signatures over the blob, in both stages",
          "[features][data]") {
  const double size = 0.08, blob_r = 0.75 * size, fpfh_r = 0.25 * size;
  std::vector<float> first;
  for (int jobs : {2, 1}) {
    TempDir t;
    auto g = run_graph(t, features_graph(shared_data("mosd/test2.pcd"), "features.context_vfh_pcl", size,
                                         R"(<param name="blocks" value="height,vfh_shape,fpfh"/>)"),
                       {}, jobs);
    INFO(g.res.error);
    REQUIRE(g.res.ok);
    auto fast = g.get<Samples>("fast", "samples");
    auto ref = g.get<Samples>("ref", "samples");
    REQUIRE(fast->dim == 1 + 180 + 33);
    CHECK(fast->blocks.back().name == "fpfh");
    CHECK(fast->blocks.back().offset == 181);
    auto a = compare(*fast, *ref);
    CHECK(a.exact == a.values);
    if (first.empty()) {
      first.assign(fast->x.begin(), fast->x.end());
    } else {
      CHECK(std::equal(first.begin(), first.end(), fast->x.begin(), fast->x.end()));  // one thread or two: the same bits
      continue;
    }
    // The oracle: PCL's own (single-threaded) FPFH of each point of a few blobs, averaged.
    auto scene = g.get<Scene>("world", "scene");
    auto normals = g.get<Normals>("normals", "normals");
    auto kp = g.get<Keypoints>("kp", "keypoints");
    const auto& cloud = *scene->cloud;
    const auto& n = *normals->normals;
    pcl::PointCloud<pcl::PointXYZ>::Ptr pts(new pcl::PointCloud<pcl::PointXYZ>);
    pcl::PointCloud<pcl::Normal>::Ptr nor(new pcl::PointCloud<pcl::Normal>);
    std::vector<int> sub(cloud.size(), -1);
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (std::isfinite(n[i].normal_x) && std::isfinite(n[i].normal_y) && std::isfinite(n[i].normal_z)) {
        sub[i] = static_cast<int>(pts->size());
        pts->push_back(pcl::PointXYZ(cloud[i].x, cloud[i].y, cloud[i].z));
        nor->push_back(n[i]);
      }
    pcl::search::KdTree<pcl::PointXYZRGBL> tree(false);
    tree.setInputCloud(scene->cloud);
    std::size_t checked = 0;
    for (std::size_t r = 0; r < fast->rows() && checked < 6; r += fast->rows() / 6 + 1, ++checked) {
      const auto k = fast->qpoint[r];
      std::vector<int> idx;
      std::vector<float> d2;
      tree.radiusSearch(cloud[kp->index[k]], blob_r, idx, d2);
      pcl::IndicesPtr blob(new pcl::Indices);
      for (int i : idx)
        if (sub[i] >= 0) blob->push_back(sub[i]);
      REQUIRE(blob->size() >= 3);
      pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> est;
      est.setInputCloud(pts);
      est.setInputNormals(nor);
      est.setIndices(blob);
      est.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>(false)));
      est.setRadiusSearch(fpfh_r);
      pcl::PointCloud<pcl::FPFHSignature33> sig;
      est.compute(sig);
      double mean[33] = {};
      std::size_t used = 0;
      for (auto& s : sig) {
        bool finite = true;
        for (float v : s.histogram) finite = finite && std::isfinite(v);
        if (!finite) continue;
        for (int b = 0; b < 33; ++b) mean[b] += s.histogram[b];
        ++used;
      }
      REQUIRE(used > 0);
      double total = 0;
      for (int b = 0; b < 33; ++b) {
        CHECK(fast->row(r)[181 + b] == Approx(mean[b] / used).margin(1e-3));
        total += fast->row(r)[181 + b];
      }
      CHECK(total == Approx(300).margin(0.5));  // three sub-histograms of 100 each
    }
    CHECK(checked == 6);
  }
}
