// scene.synthesize: labels agree with the geometry, the depth noise follows the Kinect
// model, a seed gives the same bytes, and the files load in scene.read as labelled rooms.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>

#include <pcl/io/pcd_io.h>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"
#include "synth_parts.hpp"

using namespace ctx3d;

namespace {
using synth_parts::PartRow;
using synth_parts::read_parts;
using synth_parts::surface_distance;
std::string synth_graph(const std::string& params) {
  return "<graph seed=\"1\"><node id=\"synth\" stage=\"scene.synthesize\">" + params + "</node></graph>";
}
std::string p(const std::string& k, const std::string& v) { return "<param name=\"" + k + "\" value=\"" + v + "\"/>"; }

// world = R p + t from the PCD VIEWPOINT.
void to_world(const pcl::PointCloud<pcl::PointXYZRGBL>& c, const pcl::PointXYZRGBL& pt, double w[3]) {
  Eigen::Vector3f v = c.sensor_orientation_ * pt.getVector3fMap() + c.sensor_origin_.head<3>();
  for (int k = 0; k < 3; ++k) w[k] = v[k];
}
}  // namespace

TEST_CASE("synthesize: every labelled point lies on its object's surface", "[synth]") {
  TempDir t;
  auto r = run_graph(t, synth_graph(p("rooms", "5") + p("views", "4") + p("width", "200") + p("height", "150") + p("leaf", "0") +
                                    p("noise", "false")));
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  REQUIRE(r.count("synth", "scenes") == 5);
  std::size_t checked = 0, far = 0;
  for (int i = 0; i < 5; ++i) {
    std::string names[] = {"office", "kitchen", "bathroom", "conference_room", "corridor"};
    std::string base = r.res.out_dir + "/scenes/room_00" + std::to_string(i) + "_" + names[i];
    pcl::PointCloud<pcl::PointXYZRGBL> c;
    REQUIRE(pcl::io::loadPCDFile(base + ".pcd", c) == 0);
    auto parts = read_parts(base + ".parts.csv");
    std::map<uint32_t, std::vector<const PartRow*>> by;
    for (auto& pr : parts) by[pr.label].push_back(&pr);
    for (auto& pt : c) {
      double w[3];
      to_world(c, pt, w);
      REQUIRE(by.count(pt.label));
      double best = 1e9;
      for (auto* pr : by[pt.label]) best = std::min(best, surface_distance(*pr, w));
      far += best > 0.003;  // cylinders are 24-gon prisms: up to 1.3 mm inside the circle
      ++checked;
    }
  }
  INFO(far << " of " << checked << " points off their object's surface");
  CHECK(checked > 50000);
  CHECK(far == 0);
}

TEST_CASE("synthesize: depth noise follows sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 within 10%", "[synth]") {
  // One view, no averaging, with and without noise: the same rays return in the same order
  // (the dropouts do not depend on the noise), so the points pair up one to one.
  TempDir t;
  std::string common = p("rooms", "2") + p("places", "conference_room,office") + p("register", "false") + p("leaf", "0") +
                       p("write", "false");
  auto exact = run_graph_on(stage_registry(), t, synth_graph(common + p("noise", "false")), "exact.xml", {}, 2);
  auto noisy = run_graph_on(stage_registry(), t, synth_graph(common + p("noise", "true")), "noisy.xml", {}, 2);
  REQUIRE(exact.res.ok);
  REQUIRE(noisy.res.ok);
  // Per 0.5 m depth bin: the spread of dz / sigma(z) must be 1 (within 10%).
  std::map<int, std::pair<double, double>> bins;  // sum of squares, count
  for (std::size_t s = 0; s < 2; ++s) {
    auto a = exact.get<Scene>("synth", "scenes", s), b = noisy.get<Scene>("synth", "scenes", s);
    REQUIRE(a->cloud->size() == b->cloud->size());
    for (std::size_t k = 0; k < a->cloud->size(); ++k) {
      // The scene is in the (single) view's sensor frame, so z is the depth.
      double z = (*a->cloud)[k].z, dz = (*b->cloud)[k].z - z;
      double sigma = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
      auto& bin = bins[static_cast<int>(z / 0.5)];
      bin.first += (dz / sigma) * (dz / sigma);
      bin.second += 1;
    }
  }
  int tested = 0;
  for (auto& [b, v] : bins) {
    if (v.second < 2000) continue;
    double ratio = std::sqrt(v.first / v.second);
    INFO("depth " << b * 0.5 << "-" << (b + 1) * 0.5 << " m: measured sigma / model sigma " << ratio << ", n " << v.second);
    CHECK(ratio == Approx(1.0).epsilon(0.10));
    ++tested;
  }
  CHECK(tested >= 4);
}

TEST_CASE("synthesize: the same seed gives the same bytes, another seed other rooms", "[synth]") {
  TempDir t;
  std::string common = p("rooms", "2") + p("views", "3") + p("width", "160") + p("height", "120");
  auto a = run_graph_on(stage_registry(), t, synth_graph(common + p("seed", "7")), "a.xml", {}, 1);
  auto b = run_graph_on(stage_registry(), t, synth_graph(common + p("seed", "7")), "b.xml", {}, 2);
  auto c = run_graph_on(stage_registry(), t, synth_graph(common + p("seed", "8")), "c.xml", {}, 2);
  REQUIRE(a.res.ok);
  REQUIRE(b.res.ok);
  REQUIRE(c.res.ok);
  for (std::string f : {"scenes/room_000_office.pcd", "scenes/room_001_kitchen.pcd", "scenes/room_000_office.objects.csv",
                        "scenes.txt"}) {
    INFO(f);
    CHECK(read_text_file(a.res.out_dir + "/" + f) == read_text_file(b.res.out_dir + "/" + f));
  }
  CHECK(read_text_file(a.res.out_dir + "/scenes/room_000_office.pcd") != read_text_file(c.res.out_dir + "/scenes/room_000_office.pcd"));
}

TEST_CASE("synthesize: files load in scene.read as labelled rooms in the sensor frame, transform finds the floor", "[synth]") {
  TempDir t;
  auto s = run_graph(t, synth_graph(p("rooms", "5") + p("views", "6") + p("width", "320") + p("height", "240") + p("remove", "whiteboard wiper")));
  INFO(s.res.error << s.log);
  REQUIRE(s.res.ok);
  TempDir u;
  auto r = run_graph(u, "<graph><node id=\"read\" stage=\"scene.read\">" + p("path", s.res.out_dir + "/scenes.txt") +
                            "</node><node id=\"annotate\" stage=\"scene.annotate\"><input port=\"scene\" from=\"read.scenes\"/></node>"
                            "<node id=\"world\" stage=\"scene.transform\"><input port=\"scene\" from=\"annotate.scene\"/></node></graph>");
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  REQUIRE(r.count("world", "scene") == 5);
  std::map<std::string, std::string> types;
  for (std::size_t k = 0; k < 5; ++k) {
    auto sc = r.get<Scene>("world", "scene", k);
    types[sc->id] = sc->room_type;
    CHECK(sc->info.at("pose_source") == "PCD VIEWPOINT");
    // World frame: the floor's points are at z = 0.
    auto floor = sc->labels_of("floor");
    REQUIRE(floor.size() == 1);
    // Depth noise grows with range (sigma 2.5 cm at 4 m before the map averages it), so
    // the far floor's extremes reach a few cm; 98% of the floor lies within 1.5 cm.
    std::vector<double> z;
    for (auto& q : *sc->cloud)
      if (q.label == floor[0]) z.push_back(q.z);
    REQUIRE(z.size() > 1000);
    std::sort(z.begin(), z.end());
    CHECK(z[z.size() / 100] > -0.015);
    CHECK(z[z.size() - 1 - z.size() / 100] < 0.015);
    CHECK(z.front() > -0.06);
    CHECK(z.back() < 0.04);
    // The read scene equals the emitted one.
    CHECK(sc->cloud->size() == s.get<Scene>("synth", "scenes", k)->cloud->size());
  }
  CHECK(types["room_000_office"] == "office");
  CHECK(types["room_004_corridor"] == "corridor");
  std::size_t with_bin = 0;  // not every small scan sees its bin
  for (std::size_t k = 0; k < 5; ++k) with_bin += !r.get<Scene>("read", "scenes", k)->labels_of("trash bin").empty();
  CHECK(with_bin >= 2);
  // The conference room's wiper was left out; annotate labelled the ledge where it lay.
  auto conf = r.get<Scene>("annotate", "scene", 3);
  REQUIRE(conf->id == "room_003_conference_room");
  auto raw = r.get<Scene>("read", "scenes", 3);
  CHECK(raw->labels_of("whiteboard wiper").empty());
  if (read_text_file(s.res.out_dir + "/scenes/room_003_conference_room.objects.csv").find("whiteboard wiper") != std::string::npos) {
    auto ids = conf->labels_of("whiteboard wiper");
    REQUIRE_FALSE(ids.empty());
    std::size_t n = 0;
    for (auto& q : *conf->cloud) n += q.label == ids[0];
    CHECK(n > 10);
  }
}
