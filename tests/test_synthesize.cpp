// scene.synthesize: labels agree with the geometry, the depth noise follows the Kinect
// model, a seed gives the same bytes, and the files load in scene.read as labelled rooms.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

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
 for (std::string appliances : {"false", "true"}) {
  INFO("appliances=" << appliances << " (and distractors)");
  TempDir t;
  auto r = run_graph(t, synth_graph(p("rooms", "5") + p("views", "4") + p("width", "200") + p("height", "150") + p("leaf", "0") +
                                    p("noise", "false") + p("appliances", appliances) +
                                    p("distractors", appliances == "true" ? "3" : "0")));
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

namespace {
struct Obj {
  std::string cls;
  double lo[3], hi[3];
};
// objects.csv: class and world-frame bounds (centre +- size / 2) per object.
std::vector<Obj> read_objects(const std::string& path) {
  std::vector<Obj> out;
  std::istringstream in(read_text_file(path));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    auto c = split(line, ',');
    REQUIRE(c.size() == 13);
    Obj o;
    o.cls = c[1];
    for (int k = 0; k < 3; ++k) {
      double centre = std::stod(c[9 + k]), size = std::stod(c[6 + k]);
      o.lo[k] = centre - size / 2;
      o.hi[k] = centre + size / 2;
    }
    out.push_back(o);
  }
  return out;
}
double xy_gap(const Obj& a, const Obj& b) {
  double gx = std::max({a.lo[0] - b.hi[0], b.lo[0] - a.hi[0], 0.0}), gy = std::max({a.lo[1] - b.hi[1], b.lo[1] - a.hi[1], 0.0});
  return std::hypot(gx, gy);
}
bool xy_inside(const Obj& a, const Obj& b) {  // a's centre over b's footprint
  double cx = (a.lo[0] + a.hi[0]) / 2, cy = (a.lo[1] + a.hi[1]) / 2;
  return cx > b.lo[0] && cx < b.hi[0] && cy > b.lo[1] && cy < b.hi[1];
}
}  // namespace

TEST_CASE("synthesize: open-style bins stand only where the open rules put them, walls rooms have none there", "[synth]") {
  TempDir t;
  auto s = run_graph(t, synth_graph(p("rooms", "15") + p("views", "2") + p("width", "64") + p("height", "48") + p("styles", "open")));
  INFO(s.res.error << s.log);
  REQUIRE(s.res.ok);
  const std::string names[] = {"office", "kitchen", "bathroom", "conference_room", "corridor"};
  std::size_t bins = 0, doors = 0, mice = 0, wipers = 0, on_table = 0;
  std::map<std::string, int> rule;
  for (int i = 0; i < 15; ++i) {
    char id[64];
    std::snprintf(id, sizeof id, "room_%03d_%s", i, names[i % 5].c_str());
    std::string base = s.res.out_dir + "/scenes/" + id;
    CHECK(read_text_file(base + ".txt").find("style open") != std::string::npos);
    auto objs = read_objects(base + ".objects.csv");
    for (auto& o : objs) doors += o.cls == "door";
    for (auto& b : objs) {
      if (b.cls == "computer mouse") ++mice;
      if (b.cls == "whiteboard wiper") {
        ++wipers;
        for (auto& o : objs) on_table += o.cls == "table" && xy_inside(b, o) && b.lo[2] > 0.6;
      }
      if (b.cls != "trash bin") continue;
      ++bins;
      std::string why;
      for (auto& o : objs) {
        if ((o.cls == "door" || o.cls == "door frame" || o.cls == "cabinet" || o.cls == "shelf" || o.cls == "refrigerator" || o.cls == "sofa") &&
            xy_gap(b, o) < 0.15)
          why = "beside " + o.cls;
        if ((o.cls == "table" || o.cls == "counter") && xy_inside(b, o)) why = "under " + o.cls;
      }
      INFO(id << ": a bin at " << b.lo[0] << "," << b.lo[1]);
      CHECK_FALSE(why.empty());
      ++rule[why.substr(0, why.find(' '))];
      // Never the walls style's desk rules: under a desk or touching one.
      for (auto& o : objs)
        if (o.cls == "desk") CHECK_FALSE(xy_inside(b, o));
    }
  }
  CHECK(doors >= 15);
  CHECK(bins >= 10);
  CHECK(rule["beside"] >= 3);
  CHECK(rule["under"] >= 1);
  CHECK(mice >= 1);
  CHECK(wipers == on_table);  // the open style's wiper lies on the table, never on the ledge
}

TEST_CASE("synthesize: fixtures-style objects stand only where the fixtures rules put them", "[synth]") {
  TempDir t;
  // With the appliances too: the refrigerator they add comes after the bins.
  auto s = run_graph(t, synth_graph(p("rooms", "15") + p("views", "2") + p("width", "64") + p("height", "48") + p("styles", "fixtures") +
                                    p("appliances", "true")));
  INFO(s.res.error << s.log);
  REQUIRE(s.res.ok);
  const std::string names[] = {"office", "kitchen", "bathroom", "conference_room", "corridor"};
  const std::set<std::string> fixture = {"radiator", "pillar", "bench", "water cooler", "printer stand"};
  std::size_t bins = 0, mice = 0, wipers = 0, phones = 0, doors = 0;
  std::map<std::string, int> beside;
  for (int i = 0; i < 15; ++i) {
    char id[64];
    std::snprintf(id, sizeof id, "room_%03d_%s", i, names[i % 5].c_str());
    std::string base = s.res.out_dir + "/scenes/" + id;
    CHECK(read_text_file(base + ".txt").find("style fixtures") != std::string::npos);
    auto objs = read_objects(base + ".objects.csv");
    for (auto& b : objs) {
      INFO(id << ": a " << b.cls << " at " << b.lo[0] << "," << b.lo[1] << "," << b.lo[2]);
      doors += b.cls == "door";
      if (b.cls == "trash bin") {  // beside a fixture, never under a desk, table or counter
        ++bins;
        std::string by;
        for (auto& o : objs)
          if (fixture.count(o.cls) && xy_gap(b, o) < 0.15) by = o.cls;
        CHECK_FALSE(by.empty());
        ++beside[by];
        // Clear of what the walls and open bins stand beside or under.
        for (auto& o : objs)
          if (o.cls == "desk" || o.cls == "table" || o.cls == "counter" || o.cls == "toilet" || o.cls == "cabinet" ||
              o.cls == "shelf" || o.cls == "sofa" || o.cls == "refrigerator") {
            INFO("near a " << o.cls);
            CHECK(xy_gap(b, o) >= 0.15);
          }
      }
      if (b.cls == "computer mouse") {  // in front of a keyboard: within its long extent, beside it
        ++mice;
        bool front = false;
        bool on_desk = false;
        for (auto& d : objs) on_desk = on_desk || (d.cls == "desk" && xy_inside(b, d) && std::fabs(b.lo[2] - d.hi[2]) < 1e-6);
        CHECK(on_desk);
        for (auto& k : objs) {
          if (k.cls != "keyboard" || xy_gap(b, k) > 0.035) continue;
          int along = (k.hi[0] - k.lo[0]) > (k.hi[1] - k.lo[1]) ? 0 : 1;
          double c = (b.lo[along] + b.hi[along]) / 2;
          front = front || (c > k.lo[along] && c < k.hi[along]);
        }
        CHECK(front);
      }
      if (b.cls == "whiteboard wiper") {  // on the credenza's top
        ++wipers;
        bool on = false;
        for (auto& o : objs) on = on || (o.cls == "credenza" && xy_inside(b, o) && std::fabs(b.lo[2] - o.hi[2]) < 1e-6);
        CHECK(on);
      }
      if (b.cls == "telephone") {  // on a side table
        ++phones;
        bool on = false;
        for (auto& o : objs) on = on || (o.cls == "side table" && xy_inside(b, o) && std::fabs(b.lo[2] - o.hi[2]) < 1e-6);
        CHECK(on);
      }
    }
  }
  CHECK(doors == 0);
  CHECK(bins >= 10);
  CHECK(beside.size() >= 3);  // several kinds of fixture, not one rule
  CHECK(mice >= 1);
  CHECK(wipers >= 1);
  CHECK(phones >= 1);
}

TEST_CASE("synthesize: a walls room is the same whatever else the style list holds", "[synth]") {
  TempDir t;
  std::string common = p("rooms", "8") + p("views", "2") + p("width", "64") + p("height", "48");
  auto a = run_graph_on(stage_registry(), t, synth_graph(common + p("styles", "walls")), "a.xml", {}, 2);
  auto b = run_graph_on(stage_registry(), t, synth_graph(common + p("styles", "walls,open")), "b.xml", {}, 2);
  auto c = run_graph_on(stage_registry(), t, synth_graph(common + p("styles", "fixtures,walls")), "c.xml", {}, 2);
  REQUIRE(a.res.ok);
  REQUIRE(b.res.ok);
  REQUIRE(c.res.ok);
  const std::string names[] = {"office", "kitchen", "bathroom", "conference_room", "corridor"};
  int walls = 0, open = 0;
  for (int i = 0; i < 8; ++i) {
    char id[64];
    std::snprintf(id, sizeof id, "scenes/room_%03d_%s", i, names[i % 5].c_str());
    std::string f = id;
    bool is_walls = read_text_file(b.res.out_dir + "/" + f + ".txt").find("style walls") != std::string::npos;
    (is_walls ? walls : open)++;
    INFO(f);
    if (is_walls) {
      CHECK(read_text_file(a.res.out_dir + "/" + f + ".objects.csv") == read_text_file(b.res.out_dir + "/" + f + ".objects.csv"));
      CHECK(read_text_file(a.res.out_dir + "/" + f + ".pcd") == read_text_file(b.res.out_dir + "/" + f + ".pcd"));
    } else {
      CHECK(read_text_file(a.res.out_dir + "/" + f + ".objects.csv") != read_text_file(b.res.out_dir + "/" + f + ".objects.csv"));
    }
  }
  CHECK(walls >= 2);
  CHECK(open >= 2);
  int walls_c = 0;
  for (int i = 0; i < 8; ++i) {
    char id[64];
    std::snprintf(id, sizeof id, "scenes/room_%03d_%s", i, names[i % 5].c_str());
    std::string f = id;
    if (read_text_file(c.res.out_dir + "/" + f + ".txt").find("style walls") == std::string::npos) continue;
    ++walls_c;
    INFO(f);
    CHECK(read_text_file(a.res.out_dir + "/" + f + ".pcd") == read_text_file(c.res.out_dir + "/" + f + ".pcd"));
  }
  CHECK(walls_c >= 2);
}

TEST_CASE("synthesize: appliances add their objects to the same rooms, each in the places that have it", "[synth]") {
  TempDir t;
  std::string common = p("rooms", "15") + p("views", "2") + p("width", "64") + p("height", "48") + p("styles", "walls,open");
  auto a = run_graph_on(stage_registry(), t, synth_graph(common), "a.xml", {}, 2);
  auto b = run_graph_on(stage_registry(), t, synth_graph(common + p("appliances", "true")), "b.xml", {}, 2);
  REQUIRE(a.res.ok);
  REQUIRE(b.res.ok);
  const std::string names[] = {"office", "kitchen", "bathroom", "conference_room", "corridor"};
  const std::map<std::string, std::set<std::string>> allowed = {
      {"kitchen", {"refrigerator", "stove"}}, {"bathroom", {"bathtub"}}, {"corridor", {"coat rack"}}, {"office", {"coat rack"}}};
  // An objects.csv row without its last column (the points scanned on it, which an
  // appliance in front of an object changes).
  auto rows = [](const std::string& file) {
    std::vector<std::string> out;
    std::istringstream in(read_text_file(file));
    for (std::string line; std::getline(in, line);) out.push_back(line.substr(0, line.rfind(',')));
    return out;
  };
  std::map<std::string, int> added;
  for (int i = 0; i < 15; ++i) {
    char id[64];
    std::snprintf(id, sizeof id, "scenes/room_%03d_%s", i, names[i % 5].c_str());
    const std::string f = id, place = names[i % 5];
    INFO(f);
    auto ra = rows(a.res.out_dir + "/" + f + ".objects.csv"), rb = rows(b.res.out_dir + "/" + f + ".objects.csv");
    REQUIRE(rb.size() >= ra.size());
    for (std::size_t k = 0; k < ra.size(); ++k) CHECK(ra[k] == rb[k]);  // every other object where it stood
    for (std::size_t k = ra.size(); k < rb.size(); ++k) {
      std::string cls = rb[k].substr(rb[k].find(',') + 1);
      cls = cls.substr(0, cls.find(','));
      INFO(cls);
      CHECK(allowed.count(place));
      if (allowed.count(place)) CHECK(allowed.at(place).count(cls));
      ++added[cls];
    }
    if (!allowed.count(place))  // nothing added: the scan is the same bytes
      CHECK(read_text_file(a.res.out_dir + "/" + f + ".pcd") == read_text_file(b.res.out_dir + "/" + f + ".pcd"));
  }
  CHECK(added["refrigerator"] >= 2);
  CHECK(added["stove"] >= 1);
  CHECK(added["bathtub"] + added["coat rack"] >= 2);
}

TEST_CASE("synthesize: distractors add bin-sized clutter on free floor, and nothing else moves", "[synth]") {
  TempDir t;
  std::string common = p("rooms", "10") + p("views", "2") + p("width", "64") + p("height", "48") + p("styles", "walls,open") +
                       p("appliances", "true");
  auto a = run_graph_on(stage_registry(), t, synth_graph(common), "a.xml", {}, 2);
  auto b = run_graph_on(stage_registry(), t, synth_graph(common + p("distractors", "4")), "b.xml", {}, 2);
  REQUIRE(a.res.ok);
  REQUIRE(b.res.ok);
  const std::string names[] = {"office", "kitchen", "bathroom", "conference_room", "corridor"};
  struct Row {
    std::string line, cls;
    double c[3], s[3];  // world centre and size
  };
  auto rows = [](const std::string& file) {
    std::vector<Row> out;
    std::istringstream in(read_text_file(file));
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      std::vector<std::string> f;
      std::istringstream ls(line);
      for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
      REQUIRE(f.size() == 13);
      Row r{line.substr(0, line.rfind(',')), f[1], {std::stod(f[9]), std::stod(f[10]), std::stod(f[11])},
            {std::stod(f[6]), std::stod(f[7]), std::stod(f[8])}};
      out.push_back(r);
    }
    return out;
  };
  std::map<std::string, int> added;
  int by_wall = 0, free_standing = 0;
  // Rows first.. of a room are distractors: each on the floor, a bin's size, inside the
  // room and off the footprint of every object before it that reaches below its top.
  auto check_distractors = [&](const std::vector<Row>& rb, std::size_t first) {
    const Row& floor = rb[0];
    REQUIRE(floor.cls == "floor");
    for (std::size_t k = first; k < rb.size(); ++k) {
      const Row& d = rb[k];
      INFO(d.line);
      CHECK((d.cls == "box" || d.cls == "bag" || d.cls == "plant"));
      ++added[d.cls];
      CHECK(std::abs(d.c[2] - d.s[2] / 2) < 1e-4);  // standing on the floor
      CHECK(d.s[2] >= 0.2);
      CHECK(d.s[2] <= 1.0);
      CHECK(std::max(d.s[0], d.s[1]) <= 0.55);  // a bin's size, not furniture
      double lo[2], hi[2], in_lo[2], in_hi[2];  // its footprint; the room's (the floor slab runs 0.1 m under the walls)
      for (int a2 = 0; a2 < 2; ++a2) {
        lo[a2] = d.c[a2] - d.s[a2] / 2, hi[a2] = d.c[a2] + d.s[a2] / 2;
        in_lo[a2] = floor.c[a2] - floor.s[a2] / 2 + 0.1, in_hi[a2] = floor.c[a2] + floor.s[a2] / 2 - 0.1;
        CHECK(lo[a2] >= in_lo[a2] - 1e-6);
        CHECK(hi[a2] <= in_hi[a2] + 1e-6);
      }
      double wall_gap = 1e9;
      for (int a2 = 0; a2 < 2; ++a2) wall_gap = std::min({wall_gap, lo[a2] - in_lo[a2], in_hi[a2] - hi[a2]});
      (wall_gap < 0.03 ? by_wall : free_standing)++;
      for (std::size_t j = 0; j < k; ++j) {
        const Row& o = rb[j];
        if (o.cls == "floor" || o.cls == "wall" || o.cls == "ceiling") continue;
        if (o.c[2] - o.s[2] / 2 >= d.s[2]) continue;  // above it (a wall cabinet, a whiteboard)
        bool overlap = true;
        for (int a2 = 0; a2 < 2; ++a2)
          overlap = overlap && lo[a2] < o.c[a2] + o.s[a2] / 2 - 1e-3 && o.c[a2] - o.s[a2] / 2 < hi[a2] - 1e-3;
        INFO(o.line);
        CHECK_FALSE(overlap);
      }
    }
  };
  for (int i = 0; i < 10; ++i) {
    char id[64];
    std::snprintf(id, sizeof id, "scenes/room_%03d_%s", i, names[i % 5].c_str());
    const std::string f = id;
    INFO(f);
    auto ra = rows(a.res.out_dir + "/" + f + ".objects.csv"), rb = rows(b.res.out_dir + "/" + f + ".objects.csv");
    REQUIRE(rb.size() >= ra.size());
    CHECK(rb.size() - ra.size() <= 4);
    for (std::size_t k = 0; k < ra.size(); ++k) CHECK(ra[k].line == rb[k].line);  // every other object where it stood
    check_distractors(rb, ra.size());
  }
  // Crowded open-style rooms: doors (whose frames jut beyond the floor they reserve) and
  // many tries, so a distractor that touched a door frame or furniture would show.
  auto c = run_graph_on(stage_registry(), t,
                        synth_graph(p("rooms", "20") + p("views", "1") + p("width", "32") + p("height", "24") +
                                    p("styles", "open") + p("appliances", "true") + p("distractors", "30")),
                        "c.xml", {}, 2);
  REQUIRE(c.res.ok);
  int doors = 0;
  for (int i = 0; i < 20; ++i) {
    char id[64];
    std::snprintf(id, sizeof id, "scenes/room_%03d_%s", i, names[i % 5].c_str());
    INFO(id);
    auto rc = rows(c.res.out_dir + "/" + id + ".objects.csv");
    std::size_t first = 0;
    while (first < rc.size() && rc[first].cls != "box" && rc[first].cls != "bag" && rc[first].cls != "plant") ++first;
    for (auto& r : rc) doors += r.cls == "door frame";
    check_distractors(rc, first);
  }
  CHECK(doors >= 20);
  CHECK(added["box"] >= 3);
  CHECK(added["bag"] >= 3);
  CHECK(added["plant"] >= 3);
  CHECK(by_wall >= 5);
  CHECK(free_standing >= 5);
}

TEST_CASE("synthesize: removed_points scans the removed bins apart, and the floor under them is scanned", "[synth]") {
  TempDir t;
  const std::string common = p("rooms", "3") + p("places", "office") + p("views", "6") + p("width", "320") +
                             p("height", "240") + p("write", "false");
  auto r = run_graph(t, "<graph seed=\"1\"><node id=\"with\" stage=\"scene.synthesize\">" + common +
                            "</node><node id=\"without\" stage=\"scene.synthesize\">" + common + p("remove", "trash bin") +
                            p("removed_points", "true") +
                            "</node><node id=\"w_with\" stage=\"scene.transform\"><input port=\"scene\" from=\"with.scenes\"/></node>"
                            "<node id=\"w_without\" stage=\"scene.transform\"><input port=\"scene\" from=\"without.scenes\"/></node></graph>");
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  REQUIRE(r.count("w_without", "scene") == 3);
  std::size_t bins = 0, under = 0;
  double expected = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    auto a = r.get<Scene>("w_with", "scene", k), b = r.get<Scene>("w_without", "scene", k);
    REQUIRE(a->id == b->id);
    INFO(b->id);
    const auto la = a->labels_of("trash bin"), lb = b->labels_of("trash bin");
    REQUIRE(la == lb);  // the same layout: the same object numbers
    auto is_bin = [&](uint32_t l) { return std::find(la.begin(), la.end(), l) != la.end(); };
    // The scan holds no bin point; the removed points are the bins' and nothing else.
    for (auto& q : *b->cloud) REQUIRE_FALSE(is_bin(q.label));
    for (auto& q : *b->removed) REQUIRE(is_bin(q.label));
    for (uint32_t bin : la) {  // each bin is an object of its own
      INFO("label " << bin);
      std::size_t na = 0, nb = 0;
      float lo[2] = {1e9f, 1e9f}, hi[2] = {-1e9f, -1e9f}, blo[2] = {1e9f, 1e9f}, bhi[2] = {-1e9f, -1e9f};
      for (auto& q : *a->cloud)
        if (q.label == bin) ++na, lo[0] = std::min(lo[0], q.x), lo[1] = std::min(lo[1], q.y), hi[0] = std::max(hi[0], q.x), hi[1] = std::max(hi[1], q.y);
      for (auto& q : *b->removed)
        if (q.label == bin) ++nb, blo[0] = std::min(blo[0], q.x), blo[1] = std::min(blo[1], q.y), bhi[0] = std::max(bhi[0], q.x), bhi[1] = std::max(bhi[1], q.y);
      if (na < 50) continue;  // hardly seen
      ++bins;
      // The same views see it: about as many points (the full map mixes labels at its rim),
      // over the same box within two voxels.
      CHECK(nb > 0.8 * na);
      CHECK(nb < 1.25 * na);
      for (int d = 0; d < 2; ++d) {
        CHECK(std::fabs(blo[d] - lo[d]) < 0.04);
        CHECK(std::fabs(bhi[d] - hi[d]) < 0.04);
      }
      // Under it (the inner half of its footprint): the full scan has no floor there, the
      // scan without it does, at more than a quarter of a 2 cm voxel map's density.
      const float cx = (lo[0] + hi[0]) / 2, cy = (lo[1] + hi[1]) / 2, hx = (hi[0] - lo[0]) / 4, hy = (hi[1] - lo[1]) / 4;
      auto floor_under = [&](const Scene& s) {
        std::size_t n = 0;
        for (auto& q : *s.cloud) n += std::fabs(q.z) < 0.03f && std::fabs(q.x - cx) < hx && std::fabs(q.y - cy) < hy;
        return n;
      };
      // (A bin under a desk may hide its floor from most views: the density is checked over
      // all bins together.)
      const std::size_t fa = floor_under(*a), fb = floor_under(*b);
      CHECK(fa < 3);
      CHECK(fb > fa);
      under += fb;
      expected += 0.25 * (2 * hx) * (2 * hy) / (0.02 * 0.02);
    }
  }
  CHECK(under > expected);
  CHECK(bins >= 2);
}

TEST_CASE("synthesize: room_sizes=shared draws every place's footprint from one range, with its furniture", "[synth]") {
  // The floor part overhangs the room by 0.1 m on each side; its label is 1.
  auto footprint = [](const std::string& base) {
    for (auto& pr : read_parts(base + ".parts.csv"))
      if (pr.label == 1) return std::make_pair(pr.hi[0] - pr.lo[0] - 0.2, pr.hi[1] - pr.lo[1] - 0.2);
    return std::make_pair(0.0, 0.0);
  };
  TempDir t;
  std::string common = p("rooms", "15") + p("views", "2") + p("width", "64") + p("height", "48") +
                       p("styles", "walls,open,fixtures") + p("appliances", "true");
  auto own = run_graph_on(stage_registry(), t, synth_graph(common), "own.xml", {}, 2);
  auto shared = run_graph_on(stage_registry(), t, synth_graph(common + p("room_sizes", "shared")), "shared.xml", {}, 2);
  INFO(shared.res.error << shared.log);
  REQUIRE(own.res.ok);
  REQUIRE(shared.res.ok);
  const std::string names[] = {"office", "kitchen", "bathroom", "conference_room", "corridor"};
  // What each place must still hold in any style, so a shared-size room is still its place.
  const std::map<std::string, std::string> must = {{"bathroom", "toilet"}, {"conference_room", "table"}, {"kitchen", "sink"}};
  int small_own = 0;
  for (int i = 0; i < 15; ++i) {
    char id[64];
    std::snprintf(id, sizeof id, "/scenes/room_%03d_%s", i, names[i % 5].c_str());
    const std::string place = names[i % 5];
    INFO(id);
    auto [w, d] = footprint(shared.res.out_dir + id);
    CHECK(w >= 4.0 - 1e-6);
    CHECK(w <= 6.5 + 1e-6);
    CHECK(d >= 3.0 - 1e-6);
    CHECK(d <= 5.0 + 1e-6);
    auto [ow, od] = footprint(own.res.out_dir + id);
    small_own += (place == "bathroom" && ow <= 3.2 + 1e-6) || (place == "corridor" && od <= 2.4 + 1e-6);
    if (must.count(place)) CHECK(read_text_file(shared.res.out_dir + id + ".objects.csv").find("," + must.at(place) + ",") != std::string::npos);
  }
  CHECK(small_own == 6);  // the place's own ranges: bathrooms narrow, corridors shallow
}
