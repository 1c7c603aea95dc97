// Scene stages on the real scans in ../shared/data, each compared with direct PCL calls,
// and the bad inputs each must refuse with a clear message.
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <set>

#include <catch2/catch.hpp>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"
#include "stage_context.hpp"

using namespace ctx3d;

namespace {
std::string read_graph(const std::string& path, const std::string& extra = "") {
  return "<graph>\n  <node id=\"read\" stage=\"scene.read\"><param name=\"path\" value=\"" + path + "\"/>" + extra +
         "</node>\n</graph>\n";
}
double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}
}  // namespace

TEST_CASE("reader: mOSD scene with its label scheme", "[stages][data]") {
  TempDir t;
  auto g = run_graph(t, read_graph(shared_data("mosd/learn0.pcd"), "<param name=\"labels\" value=\"mosd\"/>"));
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("read", "scenes");
  REQUIRE(s);
  CHECK(s->id == "learn0");
  CHECK(s->cloud->size() == 182292);                      // points_valid in mosd/manifest.csv
  CHECK(s->info.at("nan_dropped") == std::to_string(307200 - 182292));
  std::size_t table = 0, objects = 0;
  for (auto& p : *s->cloud) {
    if (p.label >= 1 && p.label <= 9) ++table;
    if (p.label >= 20) ++objects;
  }
  CHECK(table == 153323);                                 // n_table_points
  CHECK(objects > 0);
  CHECK(s->labels_of("table").size() >= 1);
  CHECK(s->labels_of("object").size() >= 2);              // 2 objects in learn0
  CHECK((s->cloud->at(0).rgba & 0xffffff) != 0x808080);   // colours were read
}

TEST_CASE("reader: NYU frames with sidecar class names and room types, a folder with a glob", "[stages][data]") {
  TempDir t;
  auto g = run_graph(t, read_graph(shared_data("nyu"), "<param name=\"glob\" value=\"nyu_*.pcd\"/>"));
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  REQUIRE(g.count("read", "scenes") == 2);
  auto k = g.get<Scene>("read", "scenes", 0);
  CHECK(k->id == "nyu_0001");
  CHECK(k->room_type == "kitchen");
  CHECK(k->cloud->size() == 307200);
  CHECK(k->cloud->height == 480);  // organisation kept: nothing was dropped
  CHECK(k->labels_of("floor") == std::vector<uint32_t>{2});
  CHECK(k->classes.at(12) == "counter");
  CHECK(g.get<Scene>("read", "scenes", 1)->room_type == "office");
}

TEST_CASE("reader: xyz-only and rgb clouds, PLY, and a scene list", "[stages][data]") {
  TempDir t;
  auto g = run_graph(t, read_graph(shared_data("pcl/room_scan1.pcd")));
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("read", "scenes");
  CHECK(s->cloud->size() == 112586);
  CHECK(s->classes.empty());
  // A PLY written by PCL reads back to the same points.
  pcl::PointCloud<pcl::PointXYZRGB> small;
  pcl::io::loadPCDFile(shared_data("pcl/table_scene_mug_stereo_textured.pcd"), small);
  pcl::PointCloud<pcl::PointXYZRGB> finite;
  for (auto& p : small)
    if (std::isfinite(p.x) && finite.size() < 5000) finite.push_back(p);
  pcl::io::savePLYFileBinary(t / "mug.ply", finite);
  auto list = t.file("scenes.txt", "# a scene list\n" + t / "mug.ply" + " room=lab id=mug\n" +
                                       shared_data("nyu/nyu_0009.pcd") + "\n");
  auto h = run_graph(t, read_graph(list));
  INFO(h.res.error << h.log);
  REQUIRE(h.res.ok);
  auto mug = h.get<Scene>("read", "scenes", 0);
  CHECK(mug->id == "mug");
  CHECK(mug->room_type == "lab");
  REQUIRE(mug->cloud->size() == finite.size());
  CHECK(mug->cloud->at(10).x == finite[10].x);
  CHECK((mug->cloud->at(10).rgba & 0xffffff) == (finite[10].rgba & 0xffffff));
  CHECK(h.get<Scene>("read", "scenes", 1)->room_type == "office");
}

TEST_CASE("reader: bad files get a clear error naming the scene and the file", "[stages][bad-input]") {
  TempDir t;
  auto fails_with = [&](const std::string& path, const std::string& needle) {
    auto g = run_graph(t, read_graph(path));
    INFO(g.res.error);
    CHECK_FALSE(g.res.ok);
    CHECK(g.res.error.find("node 'read' (stage scene.read)") != std::string::npos);
    CHECK(g.res.error.find(needle) != std::string::npos);
  };
  fails_with(t / "missing.pcd", "does not exist");
  fails_with(t.file("empty.pcd", ""), "scene 'empty'");
  fails_with(t / "empty.pcd", "is empty");
  auto bytes = read_text_file(shared_data("mosd/learn0.pcd"));
  fails_with(t.file("truncated.pcd", bytes.substr(0, bytes.size() / 3)), "scene 'truncated'");
  fails_with(t / "truncated.pcd", "is truncated");
  fails_with(t.file("garbage.pcd", "this is not a point cloud\n\x01\x02\x03"), "scene 'garbage'");
  fails_with(t.file("nan.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\n"
                               "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\nnan nan nan\nnan 0 0\n0 nan 1\n"),
             "all 3 points are NaN");
  fails_with(t.file("nopoints.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nHEIGHT 1\n"
                                    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n"),
             "scene 'nopoints'");
  fails_with(t.file("d.pcd", "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 8\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 1\nHEIGHT 1\n"
                             "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n0 0 1 3\n"),
             "unsupported type of the label field");
  fails_with(t.file("list.txt", t / "missing.pcd" + " colour=red\n"), "unknown key 'colour'");
}

TEST_CASE("reader: NaN points are dropped and counted", "[stages][bad-input]") {
  TempDir t;
  std::string pcd = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 200\nHEIGHT 1\n"
                    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 200\nDATA ascii\n";
  for (int k = 0; k < 200; ++k) pcd += (k % 4 == 0 ? std::string("nan nan nan") : std::to_string(k * 0.01) + " 0 1") + "\n";
  auto g = run_graph(t, read_graph(t.file("some_nan.pcd", pcd)));
  INFO(g.res.error);
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("read", "scenes");
  CHECK(s->cloud->size() == 150);
  CHECK(s->info.at("nan_dropped") == "50");
  for (auto& p : *s->cloud) CHECK(std::isfinite(p.x));
}

TEST_CASE("transform: NYU floor at z = 0 and walls vertical after estimating the pose", "[stages][data][slow]") {
  TempDir t;
  auto g = run_graph(t, R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + shared_data("nyu") + R"("/></node>
  <node id="world" stage="scene.transform"><input port="scene" from="read.scenes"/></node>
</graph>)");
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  for (std::size_t i = 0; i < 2; ++i) {
    auto s = g.get<Scene>("world", "scene", i);
    INFO(s->id << ": " << s->info.at("pose_source"));
    CHECK(s->world_frame);
    std::vector<double> floor_z;
    pcl::PointCloud<pcl::PointXYZ>::Ptr wall(new pcl::PointCloud<pcl::PointXYZ>);
    for (auto& p : *s->cloud) {
      if (p.label == 2) floor_z.push_back(std::fabs(p.z));
      if (p.label == 1) wall->push_back({p.x, p.y, p.z});
    }
    std::vector<double> signed_z;
    for (auto& p : *s->cloud)
      if (p.label == 2) signed_z.push_back(p.z);
    std::sort(signed_z.begin(), signed_z.end());
    INFO("floor z percentiles 10/50/90: " << signed_z[signed_z.size() / 10] << " " << signed_z[signed_z.size() / 2] << " "
                                          << signed_z[signed_z.size() * 9 / 10] << " of " << signed_z.size());
    CHECK(median(floor_z) < 0.02);
    // The largest wall plane, fitted directly with PCL, is vertical within 3 degrees.
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setModelType(pcl::SACMODEL_PLANE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setDistanceThreshold(0.02);
    seg.setOptimizeCoefficients(true);
    seg.setInputCloud(wall);
    pcl::PointIndices inl;
    pcl::ModelCoefficients c;
    seg.segment(inl, c);
    REQUIRE(c.values.size() == 4);
    double nz = std::fabs(c.values[2]) / std::sqrt(c.values[0] * c.values[0] + c.values[1] * c.values[1] + c.values[2] * c.values[2]);
    CHECK(std::asin(nz) * 180 / M_PI < 3.0);
    // The camera is held at head height (shared/data/README.md: about 1.2 m).
    CHECK(s->sensor_origin[2] > 1.0);
    CHECK(s->sensor_origin[2] < 1.4);
  }
}

TEST_CASE("transform: tabletop scans use the support plane", "[stages][data]") {
  TempDir t;
  auto g = run_graph(t, R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + shared_data("mosd/test3.pcd") + R"("/><param name="labels" value="mosd"/></node>
  <node id="world" stage="scene.transform"><param name="reference" value="support"/><input port="scene" from="read.scenes"/></node>
</graph>)");
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("world", "scene");
  std::vector<double> table_z, object_z;
  for (auto& p : *s->cloud) {
    if (p.label >= 1 && p.label <= 9) table_z.push_back(std::fabs(p.z));
    if (p.label >= 20) object_z.push_back(p.z);
  }
  CHECK(median(table_z) < 0.01);
  CHECK(median(object_z) > 0.02);  // objects stand on the table, above it
}

TEST_CASE("transform: pose files, and pose files of the wrong shape", "[stages][bad-input]") {
  TempDir t;
  std::string pcd = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
                    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 0 0\n0 1 0\n";
  auto cloud = t.file("two.pcd", pcd);
  auto graph = [&](const std::string& pose) {
    return R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + cloud + R"("/><param name="min_points" value="1"/></node>
  <node id="world" stage="scene.transform"><param name="pose" value="file"/><param name="pose_file" value=")" + pose +
           R"("/><input port="scene" from="read.scenes"/></node>
</graph>)";
  };
  // A rotation of 90 degrees about z and a shift of 2 m up.
  auto g = run_graph(t, graph(t.file("p16.txt", "0 -1 0 0\n1 0 0 0\n0 0 1 2\n0 0 0 1\n")));
  INFO(g.res.error);
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("world", "scene");
  CHECK(s->cloud->at(0).x == Approx(0).margin(1e-6));
  CHECK(s->cloud->at(0).y == Approx(1));
  CHECK(s->cloud->at(0).z == Approx(2));
  CHECK(s->sensor_origin[2] == Approx(2));
  auto q = run_graph(t, graph(t.file("p7.txt", "0 0 2  0.70710678 0 0 0.70710678\n")));  // same pose as quaternion
  REQUIRE(q.res.ok);
  CHECK(q.get<Scene>("world", "scene")->cloud->at(0).y == Approx(1));
  auto bad = run_graph(t, graph(t.file("p5.txt", "1 2 3 4 5\n")));
  CHECK_FALSE(bad.res.ok);
  CHECK(bad.res.error.find("holds 5 numbers; expected 16") != std::string::npos);
  CHECK(bad.res.error.find("failed on scene 'two'") != std::string::npos);
}

TEST_CASE("normals, keypoints and candidates agree with direct PCL calls on a real scan", "[stages][data]") {
  TempDir t;
  auto g = run_graph(t, R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + shared_data("mosd/learn5.pcd") + R"("/><param name="labels" value="mosd"/></node>
  <node id="world" stage="scene.transform"><param name="reference" value="support"/><input port="scene" from="read.scenes"/></node>
  <node id="normals" stage="scene.normals"><param name="radius" value="0.02"/><input port="scene" from="world.scene"/></node>
  <node id="kp" stage="scene.keypoints"><param name="object_size" value="0.1"/><input port="scene" from="world.scene"/></node>
  <node id="cand" stage="scene.candidates"><param name="object_size" value="0.1"/><param name="object_class" value="object"/>
    <input port="scene" from="world.scene"/></node>
</graph>)");
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("world", "scene");
  auto n = g.get<Normals>("normals", "normals");
  REQUIRE(n->normals->size() == s->cloud->size());
  // Normals: the same as PCL's NormalEstimationOMP called directly with the same settings.
  pcl::NormalEstimationOMP<pcl::PointXYZRGBL, pcl::Normal> ne(1);
  ne.setInputCloud(s->cloud);
  ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZRGBL>::Ptr(new pcl::search::KdTree<pcl::PointXYZRGBL>));
  ne.setRadiusSearch(0.02);
  ne.setViewPoint(s->sensor_origin[0], s->sensor_origin[1], s->sensor_origin[2]);
  pcl::PointCloud<pcl::Normal> direct;
  ne.compute(direct);
  std::size_t invalid = 0, differ = 0;
  for (std::size_t i = 0; i < direct.size(); ++i) {
    auto& a = direct[i];
    auto& b = (*n->normals)[i];
    if (!std::isfinite(a.normal_x)) {
      ++invalid;
      if (std::isfinite(b.normal_x)) ++differ;
      continue;
    }
    if (std::fabs(a.normal_x - b.normal_x) > 1e-6 || std::fabs(a.normal_z - b.normal_z) > 1e-6) ++differ;
  }
  CHECK(differ == 0);
  CHECK(n->invalid == invalid);
  // Normals face the sensor.
  std::size_t facing = 0, valid = 0;
  for (std::size_t i = 0; i < direct.size(); i += 97) {
    auto& p = (*s->cloud)[i];
    auto& q = (*n->normals)[i];
    if (!std::isfinite(q.normal_x)) continue;
    ++valid;
    facing += (s->sensor_origin[0] - p.x) * q.normal_x + (s->sensor_origin[1] - p.y) * q.normal_y + (s->sensor_origin[2] - p.z) * q.normal_z >= 0;
  }
  CHECK(facing == valid);

  // Keypoints: one real scene point per VoxelGrid cell, nearest the cell's centroid.
  auto kp = g.get<Keypoints>("kp", "keypoints");
  pcl::VoxelGrid<pcl::PointXYZRGBL> vg;
  vg.setInputCloud(s->cloud);
  vg.setLeafSize(0.05f, 0.05f, 0.05f);
  pcl::PointCloud<pcl::PointXYZRGBL> cells;
  vg.filter(cells);
  CHECK(kp->leaf == Approx(0.05));
  CHECK(kp->index.size() <= cells.size());
  CHECK(kp->index.size() >= cells.size() * 95 / 100);
  for (std::size_t k = 0; k < kp->index.size(); ++k) CHECK(kp->points[k][0] == (*s->cloud)[kp->index[k]].x);

  // Candidates: on the lattice, in free space, and positive exactly near object points.
  auto c = g.get<Candidates>("cand", "candidates");
  REQUIRE(c->points.size() > 100);
  REQUIRE(c->label.size() == c->points.size());
  pcl::search::KdTree<pcl::PointXYZRGBL> tree;
  tree.setInputCloud(s->cloud);
  std::size_t positives = 0;
  for (std::size_t k = 0; k < c->points.size(); ++k) {
    auto& q = c->points[k];
    for (int d = 0; d < 3; ++d) CHECK(std::fabs(q[d] / 0.05 - std::round(q[d] / 0.05)) < 1e-3);
    pcl::PointXYZRGBL pq;
    pq.x = q[0]; pq.y = q[1]; pq.z = q[2];
    std::vector<int> idx;
    std::vector<float> d2;
    CHECK(tree.radiusSearch(pq, 0.025, idx, d2) == 0);
    tree.radiusSearch(pq, 0.05, idx, d2);
    bool near_object = std::any_of(idx.begin(), idx.end(), [&](int i) { return (*s->cloud)[i].label >= 20; });
    CHECK((c->label[k] > 0) == near_object);
    positives += c->label[k] > 0;
  }
  CHECK(positives > 0);
}

TEST_CASE("annotate labels the points around each centre, other labels pass through", "[stages]") {
  TempDir t;
  std::string pcd = "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 5\nHEIGHT 1\n"
                    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 5\nDATA ascii\n0 0 0 0\n0.05 0 0 0\n1 1 1 0\n1.02 1 1 0\n3 3 3 7\n";
  auto cloud = t.file("five.pcd", pcd);
  auto centres = t.file("five.centres", "# x y z class radius\n0 0 0 bin 0.1\n1 1 1 mug 0.05\n");
  auto g = run_graph(t, R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + cloud + R"("/><param name="min_points" value="1"/></node>
  <node id="ann" stage="scene.annotate"><param name="centres" value=")" + centres + R"("/><input port="scene" from="read.scenes"/></node>
</graph>)");
  INFO(g.res.error);
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("ann", "scene");
  auto bin = s->labels_of("bin"), mug = s->labels_of("mug");
  REQUIRE(bin.size() == 1);
  REQUIRE(mug.size() == 1);
  CHECK(s->cloud->at(0).label == bin[0]);
  CHECK(s->cloud->at(1).label == bin[0]);
  CHECK(s->cloud->at(2).label == mug[0]);
  CHECK(s->cloud->at(3).label == mug[0]);
  CHECK(s->cloud->at(4).label == 7);  // untouched
  CHECK(bin[0] != 7);
  CHECK(mug[0] != 7);
  auto bad = t.file("bad.centres", "0 0 0 bin\n");
  auto b = run_graph(t, R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + cloud + R"("/><param name="min_points" value="1"/></node>
  <node id="ann" stage="scene.annotate"><param name="centres" value=")" + bad + R"("/><input port="scene" from="read.scenes"/></node>
</graph>)");
  CHECK_FALSE(b.res.ok);
  CHECK(b.res.error.find("bad.centres:1: expected 'x y z class radius'") != std::string::npos);
}

TEST_CASE("writers: heat maps and clouds open in PCL as PCD and PLY", "[stages][data]") {
  TempDir t;
  auto g = run_graph(t, R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + shared_data("mosd/test1.pcd") + R"("/><param name="labels" value="mosd"/></node>
  <node id="cand" stage="scene.candidates"><param name="object_size" value="0.1"/><param name="object_class" value="object"/>
    <input port="scene" from="read.scenes"/></node>
  <node id="heat" stage="write.heatmap"><param name="file" value="heat/{scene}.pcd"/>
    <input port="candidates" from="cand.candidates"/><input port="scene" from="read.scenes"/></node>
  <node id="cloud" stage="write.cloud"><param name="color_by" value="label"/><input port="scene" from="read.scenes"/></node>
</graph>)");
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("read", "scenes");
  auto c = g.get<Candidates>("cand", "candidates");
  pcl::PointCloud<pcl::PointXYZRGB> heat, cloud;
  REQUIRE(pcl::io::loadPCDFile(t / "out/heat/test1.pcd", heat) == 0);
  CHECK(heat.size() == s->cloud->size() + c->points.size());
  REQUIRE(pcl::io::loadPLYFile(t / "out/clouds/test1.ply", cloud) == 0);
  CHECK(cloud.size() == s->cloud->size());
  CHECK(cloud[0].x == s->cloud->at(0).x);
}

namespace {
// scene.candidates as it was before it ran in parallel: one KdTreeFLANN over the scene, a
// nearest-neighbour search per lattice cell, another over the object points per candidate.
// The stage must decide every cell and label exactly as this does.
Candidates kdtree_candidates(const Scene& scene, double step, double clearance, double max_surf, const std::string& cls, double r) {
  const auto& cloud = *scene.cloud;
  float lo[3] = {cloud[0].x, cloud[0].y, cloud[0].z}, hi[3] = {lo[0], lo[1], lo[2]};
  for (const Cloud* c : {scene.cloud.get(), scene.removed.get()})
    for (auto& p : *c) {
      const float v[3] = {p.x, p.y, p.z};
      for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], v[k]); hi[k] = std::max(hi[k], v[k]); }
    }
  long long first[3], count[3];
  for (int k = 0; k < 3; ++k) {
    first[k] = static_cast<long long>(std::ceil(lo[k] / step));
    count[k] = std::max(0ll, static_cast<long long>(std::floor(hi[k] / step)) - first[k] + 1);
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  for (auto& p : cloud) xyz->push_back({p.x, p.y, p.z});
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(xyz);
  Candidates out;
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  for (long long i = 0; i < count[0]; ++i)
    for (long long j = 0; j < count[1]; ++j)
      for (long long k = 0; k < count[2]; ++k) {
        pcl::PointXYZ q(static_cast<float>((first[0] + i) * step), static_cast<float>((first[1] + j) * step),
                        static_cast<float>((first[2] + k) * step));
        if (tree.nearestKSearch(q, 1, idx, d2) < 1) continue;
        double d = std::sqrt(d2[0]);
        if (d < clearance) continue;
        if (max_surf > 0 && d > max_surf) continue;
        out.points.push_back({q.x, q.y, q.z});
      }
  if (cls.empty()) return out;
  auto ids = scene.labels_of(cls);
  pcl::PointCloud<pcl::PointXYZ>::Ptr obj(new pcl::PointCloud<pcl::PointXYZ>);
  for (const Cloud* src : {scene.cloud.get(), scene.removed.get()})
    for (auto& p : *src)
      if (std::find(ids.begin(), ids.end(), p.label) != ids.end()) obj->push_back({p.x, p.y, p.z});
  out.label.assign(out.points.size(), -1);
  if (obj->empty()) return out;
  pcl::KdTreeFLANN<pcl::PointXYZ> otree;
  otree.setInputCloud(obj);
  for (std::size_t k = 0; k < out.points.size(); ++k) {
    pcl::PointXYZ q(out.points[k][0], out.points[k][1], out.points[k][2]);
    if (otree.nearestKSearch(q, 1, idx, d2) > 0 && d2[0] <= r * r) out.label[k] = 1;
  }
  return out;
}

struct CandidatesRun {
  std::shared_ptr<const Candidates> c;
  std::map<std::string, double> metrics;
  std::vector<std::string> warnings;
};

CandidatesRun run_candidates(std::shared_ptr<const Scene> s, int threads, const std::map<std::string, std::string>& params) {
  auto* info = stage_registry().find("scene.candidates");
  REQUIRE(info);
  FakeContext ctx(*info);
  ctx.threads_ = threads;
  for (auto& kv : params) ctx.set(kv.first, kv.second);
  ctx.in["scene"] = s;
  ctx.run();
  return {data_cast<Candidates>(ctx.out.at("candidates")), ctx.metrics, ctx.warnings};
}

// Every field, bit for bit (floats compared as bytes: -0 and 0 differ, as NaNs would).
void check_same(const Candidates& a, const Candidates& b) {
  CHECK(a.scene_id == b.scene_id);
  CHECK(std::memcmp(&a.step, &b.step, sizeof a.step) == 0);
  REQUIRE(a.points.size() == b.points.size());
  CHECK(std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof a.points[0]) == 0);
  CHECK(a.label == b.label);
  std::ostringstream sa, sb;  // and what the cache would store
  a.save(sa);
  b.save(sb);
  CHECK(sa.str() == sb.str());
}

// Walls, floor and a table of a 4 x 3 x 2.5 m room, a box-shaped object of class "bin" on
// the table and a second one scene.remove_objects took out (in `removed`), plus noise.
std::shared_ptr<Scene> synthetic_room(unsigned seed) {
  auto s = std::make_shared<Scene>();
  s->id = "room" + std::to_string(seed);
  s->world_frame = true;
  s->classes = {{1, "floor"}, {2, "wall"}, {3, "table"}, {7, "bin"}};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  std::normal_distribution<float> noise(0, 0.004f);
  auto add = [&](Cloud& c, uint32_t label, float x, float y, float z) {
    pcl::PointXYZRGBL p;
    p.x = x + noise(rng), p.y = y + noise(rng), p.z = z + noise(rng);
    p.label = label;
    c.push_back(p);
  };
  for (int k = 0; k < 60000; ++k) add(*s->cloud, 1, -0.3f + 4 * u(rng), 0.2f + 3 * u(rng), 0);
  for (int k = 0; k < 30000; ++k) add(*s->cloud, 2, -0.3f, 0.2f + 3 * u(rng), 2.5f * u(rng));
  for (int k = 0; k < 30000; ++k) add(*s->cloud, 2, -0.3f + 4 * u(rng), 3.2f, 2.5f * u(rng));
  for (int k = 0; k < 8000; ++k) add(*s->cloud, 3, 1.0f + 1.2f * u(rng), 1.0f + 0.8f * u(rng), 0.74f);
  for (int k = 0; k < 3000; ++k) add(*s->cloud, 7, 1.3f + 0.25f * u(rng), 1.2f + 0.25f * u(rng), 0.74f + 0.3f * u(rng));
  for (int k = 0; k < 3000; ++k) add(*s->removed, 7, 3.0f + 0.3f * u(rng), 2.6f + 0.3f * u(rng), 0.35f * u(rng));
  return s;
}
}  // namespace

namespace {
const float kTurn = 0.5236f;  // 30 degrees

// synthetic_room(seed) turned kTurn about z, its floor cut away in the given rectangles
// (x0, x1, y0, y1 in the room's own frame), as unseen floor is, and its walls in
// `wall_cuts` (at every height, as behind a refrigerator taller than the scan reaches).
std::shared_ptr<Scene> turned_room(unsigned seed, const std::vector<std::array<float, 4>>& holes,
                                   const std::vector<std::array<float, 4>>& wall_cuts = {}) {
  auto s = synthetic_room(seed);
  Cloud seen;
  for (auto& p : *s->cloud) {
    bool cut = false;
    for (auto& h : holes) cut |= p.label == 1 && p.x > h[0] && p.x < h[1] && p.y > h[2] && p.y < h[3];
    for (auto& h : wall_cuts) cut |= p.label == 2 && p.x > h[0] && p.x < h[1] && p.y > h[2] && p.y < h[3];
    if (!cut) seen.push_back(p);
  }
  *s->cloud = seen;
  const float c = std::cos(kTurn), sn = std::sin(kTurn);
  for (Cloud* cl : {s->cloud.get(), s->removed.get()})
    for (auto& p : *cl) {
      float x = p.x, y = p.y;
      p.x = c * x - sn * y, p.y = sn * x + c * y;
    }
  return s;
}
}  // namespace

TEST_CASE("candidates: footprint drops the cells outside a room off the axes, and keeps those under a table", "[stages]") {
  // A 3 x 2 m room turned 30 degrees about z: floor, two walls and a table. Its bounding box
  // holds free cells outside the walls; footprint=true keeps the cells over the room, with
  // the same positions and labels as without it. The floor under the table is cut away
  // (unseen, as under a real desk): the cells there stay, the table top is above them.
  auto s = turned_room(7, {{1.0f, 2.2f, 1.0f, 1.8f}});
  const float c = std::cos(kTurn), sn = std::sin(kTurn);
  std::map<std::string, std::string> params = {{"object_class", "bin"}};
  auto all = run_candidates(s, 2, params);
  params["footprint"] = "true";
  auto kept = run_candidates(s, 2, params);
  auto kept1 = run_candidates(s, 1, params);
  check_same(*kept.c, *kept1.c);
  REQUIRE(kept.c->points.size() > 1000);
  CHECK(kept.c->points.size() < all.c->points.size());
  CHECK(kept.metrics.at("positives") == all.metrics.at("positives"));  // the bins stand in the room
  // A subset, in order, with its labels; a cell is kept exactly when it lies inside the
  // room's floor rectangle, give or take the 3 x 3-column neighbourhood (one step: 0.15 m).
  std::size_t j = 0, inside_dropped = 0, outside_kept = 0;
  const double step = 0.15;
  for (std::size_t k = 0; k < all.c->points.size(); ++k) {
    const auto& q = all.c->points[k];
    double u = c * q[0] + sn * q[1], v = -sn * q[0] + c * q[1];  // back into the room's frame
    bool in_room = u > -0.3 + 1e-3 && u < 3.7 - 1e-3 && v > 0.2 + 1e-3 && v < 3.2 - 1e-3;
    bool far_out = u < -0.3 - 2.2 * step || u > 3.7 + 2.2 * step || v < 0.2 - 2.2 * step || v > 3.2 + 2.2 * step;
    bool is_kept = j < kept.c->points.size() && std::memcmp(&kept.c->points[j], &q, sizeof q) == 0;
    if (is_kept) {
      CHECK(kept.c->label[j] == all.c->label[k]);
      ++j;
    }
    inside_dropped += in_room && q[2] > 0.05 && !is_kept;
    outside_kept += far_out && is_kept;
  }
  CHECK(j == kept.c->points.size());
  CHECK(inside_dropped == 0);
  CHECK(outside_kept == 0);
}

TEST_CASE("candidates: enclosed drops the cells outside the walls, and keeps unseen holes walled in by the scan", "[stages]") {
  // The turned room again, with two more holes in the floor, each wider than footprint's
  // 3 x 3 columns: a 1 x 1 m shadow in the middle, and a 0.8 x 1.1 m one against the wall
  // x = -0.3, whose points are cut away over 0.7 m of its length at every height (the wall
  // behind a tall refrigerator, unseen). enclosed=true keeps a cell exactly when its column
  // holds a point or is walled in by such columns, a gap of the wall up to wall_gap wide
  // counting as wall: every cell over the room (all three holes) and none farther out than
  // a column's half-diagonal, where footprint keeps a band one column wide and loses the
  // middle of the shadows. With wall_gap=0 the outside floods in through the gap and takes
  // the shadow behind it.
  auto s = turned_room(7, {{1.0f, 2.2f, 1.0f, 1.8f}, {2.4f, 3.4f, 0.5f, 1.5f}, {-0.5f, 0.5f, 1.0f, 2.1f}},
                       {{-0.4f, -0.2f, 1.2f, 1.9f}});
  const float c = std::cos(kTurn), sn = std::sin(kTurn);
  auto index = [](const Candidates& k) {
    std::set<std::array<float, 3>> out;
    for (auto& q : k.points) out.insert({q[0], q[1], q[2]});
    return out;
  };
  std::map<std::string, std::string> params = {{"object_class", "bin"}};
  auto all = run_candidates(s, 2, params);
  params["enclosed"] = "true";
  auto enc = run_candidates(s, 2, params);
  check_same(*enc.c, *run_candidates(s, 1, params).c);
  params.erase("enclosed");
  params["footprint"] = "true";
  auto foot = run_candidates(s, 2, params);
  params["enclosed"] = "true";
  auto both = run_candidates(s, 2, params);
  params.erase("footprint");
  params["wall_gap"] = "0";
  auto leak = index(*run_candidates(s, 2, params).c);
  CHECK(enc.metrics.at("outside_columns") > 0);
  CHECK(enc.metrics.at("positives") == all.metrics.at("positives"));
  const double step = 0.15, half_diagonal = step * 0.7072 + 0.02;  // + the points' noise
  auto e = index(*enc.c), f = index(*foot.c), b = index(*both.c);
  std::size_t in_dropped = 0, out_kept = 0, band_foot = 0, shadow = 0, shadow_foot = 0, both_wrong = 0;
  std::size_t pocket = 0, pocket_leak = 0;
  for (auto& q : all.c->points) {
    std::array<float, 3> key{q[0], q[1], q[2]};
    double u = c * q[0] + sn * q[1], v = -sn * q[0] + c * q[1];
    // (In the gap of the wall the grown outside may reach half a column into the room.)
    const double margin = v > 1.2 - half_diagonal && v < 1.9 + half_diagonal ? half_diagonal : 1e-3;
    bool in_room = u > -0.3 + margin && u < 3.7 - 1e-3 && v > 0.2 + 1e-3 && v < 3.2 - 1e-3;
    bool out = u < -0.3 - half_diagonal || u > 3.7 + half_diagonal || v < 0.2 - half_diagonal || v > 3.2 + half_diagonal;
    bool in_shadow = u > 2.76 && u < 3.04 && v > 0.86 && v < 1.14 && q[2] < 0.5;  // 0.36 m or more inside the second hole
    in_dropped += in_room && q[2] > 0.05 && !e.count(key);
    out_kept += out && e.count(key);
    band_foot += out && f.count(key);
    shadow += in_shadow && e.count(key);
    shadow_foot += in_shadow && f.count(key);
    both_wrong += b.count(key) != (e.count(key) && f.count(key));
    bool in_pocket = u > -0.2 && u < 0.4 && v > 1.3 && v < 1.8 && q[2] < 0.5;  // the shadow behind the gap
    pocket += in_pocket && e.count(key);
    pocket_leak += in_pocket && leak.count(key);
  }
  CHECK(in_dropped == 0);
  CHECK(out_kept == 0);
  CHECK(band_foot > 0);    // what enclosed adds over footprint: the band outside goes
  CHECK(shadow > 0);       // the walled-in shadow stays
  CHECK(shadow_foot == 0); // footprint loses its middle
  CHECK(both_wrong == 0);  // both on: the cells both keep
  CHECK(pocket > 0);       // the gap in the wall does not let the outside in
  CHECK(pocket_leak == 0); // unless no gap counts as wall
  CHECK(enc.c->points.size() < all.c->points.size());
  // The labels of the kept cells are those of the full lattice (a subset, in order).
  std::size_t j = 0;
  for (std::size_t k = 0; k < all.c->points.size() && j < enc.c->points.size(); ++k)
    if (std::memcmp(&all.c->points[k], &enc.c->points[j], sizeof all.c->points[k]) == 0) {
      CHECK(all.c->label[k] == enc.c->label[j]);
      ++j;
    }
  CHECK(j == enc.c->points.size());
}

TEST_CASE("candidates: the same output for 1 2 and 3 threads and the kd-tree search decisions", "[stages][data]") {
  TempDir t;
  auto g = run_graph(t, R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + shared_data("mosd/learn5.pcd") + R"("/><param name="labels" value="mosd"/></node>
  <node id="world" stage="scene.transform"><param name="reference" value="support"/><input port="scene" from="read.scenes"/></node>
</graph>)");
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  struct Case {
    std::string name;
    std::shared_ptr<const Scene> scene;
    std::map<std::string, std::string> params;
    double step, clearance, max_surf, r;
    std::string cls;
  };
  std::vector<Case> cases = {
      {"real scan, 0.1 m objects", g.get<Scene>("world", "scene"), {{"object_size", "0.1"}, {"object_class", "object"}}, 0.05, 0.025, 0, 0.05, "object"},
      {"real scan, fine lattice near surfaces", g.get<Scene>("world", "scene"),
       {{"object_size", "0.05"}, {"object_class", "object"}, {"max_surface_distance", "0.06"}}, 0.025, 0.0125, 0.06, 0.025, "object"},
      {"synthetic room with a removed object", synthetic_room(3), {{"object_class", "bin"}}, 0.15, 0.075, 0, 0.15, "bin"},
      {"synthetic room, own clearance, surface distance and radius", synthetic_room(4),
       {{"object_class", "bin"}, {"step", "0.1"}, {"clearance", "0.12"}, {"max_surface_distance", "0.4"}, {"positive_radius", "0.3"}},
       0.1, 0.12, 0.4, 0.3, "bin"},
      {"unlabelled", synthetic_room(5), {}, 0.15, 0.075, 0, 0.15, ""},
  };
  for (auto& c : cases) {
    SECTION(c.name) {
      REQUIRE(c.scene);
      auto one = run_candidates(c.scene, 1, c.params);
      REQUIRE(one.c->points.size() > 100);
      CHECK(one.c->label.size() == (c.cls.empty() ? 0 : one.c->points.size()));
      if (!c.cls.empty()) CHECK(one.metrics.at("positives") > 0);
      for (int threads : {2, 3}) {
        INFO(threads << " threads");
        auto many = run_candidates(c.scene, threads, c.params);
        check_same(*one.c, *many.c);
        CHECK(one.metrics == many.metrics);
        CHECK(one.warnings == many.warnings);
      }
      // The same cells and labels as the kd-tree search the stage used before.
      auto ref = kdtree_candidates(*c.scene, c.step, c.clearance, c.max_surf, c.cls, c.r);
      ref.scene_id = c.scene->id;
      ref.step = static_cast<float>(c.step);
      check_same(*one.c, ref);
    }
  }
}
