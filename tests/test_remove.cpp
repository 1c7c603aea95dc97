// scene.remove_objects: which points leave, where they go, the ids that stay aligned, the
// filled support, and the candidates' labels from removed points (the thesis's "context
// without the object"), on hand-made scenes with known geometry and on a real mOSD scan.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <set>

#include <pcl/io/pcd_io.h>
#include <pcl/kdtree/kdtree_flann.h>

#include "../plugins/common/instances.hpp"
#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"
#include "stage_context.hpp"

using namespace ctx3d;

namespace {

constexpr uint32_t kFloor = 1, kBox = 2, kWall = 3;
constexpr uint32_t kFloorRgb = 0x406080, kBoxRgb = 0xd02020, kWallRgb = 0xe0e0c0;

struct Box {
  float lo[3], hi[3];
};

pcl::PointXYZRGBL pt(float x, float y, float z, uint32_t rgb, uint32_t label) {
  pcl::PointXYZRGBL p;
  p.x = x; p.y = y; p.z = z;
  p.rgba = rgb;
  p.label = label;
  return p;
}
bool inside_xy(const Box& b, float x, float y, float eps = 1e-4f) {
  return x >= b.lo[0] - eps && x <= b.hi[0] + eps && y >= b.lo[1] - eps && y <= b.hi[1] + eps;
}

// What a scanner sees of boxes standing on a floor: a 1 cm floor grid over [0, 1]^2 with
// the boxes' footprints missing (nothing sees under a box), each box's top and four sides
// (from 1 cm above the floor), and a wall at y = 1 that keeps the scene's bounding box
// above the boxes.
Cloud scene_cloud(const std::vector<Box>& boxes, bool floor_under_boxes = false) {
  Cloud c;
  const float s = 0.01f;
  for (int i = 0; i <= 100; ++i)
    for (int j = 0; j <= 100; ++j) {
      float x = i * s, y = j * s;
      bool hidden = false;
      for (auto& b : boxes) hidden |= inside_xy(b, x, y) && !floor_under_boxes;
      if (!hidden) c.push_back(pt(x, y, 0, kFloorRgb, kFloor));
    }
  for (int i = 0; i <= 50; ++i)
    for (int k = 1; k <= 25; ++k) c.push_back(pt(i * 0.02f, 1.0f, k * 0.02f, kWallRgb, kWall));
  for (auto& b : boxes) {
    auto n = [&](int a) { return static_cast<int>(std::lround((b.hi[a] - b.lo[a]) / s)); };
    for (int i = 0; i <= n(0); ++i)
      for (int j = 0; j <= n(1); ++j) c.push_back(pt(b.lo[0] + i * s, b.lo[1] + j * s, b.hi[2], kBoxRgb, kBox));
    for (int k = 0; k < n(2); ++k) {
      float z = b.lo[2] + (k + 1) * s;
      if (z >= b.hi[2] - 1e-4f) break;
      for (int i = 0; i <= n(0); ++i) {
        c.push_back(pt(b.lo[0] + i * s, b.lo[1], z, kBoxRgb, kBox));
        c.push_back(pt(b.lo[0] + i * s, b.hi[1], z, kBoxRgb, kBox));
      }
      for (int j = 1; j < n(1); ++j) {
        c.push_back(pt(b.lo[0], b.lo[1] + j * s, z, kBoxRgb, kBox));
        c.push_back(pt(b.hi[0], b.lo[1] + j * s, z, kBoxRgb, kBox));
      }
    }
  }
  return c;
}

// The PCD and its sidecar legend (scene.read's "nyu" convention: "label N name" lines).
std::string write_scene(const TempDir& t, const std::string& name, const Cloud& c) {
  auto path = t / (name + ".pcd");
  REQUIRE(pcl::io::savePCDFileBinary(path, c) == 0);
  t.file(name + ".txt", "label 1 floor\nlabel 2 box\nlabel 3 wall\n");
  return path;
}

const Box kBoxA{{0.2f, 0.2f, 0.f}, {0.3f, 0.3f, 0.1f}};
const Box kBoxB{{0.6f, 0.5f, 0.f}, {0.7f, 0.6f, 0.15f}};

std::string p(const std::string& k, const std::string& v) { return "<param name=\"" + k + "\" value=\"" + v + "\"/>"; }

// read -> [world] -> rm, with the removal's parameters.
std::string graph(const std::string& path, const std::string& rm_params, bool world, const std::string& tail = "") {
  std::string g = "<graph>\n<node id=\"read\" stage=\"scene.read\">" + p("path", path) + "</node>\n";
  std::string src = "read.scenes";
  if (world) {
    // The PCD's VIEWPOINT is the identity: the file frame is already z up with the floor at 0.
    g += "<node id=\"world\" stage=\"scene.transform\">" + p("pose", "viewpoint") +
         "<input port=\"scene\" from=\"read.scenes\"/></node>\n";
    src = "world.scene";
  }
  g += "<node id=\"rm\" stage=\"scene.remove_objects\">" + rm_params + "<input port=\"scene\" from=\"" + src +
       "\"/></node>\n" + tail + "</graph>\n";
  return g;
}

std::size_t count_label(const Cloud& c, uint32_t l) {
  std::size_t n = 0;
  for (auto& q : c) n += q.label == l;
  return n;
}
using Key3 = std::array<long, 3>;
Key3 key_mm(const pcl::PointXYZRGBL& q) { return {std::lround(q.x * 1e4), std::lround(q.y * 1e4), std::lround(q.z * 1e4)}; }
std::multiset<Key3> keys_of(const Cloud& c, uint32_t label) {
  std::multiset<Key3> s;
  for (auto& q : c)
    if (q.label == label) s.insert(key_mm(q));
  return s;
}
double metric(const GraphRun& g, const std::string& node, const std::string& key, const std::string& name) {
  auto n = node_of(read_json(g.res.out_dir + "/manifest.json"), node);
  return n["metrics"][key][name].get<double>();
}


std::shared_ptr<const Scene> remove_direct(std::shared_ptr<const Scene> s, const std::string& cls, const std::string& ids,
                                           bool fill, DirectContext& ctx) {
  auto* info = stage_registry().find("scene.remove_objects");
  REQUIRE(info);
  ctx.in["scene"] = s;
  ctx.params["object_class"] = ParamValue(cls, std::string(cls));
  ctx.params["instances"] = ParamValue(ids, std::string(ids));
  ctx.params["tolerance"] = ParamValue("0.05", 0.05);
  ctx.params["fill"] = ParamValue(fill ? "true" : "false", fill);
  if (!ctx.params.count("fill_jitter")) ctx.params["fill_jitter"] = ParamValue("false", false);
  auto stage = Registry::create(*info);
  stage->run(ctx);
  return data_cast<Scene>(ctx.out.at("scene"));
}

std::shared_ptr<Scene> scene_of(const Cloud& c) {
  auto s = std::make_shared<Scene>();
  s->id = "s";
  *s->cloud = c;
  s->classes = {{kFloor, "floor"}, {kBox, "box"}, {kWall, "wall"}};
  s->world_frame = true;
  return s;
}

}  // namespace

TEST_CASE("every instance of a class leaves the cloud and is kept, labelled, in removed", "[remove]") {
  TempDir t;
  auto path = write_scene(t, "boxes", scene_cloud({kBoxA, kBoxB}));
  auto g = run_graph(t, graph(path, p("object_class", "box"), false));
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto before = g.get<Scene>("read", "scenes");
  auto after = g.get<Scene>("rm", "scene");
  REQUIRE(after);
  const std::size_t box_points = count_label(*before->cloud, kBox);
  REQUIRE(box_points > 500);
  CHECK(count_label(*after->cloud, kBox) == 0);
  CHECK(after->cloud->size() == before->cloud->size() - box_points);
  CHECK(after->removed->size() == box_points);
  CHECK(keys_of(*after->removed, kBox) == keys_of(*before->cloud, kBox));  // exactly those points
  CHECK(keys_of(*after->cloud, kFloor) == keys_of(*before->cloud, kFloor));
  std::size_t recoloured = 0;
  for (auto& q : *after->removed) recoloured += (q.rgba & 0xffffff) != kBoxRgb;
  CHECK(recoloured == 0);
  CHECK(after->classes == before->classes);
  CHECK(after->cloud->width == after->cloud->size());
  CHECK(after->cloud->height == 1);
  CHECK(after->removed_instance.empty());  // the scan has no instance ids
  CHECK(after->info.at("removed_objects") == "box: 2 instances, " + std::to_string(box_points / 1000) + "," +
                                                 std::to_string(box_points % 1000 + 1000).substr(1) + " points");
  CHECK(metric(g, "rm", "boxes", "removed_instances") == 2);
  CHECK(metric(g, "rm", "boxes", "removed_points") == static_cast<double>(box_points));
  CHECK(metric(g, "rm", "boxes", "fill_points") == 0);
  CHECK(before->removed->empty());  // the input scene is not touched
}

TEST_CASE("instances= picks instances by id, and unknown or malformed ids are errors naming the scene", "[remove]") {
  TempDir t;
  auto path = write_scene(t, "boxes", scene_cloud({kBoxA, kBoxB}));
  auto g = run_graph(t, graph(path, p("object_class", "box") + p("instances", "2"), false));
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto before = g.get<Scene>("read", "scenes");
  auto after = g.get<Scene>("rm", "scene");
  std::size_t in_b = 0, in_a = 0;
  for (auto& q : *before->cloud)
    if (q.label == kBox) (inside_xy(kBoxB, q.x, q.y) ? in_b : in_a)++;
  CHECK(after->removed->size() == in_b);
  std::size_t from_a = 0;
  for (auto& q : *after->removed) from_a += !inside_xy(kBoxB, q.x, q.y);
  CHECK(from_a == 0);
  CHECK(count_label(*after->cloud, kBox) == in_a);
  CHECK(metric(g, "rm", "boxes", "removed_instances") == 1);
  CHECK(after->info.at("removed_objects").find("(ids 2)") != std::string::npos);

  auto bad = run_graph(t, graph(path, p("object_class", "box") + p("instances", "2, 5,7"), false));
  INFO(bad.res.error);
  CHECK_FALSE(bad.res.ok);
  CHECK(bad.res.error.find("scene 'boxes'") != std::string::npos);
  CHECK(bad.res.error.find("no instance 5, 7 of class 'box'") != std::string::npos);
  CHECK(bad.res.error.find("its instances are 1, 2") != std::string::npos);
  auto word = run_graph(t, graph(path, p("object_class", "box") + p("instances", "two"), false));
  CHECK_FALSE(word.res.ok);
  CHECK(word.res.error.find("'two' is not an instance id") != std::string::npos);
}

TEST_CASE("an empty object_class passes the scene through, an absent class warns and passes it through", "[remove]") {
  TempDir t;
  auto path = write_scene(t, "boxes", scene_cloud({kBoxA, kBoxB}));
  for (std::string cls : {"", "chair"}) {
    auto g = run_graph(t, graph(path, p("object_class", cls), false));
    INFO(cls << ": " << g.res.error << g.log);
    REQUIRE(g.res.ok);
    auto before = g.get<Scene>("read", "scenes");
    auto after = g.get<Scene>("rm", "scene");
    REQUIRE(after->cloud->size() == before->cloud->size());
    bool same = true;
    for (std::size_t k = 0; k < before->cloud->size(); ++k) {
      auto &a = (*before->cloud)[k], &b = (*after->cloud)[k];
      same &= a.x == b.x && a.y == b.y && a.z == b.z && a.rgba == b.rgba && a.label == b.label;
    }
    CHECK(same);
    CHECK(after->removed->empty());
    CHECK(after->info.count("removed_objects") == 0);
    CHECK((g.log.find("scene 'boxes' has no points of class 'chair'") != std::string::npos) == (cls == "chair"));
  }
}

TEST_CASE("candidates near removed points are the positives, as before the removal", "[remove]") {
  TempDir t;
  auto path = write_scene(t, "boxes", scene_cloud({kBoxA, kBoxB}));
  const std::string cand = p("object_class", "box") + p("step", "0.05") + p("positive_radius", "0.06");
  auto g = run_graph(t, graph(path, p("object_class", "box"), true,
                              "<node id=\"before\" stage=\"scene.candidates\">" + cand +
                                  "<input port=\"scene\" from=\"world.scene\"/></node>\n"
                                  "<node id=\"after\" stage=\"scene.candidates\">" + cand +
                                  "<input port=\"scene\" from=\"rm.scene\"/></node>\n"));
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto scene = g.get<Scene>("rm", "scene");
  auto before = g.get<Candidates>("before", "candidates");
  auto after = g.get<Candidates>("after", "candidates");
  REQUIRE(after->label.size() == after->points.size());
  // Brute force: positive iff a removed box point lies within r.
  const double r = 0.06;
  std::size_t expect = 0, agree = 0, pos = 0;
  for (std::size_t k = 0; k < after->points.size(); ++k) {
    double best = 1e9;
    for (auto& q : *scene->removed) {
      double ex = q.x - after->points[k][0], ey = q.y - after->points[k][1], ez = q.z - after->points[k][2];
      best = std::min(best, ex * ex + ey * ey + ez * ez);
    }
    bool positive = best <= r * r;
    expect += positive;
    pos += after->label[k] == 1;
    agree += positive == (after->label[k] == 1);
  }
  CHECK(expect > 20);
  CHECK(pos == expect);
  CHECK(agree == after->points.size());
  CHECK(metric(g, "after", "boxes", "positives") == static_cast<double>(expect));
  CHECK(g.log.find("every candidate is negative") == std::string::npos);
  // The same lattice cell has the same label with the object in the scan or removed; the
  // removal only frees cells (where the box stood), so there are more candidates after.
  std::map<Key3, int8_t> lab;
  for (std::size_t k = 0; k < before->points.size(); ++k)
    lab[{std::lround(before->points[k][0] * 1e3), std::lround(before->points[k][1] * 1e3), std::lround(before->points[k][2] * 1e3)}] =
        before->label[k];
  std::size_t common = 0, same = 0;
  for (std::size_t k = 0; k < after->points.size(); ++k) {
    auto it = lab.find({std::lround(after->points[k][0] * 1e3), std::lround(after->points[k][1] * 1e3), std::lround(after->points[k][2] * 1e3)});
    if (it == lab.end()) continue;
    ++common;
    same += it->second == after->label[k];
  }
  CHECK(common == before->points.size());
  CHECK(same == common);
  CHECK(after->points.size() > before->points.size());
}

TEST_CASE("fill patches the floor under a removed box with floor-like points", "[remove]") {
  TempDir t;
  auto path = write_scene(t, "onebox", scene_cloud({kBoxA}));
  auto g = run_graph(t, graph(path, p("object_class", "box") + p("fill", "true"), true));
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("rm", "scene");
  auto world = g.get<Scene>("world", "scene");
  const double n_fill = metric(g, "rm", "onebox", "fill_points");
  // The hole is the 11 x 11 floor points under the 10 cm box; the fill should cover it, not more.
  CHECK(n_fill >= 100);
  CHECK(n_fill <= 170);
  CHECK(s->cloud->size() == world->cloud->size() - count_label(*world->cloud, kBox) + static_cast<std::size_t>(n_fill));
  CHECK(count_label(*s->cloud, kBox) == 0);
  // Fill points are the last ones: floor label and colour, at z = 0.
  std::vector<std::array<double, 3>> fillp;
  for (std::size_t k = s->cloud->size() - static_cast<std::size_t>(n_fill); k < s->cloud->size(); ++k) {
    auto& q = (*s->cloud)[k];
    CHECK(q.label == kFloor);
    CHECK((q.rgba & 0xffffff) == kFloorRgb);
    CHECK(std::fabs(q.z) < 0.005);
    fillp.push_back({q.x, q.y, q.z});
  }
  // No hole is left: every floor-grid place under the box has a point at floor height near it.
  std::size_t holes = 0;
  for (int i = 20; i <= 30; ++i)
    for (int j = 20; j <= 30; ++j) {
      double best = 1e9;
      for (auto& q : *s->cloud)
        if (std::fabs(q.z) < 0.005) best = std::min(best, std::hypot(q.x - i * 0.01, q.y - j * 0.01));
      holes += best > 0.005;
    }
  CHECK(holes == 0);
  // Its spacing is the floor's (1 cm): median nearest neighbour among the fill points.
  std::vector<double> nn;
  for (std::size_t a = 0; a < fillp.size(); ++a) {
    double best = 1e9;
    for (std::size_t b = 0; b < fillp.size(); ++b)
      if (a != b) best = std::min(best, std::hypot(fillp[a][0] - fillp[b][0], fillp[a][1] - fillp[b][1]));
    nn.push_back(best);
  }
  std::nth_element(nn.begin(), nn.begin() + nn.size() / 2, nn.end());
  CHECK(nn[nn.size() / 2] == Approx(0.01).margin(0.002));
  CHECK(s->info.at("removed_objects").find("; fill ") != std::string::npos);
}

TEST_CASE("fill_jitter: the patch takes the floor's own noise and leaves the grid, the same on every run", "[remove]") {
  // A floor with 2 mm of height noise (a deterministic pattern), a box on it.
  Cloud c = scene_cloud({kBoxA});
  std::vector<float> floor_z;
  for (std::size_t k = 0; k < c.size(); ++k)
    if (c[k].label == kFloor) {
      c[k].z = 0.002f * std::sin(static_cast<float>(k) * 12.9898f);
      floor_z.push_back(c[k].z);
    }
  auto fill_of = [&](bool jitter) {
    DirectContext ctx;
    ctx.params["fill_jitter"] = ParamValue(jitter ? "true" : "false", jitter);
    auto out = remove_direct(scene_of(c), "box", "", true, ctx);
    const auto n = static_cast<std::size_t>(ctx.metrics.at("fill_points"));
    REQUIRE(n > 50);
    Cloud f;
    for (std::size_t k = out->cloud->size() - n; k < out->cloud->size(); ++k) f.push_back((*out->cloud)[k]);
    return f;
  };
  auto grid = fill_of(false), jit = fill_of(true), again = fill_of(true);
  REQUIRE(grid.size() == jit.size());  // the same cells, moved
  auto spread = [](const Cloud& f) {
    double m = 0, v = 0;
    for (auto& q : f) m += q.z;
    m /= f.size();
    for (auto& q : f) v += (q.z - m) * (q.z - m);
    return std::sqrt(v / (f.size() - 1));
  };
  double floor_sd = 0, floor_m = 0;
  for (float z : floor_z) floor_m += z;
  floor_m /= floor_z.size();
  for (float z : floor_z) floor_sd += (z - floor_m) * (z - floor_m);
  floor_sd = std::sqrt(floor_sd / (floor_z.size() - 1));
  CHECK(spread(grid) == Approx(0).margin(1e-7));  // the plain fill: one height
  CHECK(spread(jit) > 0.5 * floor_sd);             // the jittered fill: about the floor's spread
  CHECK(spread(jit) < 2.0 * floor_sd);
  // Off the 1 cm grid, but each point within its own cell.
  std::size_t off = 0;
  for (std::size_t k = 0; k < jit.size(); ++k) {
    off += std::fabs(jit[k].x - grid[k].x) > 1e-4f;
    CHECK(std::fabs(jit[k].x - grid[k].x) <= 0.005f + 1e-6f);
    CHECK(std::fabs(jit[k].y - grid[k].y) <= 0.005f + 1e-6f);
    CHECK(jit[k].label == kFloor);
  }
  CHECK(off > jit.size() / 2);
  for (std::size_t k = 0; k < jit.size(); ++k) CHECK(jit[k].z == again[k].z);  // no seed, no drift
}

TEST_CASE("fill needs the world frame and skips a floating object with a warning", "[remove][bad-input]") {
  TempDir t;
  auto path = write_scene(t, "onebox", scene_cloud({kBoxA}));
  auto g = run_graph(t, graph(path, p("object_class", "box") + p("fill", "true"), false));
  INFO(g.res.error);
  CHECK_FALSE(g.res.ok);
  CHECK(g.res.error.find("scene 'onebox' is not in the world frame") != std::string::npos);
  CHECK(g.res.error.find("scene.transform") != std::string::npos);

  Box high{{0.4f, 0.4f, 0.3f}, {0.5f, 0.5f, 0.4f}};  // 30 cm above the floor, nothing under it
  auto fpath = write_scene(t, "floating", scene_cloud({high}, true));
  auto f = run_graph(t, graph(fpath, p("object_class", "box") + p("fill", "true"), true));
  INFO(f.res.error << f.log);
  REQUIRE(f.res.ok);
  CHECK(f.log.find("scene 'floating': instance 1 of class 'box' has no support surface") != std::string::npos);
  CHECK(metric(f, "rm", "floating", "fill_points") == 0);
  CHECK(metric(f, "rm", "floating", "removed_instances") == 1);
}

TEST_CASE("instance ids stay aligned with cloud and removed points", "[remove]") {
  auto base = scene_of(scene_cloud({kBoxA, kBoxB}));
  // The scan's own ids: box A is object 7, box B object 9, the rest none.
  base->instance.resize(base->cloud->size());
  for (std::size_t k = 0; k < base->cloud->size(); ++k) {
    auto& q = (*base->cloud)[k];
    base->instance[k] = q.label != kBox ? 0 : inside_xy(kBoxA, q.x, q.y) ? 7 : 9;
  }
  SECTION("the scan has instance ids") {
    DirectContext ctx;
    auto s = remove_direct(base, "box", "2", true, ctx);
    REQUIRE(s->instance.size() == s->cloud->size());
    REQUIRE(s->removed_instance.size() == s->removed->size());
    std::size_t wrong = 0;
    for (std::size_t k = 0; k < s->cloud->size(); ++k)  // fill points too: 0
      wrong += s->instance[k] != ((*s->cloud)[k].label == kBox ? 7u : 0u);
    for (auto id : s->removed_instance) wrong += id != 9;
    CHECK(wrong == 0);
    CHECK(ctx.metrics.at("fill_points") > 0);
    // The removed box is still an instance of the scene, now a removed one.
    auto again = instances::of_class(*s, "box");
    REQUIRE(again.size() == 2);
    CHECK_FALSE(again[0].removed);
    CHECK(again[1].removed);
    // Removing it again is a warning, not a second copy.
    DirectContext ctx2;
    auto s2 = remove_direct(s, "box", "2", false, ctx2);
    CHECK(s2->removed->size() == s->removed->size());
    REQUIRE(ctx2.warnings.size() == 1);
    CHECK(ctx2.warnings[0].find("instance 2 of class 'box' was removed already") != std::string::npos);
  }
  SECTION("no instance ids, but removed points that carry some") {
    auto s0 = std::make_shared<Scene>(*base);
    s0->instance.clear();
    s0->removed.reset(new Cloud);
    for (int k = 0; k < 20; ++k) s0->removed->push_back(pt(0.9f, 0.1f + k * 0.001f, 0.05f, kBoxRgb, kBox));
    s0->removed_instance.assign(20, 5);
    DirectContext ctx;
    auto s = remove_direct(s0, "box", "", false, ctx);
    REQUIRE(s->removed_instance.size() == s->removed->size());
    CHECK(s->instance.empty());
    std::set<uint32_t> ids(s->removed_instance.begin() + 20, s->removed_instance.end());
    CHECK(ids == std::set<uint32_t>{6, 7});  // numbered above the old object's 5
    CHECK(instances::of_class(*s, "box").size() == 3);
  }
  SECTION("no instance ids anywhere") {
    auto s0 = std::make_shared<Scene>(*base);
    s0->instance.clear();
    DirectContext ctx;
    auto s = remove_direct(s0, "box", "1", false, ctx);
    CHECK(s->removed_instance.empty());
    CHECK(s->instance.empty());
  }
}

TEST_CASE("mOSD test3: every object removed, the table filled, candidates labelled as before", "[remove][data]") {
  TempDir t;
  std::string g_text = R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + shared_data("mosd/test3.pcd") +
                       R"("/><param name="labels" value="mosd"/></node>
  <node id="world" stage="scene.transform"><param name="reference" value="support"/><input port="scene" from="read.scenes"/></node>
  <node id="rm" stage="scene.remove_objects"><param name="object_class" value="object"/><param name="fill" value="true"/>
    <input port="scene" from="world.scene"/></node>
  <node id="before" stage="scene.candidates"><param name="object_class" value="object"/><input port="scene" from="world.scene"/></node>
  <node id="after" stage="scene.candidates"><param name="object_class" value="object"/><input port="scene" from="rm.scene"/></node>
</graph>)";
  auto g = run_graph(t, g_text);
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto world = g.get<Scene>("world", "scene");
  auto s = g.get<Scene>("rm", "scene");
  // The objects are the highest points of a tabletop scan; the lattice still reaches where
  // they stood, the cells they occupied are free now, and every common cell keeps its label.
  auto before = g.get<Candidates>("before", "candidates");
  auto after = g.get<Candidates>("after", "candidates");
  std::map<Key3, int8_t> lab;
  auto key = [](const std::array<float, 3>& q) { return Key3{std::lround(q[0] * 1e3), std::lround(q[1] * 1e3), std::lround(q[2] * 1e3)}; };
  for (std::size_t k = 0; k < before->points.size(); ++k) lab[key(before->points[k])] = before->label[k];
  std::size_t common = 0, same = 0, pos_after = 0, pos_before = 0;
  for (auto l : before->label) pos_before += l == 1;
  for (std::size_t k = 0; k < after->points.size(); ++k) {
    pos_after += after->label[k] == 1;
    auto it = lab.find(key(after->points[k]));
    if (it == lab.end()) continue;
    ++common;
    same += it->second == after->label[k];
  }
  CHECK(pos_before > 0);
  CHECK(common == before->points.size());
  CHECK(same == common);
  CHECK(pos_after > pos_before);
  std::size_t objects = 0;
  for (auto& q : *world->cloud) objects += q.label >= 20;
  REQUIRE(objects > 1000);
  CHECK(s->removed->size() == objects);
  std::size_t stray = 0;
  for (auto& q : *s->removed) stray += q.label < 20;
  for (auto& q : *s->cloud) stray += q.label >= 20;
  CHECK(stray == 0);
  CHECK(s->classes == world->classes);
  CHECK(metric(g, "rm", "test3", "removed_instances") >= 2);
  const auto n_fill = static_cast<std::size_t>(metric(g, "rm", "test3", "fill_points"));
  CHECK(n_fill > 100);
  CHECK(s->cloud->size() == world->cloud->size() - objects + n_fill);
  // The fill is table: table labels, at the table's height (z = 0 after the transform).
  std::size_t off = 0, not_table = 0;
  for (std::size_t k = s->cloud->size() - n_fill; k < s->cloud->size(); ++k) {
    auto& q = (*s->cloud)[k];
    not_table += q.label < 1 || q.label > 9;
    off += std::fabs(q.z) > 0.01;
  }
  CHECK(not_table == 0);
  CHECK(off == 0);
}

TEST_CASE("a transform after the removal moves removed points with the cloud", "[remove][data]") {
  TempDir t;
  std::string g_text = R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + shared_data("mosd/test3.pcd") +
                       R"("/><param name="labels" value="mosd"/></node>
  <node id="rm" stage="scene.remove_objects"><param name="object_class" value="object"/><input port="scene" from="read.scenes"/></node>
  <node id="world" stage="scene.transform"><param name="reference" value="support"/><input port="scene" from="rm.scene"/></node>
</graph>)";
  auto g = run_graph(t, g_text);
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto sensor = g.get<Scene>("rm", "scene");
  auto world = g.get<Scene>("world", "scene");
  REQUIRE(world->removed->size() == sensor->removed->size());
  REQUIRE(sensor->removed->size() > 1000);
  // Nearest remaining neighbour of removed points: a rigid motion of both keeps the distance.
  pcl::KdTreeFLANN<pcl::PointXYZRGBL> ts, tw;
  ts.setInputCloud(sensor->cloud);
  tw.setInputCloud(world->cloud);
  auto nearest = [](const pcl::KdTreeFLANN<pcl::PointXYZRGBL>& tree, const pcl::PointXYZRGBL& q) {
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    tree.nearestKSearch(q, 1, idx, d2);
    return std::sqrt(static_cast<double>(d2[0]));
  };
  std::size_t checked = 0, moved = 0;
  for (std::size_t k = 0; k < sensor->removed->size(); k += 257) {
    double a = nearest(ts, (*sensor->removed)[k]), b = nearest(tw, (*world->removed)[k]);
    CHECK(b == Approx(a).margin(1e-4));
    moved += std::fabs((*sensor->removed)[k].z - (*world->removed)[k].z) > 0.1;
    ++checked;
  }
  CHECK(checked > 5);
  CHECK(moved == checked);  // the transform did act on them
  // In the world frame the objects stand on the table (z = 0), above it.
  std::vector<float> z;
  for (auto& q : *world->removed) z.push_back(q.z);
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  CHECK(z[z.size() / 2] > 0.02);
}

TEST_CASE("scene.objects keeps a class's points, removed ones included, and the same instances as the whole scene",
          "[remove]") {
  TempDir t;
  auto path = write_scene(t, "boxes", scene_cloud({kBoxA, kBoxB}));
  // Box 1 taken out, box 2 left in the cloud: the evaluator's instances are both.
  auto g = run_graph(t, graph(path, p("object_class", "box") + p("instances", "1"), false,
                              "<node id=\"obj\" stage=\"scene.objects\">" + p("classes", "box, wall") +
                                  "<input port=\"scene\" from=\"rm.scene\"/></node>\n"));
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto whole = g.get<Scene>("rm", "scene");
  auto objects = g.get<Scene>("obj", "objects");
  REQUIRE(whole);
  REQUIRE(objects);
  CHECK(objects->cloud->size() == count_label(*whole->cloud, kBox) + count_label(*whole->cloud, kWall));
  CHECK(count_label(*objects->cloud, kFloor) == 0);
  CHECK(keys_of(*objects->cloud, kBox) == keys_of(*whole->cloud, kBox));
  CHECK(keys_of(*objects->removed, kBox) == keys_of(*whole->removed, kBox));
  CHECK(objects->removed->size() == whole->removed->size());
  CHECK(objects->classes == whole->classes);
  CHECK(objects->id == whole->id);
  CHECK(objects->world_frame == whole->world_frame);
  auto a = instances::of_class(*whole, "box"), b = instances::of_class(*objects, "box");
  REQUIRE(a.size() == 2);
  REQUIRE(b.size() == a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].removed == b[i].removed);
    CHECK(a[i].points == b[i].points);
  }
  CHECK(objects->cloud->size() < whole->cloud->size() / 2);  // the floor (most of the scene) is gone
}

TEST_CASE("scene.read reads each file when first used, and a scene added to the folder leaves the others' keys",
          "[remove][cache]") {
  TempDir t;
  fs::create_directories(t / "scans");
  auto add = [&](const std::string& name, const std::vector<Box>& boxes) {
    REQUIRE(pcl::io::savePCDFileBinary(t / ("scans/" + name + ".pcd"), scene_cloud(boxes)) == 0);
    t.file("scans/" + name + ".txt", "label 1 floor\nlabel 2 box\nlabel 3 wall\n");
  };
  add("a", {kBoxA});
  add("b", {kBoxB});
  auto file = t.file("g.xml", "<graph>\n<node id=\"read\" stage=\"scene.read\">" + p("path", t / "scans") +
                                  "</node>\n<node id=\"obj\" stage=\"scene.objects\">" + p("classes", "box") +
                                  "<input port=\"scene\" from=\"read.scenes\"/></node>\n</graph>\n");
  auto go = [&](const std::string& out, bool stream) {
    auto planned = plan_file(file, {}, stage_registry());
    REQUIRE(planned.ok);
    RunOptions opt;
    opt.out_dir = t / out;
    opt.cache_dir = t / (stream ? "cache" : "cache_whole");
    opt.stream = stream;
    opt.progress = 0;
    std::ostringstream log;
    opt.log = &log;
    auto res = run_plan(planned.plan, opt);
    INFO(log.str() << res.error);
    REQUIRE(res.ok);
    return std::make_pair(log.str(), read_json(res.out_dir + "/manifest.json"));
  };
  auto first = go("first", true);
  CHECK(first.first.find("read: listed 2 scenes; each is read when first used") != std::string::npos);
  auto whole = go("whole", false);  // node after node: read at once, as before
  CHECK(whole.first.find("read 2 scenes") != std::string::npos);
  CHECK(node_of(first.second, "obj")["metrics"] == node_of(whole.second, "obj")["metrics"]);
  add("c", {kBoxA, kBoxB});
  auto again = go("again", true);
  INFO(again.first);
  CHECK(again.first.find("obj: 2 of 3 scenes from the cache") != std::string::npos);
  CHECK(node_of(again.second, "obj")["metrics"]["c"]["points"].get<double>() >
        node_of(again.second, "obj")["metrics"]["a"]["points"].get<double>());
}
