// features.geometry: every column against brute force and the analytic surfaces of a
// hand-made room (floor, wall, box), bit-identical results on 1 and 2 threads, the bad
// inputs it refuses, and the detection effect on a real tabletop scan.
#include <cmath>
#include <cstring>

#include <catch2/catch.hpp>
#include <pcl/io/pcd_io.h>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"

using namespace ctx3d;

namespace {

// Floor z = 0 over [0, 2] x [0, 2], wall x = 0 (z up to 1 m), and a 20 cm box on the floor
// over [1.1, 1.3] x [0.9, 1.1]; 1 cm grids. The box's footprint is left out of the floor.
constexpr float kBox[3][2] = {{1.1f, 1.3f}, {0.9f, 1.1f}, {0.0f, 0.2f}};

pcl::PointCloud<pcl::PointXYZ> room(bool with_wall = true, bool with_box = true, bool with_patch = false) {
  pcl::PointCloud<pcl::PointXYZ> c;
  auto g = [](int i) { return static_cast<float>(i * 0.01); };
  auto in_box_xy = [](float x, float y) { return x > 1.105f && x < 1.295f && y > 0.905f && y < 1.095f; };
  for (int i = with_wall ? 1 : 0; i <= 200; ++i)
    for (int j = 0; j <= 200; ++j)
      if (!with_box || !in_box_xy(g(i), g(j))) c.push_back({g(i), g(j), 0.f});
  if (with_wall)
    for (int j = 0; j <= 200; ++j)
      for (int k = 0; k <= 100; ++k) c.push_back({0.f, g(j), g(k)});
  if (with_box) {
    for (int i = 110; i <= 130; ++i)
      for (int j = 90; j <= 110; ++j) c.push_back({g(i), g(j), 0.2f});  // top
    for (int k = 1; k < 20; ++k) {
      for (int i = 110; i <= 130; ++i) {
        c.push_back({g(i), 0.9f, g(k)});
        c.push_back({g(i), 1.1f, g(k)});
      }
      for (int j = 91; j < 110; ++j) {
        c.push_back({1.1f, g(j), g(k)});
        c.push_back({1.3f, g(j), g(k)});
      }
    }
  }
  if (with_patch)  // a small horizontal patch 1 m up (only so the candidate lattice gets height)
    for (int i = 196; i <= 200; ++i)
      for (int j = 196; j <= 200; ++j) c.push_back({g(i), g(j), 1.f});
  c.width = static_cast<uint32_t>(c.size());
  c.height = 1;
  c.is_dense = true;
  return c;
}

// read -> transform (identity VIEWPOINT: the file is already in the world frame) -> normals,
// candidates -> geometry.
std::string graph(const std::string& path, const std::string& geo_params = "", const std::string& pose = "viewpoint",
                  const std::string& normals_from = "world.scene") {
  return R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + path + R"("/></node>
  <node id="world" stage="scene.transform"><param name="pose" value=")" + pose + R"("/><input port="scene" from="read.scenes"/></node>
  <node id="normals" stage="scene.normals"><param name="radius" value="0.03"/><input port="scene" from=")" + normals_from + R"("/></node>
  <node id="candidates" stage="scene.candidates"><param name="object_size" value="0.2"/><input port="scene" from="world.scene"/></node>
  <node id="geo" stage="features.geometry">
    <param name="object_size" value="0.2"/>)" + geo_params + R"(
    <input port="scene" from="world.scene"/>
    <input port="normals" from="normals.normals"/>
    <input port="candidates" from="candidates.candidates"/>
  </node>
</graph>)";
}

// Distance from q to the axis-aligned box's surface points with z > zmin (q outside the box).
double box_distance(const std::array<float, 3>& q, double zmin = 0) {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    double lo = k == 2 ? std::max<double>(kBox[2][0], zmin) : kBox[k][0], hi = kBox[k][1];
    double e = q[k] < lo ? lo - q[k] : q[k] > hi ? q[k] - hi : 0;
    d2 += e * e;
  }
  return std::sqrt(d2);
}

struct Brute {
  double off = 1e9, vert = 1e9, horz = 1e9, any = 1e9, below = 1e9;
  std::size_t count = 0;
};

Brute brute(const Scene& s, const Normals& n, const std::array<float, 3>& q, double radius, double below_radius = 0.1025) {
  Brute b;
  for (std::size_t i = 0; i < s.cloud->size(); ++i) {
    const auto& p = (*s.cloud)[i];
    double dx = p.x - q[0], dy = p.y - q[1], dz = p.z - q[2];
    double d2 = dx * dx + dy * dy + dz * dz, d = std::sqrt(d2);
    b.any = std::min(b.any, d);
    if (p.z > 0.02) b.off = std::min(b.off, d);
    double nz = std::fabs((*n.normals)[i].normal_z);
    if (std::isfinite(nz) && nz < 0.3) b.vert = std::min(b.vert, d);
    if (std::isfinite(nz) && nz > 0.9) {
      b.horz = std::min(b.horz, d);
      if (p.z < q[2] && dx * dx + dy * dy <= below_radius * below_radius) b.below = std::min(b.below, -dz);
    }
    if (d2 < radius * radius) ++b.count;
  }
  return b;
}

long find_candidate(const Candidates& c, float x, float y, float z) {
  for (std::size_t k = 0; k < c.points.size(); ++k)
    if (std::fabs(c.points[k][0] - x) < 1e-4 && std::fabs(c.points[k][1] - y) < 1e-4 && std::fabs(c.points[k][2] - z) < 1e-4)
      return static_cast<long>(k);
  return -1;
}

std::string save_room(const TempDir& t, const std::string& name, const pcl::PointCloud<pcl::PointXYZ>& c) {
  auto path = t / name;
  REQUIRE(pcl::io::savePCDFileBinary(path, c) == 0);
  return path;
}

}  // namespace

TEST_CASE("every column matches brute force and the analytic room", "[stages][geometry]") {
  TempDir t;
  auto path = save_room(t, "room.pcd", room());
  // A count radius no grid distance equals (r^2 between multiples of 1e-4), so ties cannot flip the count.
  const double radius = 0.1025;
  // The same for the radius of 'below' (horizontal distances between multiples of 1 cm).
  auto g = run_graph(t, graph(path, "<param name=\"count_radius\" value=\"0.1025\"/><param name=\"below_radius\" value=\"0.1025\"/>"));
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("world", "scene");
  auto n = g.get<Normals>("normals", "normals");
  auto c = g.get<Candidates>("candidates", "candidates");
  auto x = g.get<Samples>("geo", "geometry");
  REQUIRE(x);
  REQUIRE(s->world_frame);
  REQUIRE(c->points.size() > 1000);
  REQUIRE(x->dim == 8);
  REQUIRE(x->rows() == c->points.size());
  const char* names[] = {"height", "proximity", "vertical", "horizontal", "free", "count", "below", "extent"};
  REQUIRE(x->blocks.size() == 8);
  for (uint32_t k = 0; k < 8; ++k) {
    CHECK(x->blocks[k].name == names[k]);
    CHECK(x->blocks[k].offset == k);
    CHECK(x->blocks[k].width == 1);
  }
  CHECK(x->scene_ids == std::vector<std::string>{"room"});
  for (std::size_t r = 0; r < x->rows(); ++r) {
    CHECK(x->candidate[r] == r);
    CHECK(x->qpoint[r] == 0);
    CHECK(x->scene[r] == 0);
    CHECK(x->y[r] == 0);  // unlabelled candidates
  }

  // Brute force over the scene points, with the normals the stage saw: every 5th candidate.
  const double cap = 2.0;  // 10 x object_size
  std::size_t checked = 0, below_found = 0;
  for (std::size_t r = 0; r < x->rows(); r += 5, ++checked) {
    auto b = brute(*s, *n, c->points[r], radius);
    const float* v = x->row(r);
    INFO("candidate " << r << " at " << c->points[r][0] << " " << c->points[r][1] << " " << c->points[r][2]);
    CHECK(v[0] == c->points[r][2]);
    CHECK(v[1] == Approx(std::min(b.off, cap)).margin(1e-5));
    CHECK(v[2] == Approx(std::min(b.vert, cap)).margin(1e-5));
    CHECK(v[3] == Approx(std::min(b.horz, cap)).margin(1e-5));
    CHECK(v[4] == Approx(std::min(b.any, cap)).margin(1e-5));
    CHECK(v[5] == Approx(std::log1p(static_cast<double>(b.count))).margin(1e-6));
    CHECK(v[6] == Approx(std::min(b.below, cap)).margin(1e-5));
    CHECK((v[7] == 0.f) == !(b.below < cap));  // 'extent' is 0 exactly when nothing lies beneath
    below_found += b.below < cap;
  }
  CHECK(below_found > 100);
  CHECK(checked > 200);

  // Analytic surfaces, within the 1 cm grid (nearest grid point at most 0.71 cm off).
  const double tol = 0.0075;
  struct Case { float x, y, z; double height, proximity, vertical, horizontal, free; };
  std::vector<Case> cases;
  {
    // 0.5 m from the wall, 0.3 m above the floor, away from the box.
    std::array<float, 3> q{0.5f, 0.5f, 0.3f};
    double box = box_distance(q);
    cases.push_back({q[0], q[1], q[2], 0.3, std::min(0.5, box), 0.5, 0.3, 0.3});
  }
  {
    // In front of the box's x = 1.1 face, 0.1 m above the floor: the box side is nearest.
    std::array<float, 3> q{0.9f, 1.0f, 0.1f};
    cases.push_back({q[0], q[1], q[2], 0.1, 0.2, 0.2, 0.1, 0.1});
  }
  {
    // 0.2 m above the box top: its top is the nearest raised and horizontal point.
    std::array<float, 3> q{1.2f, 1.0f, 0.4f};
    cases.push_back({q[0], q[1], q[2], 0.4, 0.2, -1, 0.2, 0.2});
  }
  {
    // Behind the box, low: its x = 1.3 face (0.5 m) is nearer than the wall (1.8 m).
    std::array<float, 3> q{1.8f, 1.0f, 0.1f};
    cases.push_back({q[0], q[1], q[2], 0.1, 0.5, 0.5, 0.1, 0.1});
  }
  {
    // High, near the far corner: the box's top corner is the nearest raised point, the
    // floor 0.9 m below the nearest of any kind (vertical: the corner's normals tilt, so
    // only the brute force above checks it).
    std::array<float, 3> q{1.8f, 1.8f, 0.9f};
    cases.push_back({q[0], q[1], q[2], 0.9, box_distance(q), -1, 0.9, 0.9});
  }
  for (auto& k : cases) {
    long r = find_candidate(*c, k.x, k.y, k.z);
    INFO("candidate at " << k.x << " " << k.y << " " << k.z);
    REQUIRE(r >= 0);
    const float* v = x->row(static_cast<std::size_t>(r));
    CHECK(v[0] == Approx(k.height).margin(1e-6));
    CHECK(v[1] == Approx(k.proximity).margin(tol));
    if (k.vertical >= 0) CHECK(v[2] == Approx(k.vertical).margin(tol));
    CHECK(v[3] == Approx(k.horizontal).margin(tol));
    CHECK(v[4] == Approx(k.free).margin(tol));
  }
  // 'below': the floor under open cells, the box top under the cell above it.
  for (auto& k : std::vector<std::array<float, 4>>{{0.5f, 0.5f, 0.3f, 0.3f}, {0.9f, 1.0f, 0.1f, 0.1f},
                                                    {1.2f, 1.0f, 0.4f, 0.2f}, {1.8f, 1.0f, 0.1f, 0.1f}}) {
    INFO("candidate at " << k[0] << " " << k[1] << " " << k[2]);
    long r = find_candidate(*c, k[0], k[1], k[2]);
    REQUIRE(r >= 0);
    CHECK(x->row(static_cast<std::size_t>(r))[6] == Approx(k[3]).margin(1e-5));
  }
  // 'extent': log(1 + area) of the surface beneath, counted in cells of d / 4 = 5 cm. The
  // box top (0.2 m square; its edge rows' normals tilt, so they are not horizontal) covers
  // 3-6 cells a side, the floor (2 m square less the box) 39-41.
  for (auto& k : std::vector<std::array<float, 3>>{{0.5f, 0.5f, 0.3f}, {0.9f, 1.0f, 0.1f}, {1.8f, 1.0f, 0.1f}, {1.8f, 1.8f, 0.9f}}) {
    INFO("over the floor at " << k[0] << " " << k[1] << " " << k[2]);
    const float e = x->row(static_cast<std::size_t>(find_candidate(*c, k[0], k[1], k[2])))[7];
    CHECK(e >= std::log1p(39.0 * 39 * 0.0025) - 1e-6);
    CHECK(e <= std::log1p(41.0 * 41 * 0.0025) + 1e-6);
  }
  {
    const float e = x->row(static_cast<std::size_t>(find_candidate(*c, 1.2f, 1.0f, 0.4f)))[7];
    CHECK(e >= std::log1p(3.0 * 3 * 0.0025) - 1e-6);
    CHECK(e <= std::log1p(6.0 * 6 * 0.0025) + 1e-6);
  }
  // Above the box the nearest vertical points are its sides' upper rows (the edge normals
  // tilt): at least the analytic distance to the side planes, at most a few cm more.
  {
    long r = find_candidate(*c, 1.2f, 1.0f, 0.4f);
    double side = std::sqrt(0.1 * 0.1 + 0.2 * 0.2);
    CHECK(x->row(static_cast<std::size_t>(r))[2] >= side - tol);
    CHECK(x->row(static_cast<std::size_t>(r))[2] <= side + 0.04);
  }
  // The count: 0.3 m up in the open, no point within 0.1025 m; beside the box, part of the floor.
  CHECK(x->row(static_cast<std::size_t>(find_candidate(*c, 0.5f, 0.5f, 0.3f)))[5] == 0.f);
  CHECK(x->row(static_cast<std::size_t>(find_candidate(*c, 0.5f, 0.5f, 0.1f)))[5] ==
        Approx(std::log1p(static_cast<double>(brute(*s, *n, {0.5f, 0.5f, 0.1f}, radius).count))).margin(1e-6));
  CHECK(x->row(static_cast<std::size_t>(find_candidate(*c, 0.5f, 0.5f, 0.1f)))[5] > std::log(2.0));
}

TEST_CASE("distances are capped at max_distance and with no wall every vertical is the cap", "[stages][geometry]") {
  TempDir t;
  auto cloud = room(false, false, true);
  auto path = save_room(t, "floor.pcd", cloud);
  auto g = run_graph(t, graph(path, "<param name=\"max_distance\" value=\"0.25\"/>"));
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto c = g.get<Candidates>("candidates", "candidates");
  auto x = g.get<Samples>("geo", "geometry");
  REQUIRE(x->rows() == c->points.size());
  REQUIRE(x->rows() > 1000);
  std::size_t capped = 0;
  for (std::size_t r = 0; r < x->rows(); ++r) {
    const float* v = x->row(r);
    const auto& q = c->points[r];
    double patch = 1e9;  // the only raised points
    for (std::size_t i = cloud.size() - 25; i < cloud.size(); ++i)
      patch = std::min(patch, std::sqrt(std::pow(cloud[i].x - q[0], 2) + std::pow(cloud[i].y - q[1], 2) +
                                        std::pow(cloud[i].z - q[2], 2)));
    double z = q[2], nearest = std::min(z, patch), beneath = z;  // the floor, or the patch when it lies under q
    for (std::size_t i = cloud.size() - 25; i < cloud.size(); ++i)
      if (cloud[i].z < q[2] && std::pow(cloud[i].x - q[0], 2) + std::pow(cloud[i].y - q[1], 2) <= 0.1 * 0.1 + 1e-9)
        beneath = std::min(beneath, z - cloud[i].z);
    INFO("candidate " << r << " at " << q[0] << " " << q[1] << " " << z);
    CHECK(v[0] == Approx(z));
    CHECK(v[1] == Approx(std::min(patch, 0.25)).margin(1e-5));
    CHECK(v[2] == 0.25f);  // no vertical surface at all
    CHECK(v[3] == Approx(std::min(nearest, 0.25)).margin(1e-5));
    CHECK(v[4] == Approx(std::min(nearest, 0.25)).margin(1e-5));
    for (int k = 1; k < 5; ++k) CHECK(v[k] <= 0.25f);
    CHECK(v[6] == Approx(std::min(beneath, 0.25)).margin(1e-5));
    capped += v[4] == 0.25f;
  }
  CHECK(capped > 100);  // the cap is reached, not only approached
  auto m = read_json(g.res.out_dir + "/manifest.json");
  auto geo = node_of(m, "geo");
  INFO(geo.dump(2));
  CHECK(geo["warnings"].dump().find("no point on a vertical surface") != std::string::npos);
  CHECK(geo["metrics"]["floor"]["share_no_vertical"].get<double>() == 1.0);
  CHECK(geo["metrics"]["floor"]["vertical_points"].get<double>() == 0.0);
  CHECK(geo["metrics"]["floor"]["candidates"].get<double>() == static_cast<double>(x->rows()));
}

TEST_CASE("extent: a top whose points straddle a height step is one surface, apart from the floor", "[stages][geometry]") {
  // Floor z = 0 over [0, 2] x [0, 2]; a floating top 1.0 x 0.5 m at 0.6 m whose rows
  // alternate between 0.5995 and 0.6005 m, on both sides of the 0.03 m step boundary at 0.6;
  // three surfaces with the corner patch.
  pcl::PointCloud<pcl::PointXYZ> c;
  auto g = [](int i) { return static_cast<float>(i * 0.01); };
  for (int i = 0; i <= 200; ++i)
    for (int j = 0; j <= 200; ++j) c.push_back({g(i), g(j), 0.f});
  for (int i = 50; i <= 150; ++i)
    for (int j = 80; j <= 130; ++j) c.push_back({g(i), g(j), (i + j) % 2 ? 0.5995f : 0.6005f});
  for (int i = 196; i <= 200; ++i)  // a small patch 1 m up, so the candidate lattice reaches above the top
    for (int j = 196; j <= 200; ++j) c.push_back({g(i), g(j), 1.f});
  c.width = static_cast<uint32_t>(c.size());
  c.height = 1;
  c.is_dense = true;
  TempDir t;
  auto run = run_graph(t, graph(save_room(t, "top.pcd", c)));
  INFO(run.res.error << run.log);
  REQUIRE(run.res.ok);
  auto cand = run.get<Candidates>("candidates", "candidates");
  auto x = run.get<Samples>("geo", "geometry");
  // Cells of 5 cm: the top's horizontal points cover 18-21 x 8-11 of them (its edge rows'
  // normals may tilt), so 0.36-0.58 m^2 counted once; counted per height step it would be twice.
  std::size_t on_top = 0, on_floor = 0;
  for (std::size_t r = 0; r < x->rows(); ++r) {
    const auto& q = cand->points[r];
    const float e = x->row(r)[7];
    if (q[0] > 0.6f && q[0] < 1.4f && q[1] > 0.9f && q[1] < 1.2f && q[2] > 0.61f && q[2] < 0.9f) {
      INFO("above the top at " << q[0] << " " << q[1] << " " << q[2]);
      CHECK(e >= std::log1p(18.0 * 8 * 0.0025) - 1e-6);
      CHECK(e <= std::log1p(21.0 * 11 * 0.0025) + 1e-6);
      ++on_top;
    } else if ((q[0] < 0.4f || q[0] > 1.6f) && q[2] > 0.05f && q[2] < 0.5f) {
      INFO("over the open floor at " << q[0] << " " << q[1] << " " << q[2]);
      CHECK(e >= std::log1p(3.5));
      ++on_floor;
    }
  }
  CHECK(on_top >= 4);
  CHECK(on_floor >= 10);
  CHECK(node_of(read_json(run.res.out_dir + "/manifest.json"), "geo")["metrics"]["top"]["horizontal_patches"].get<double>() == 3.0);
}

TEST_CASE("the same bits on 1 and 2 threads and for any chunk size", "[stages][geometry]") {
  TempDir t;
  auto path = save_room(t, "room.pcd", room());
  auto run = [&](int jobs, const std::string& chunk) {
    auto g = run_graph(t, graph(path, "<param name=\"chunk\" value=\"" + chunk + "\"/>"), {}, jobs);
    INFO(g.res.error << g.log);
    REQUIRE(g.res.ok);
    return g.get<Samples>("geo", "geometry");
  };
  auto a = run(1, "0.5"), b = run(2, "0.5");
  // 1000 m: one chunk per subset (a single kd-tree); 0.05 m: hundreds of chunks.
  auto one_tree = run(2, "1000"), small = run(2, "0.05");
  REQUIRE(a->rows() > 1000);
  for (auto* other : {&b, &one_tree, &small}) {
    REQUIRE((*other)->x.size() == a->x.size());
    CHECK(std::memcmp(a->x.data(), (*other)->x.data(), a->x.size() * sizeof(float)) == 0);
    CHECK((*other)->candidate == a->candidate);
  }
}

TEST_CASE("bad inputs name the scene", "[stages][geometry][bad-input]") {
  TempDir t;
  auto path = save_room(t, "room.pcd", room());
  SECTION("normals of a scene of another size") {
    // A second scan given the same id, so the kernel pairs its normals with 'room'.
    auto small = save_room(t, "small.pcd", room(false, false));
    auto list = t.file("other.txt", small + " id=room\n");
    auto text = graph(path, "", "viewpoint", "other_world.scene");
    text.replace(text.find("</graph>"), 8,
                 "  <node id=\"other\" stage=\"scene.read\"><param name=\"path\" value=\"" + list + "\"/></node>\n"
                 "  <node id=\"other_world\" stage=\"scene.transform\"><param name=\"pose\" value=\"viewpoint\"/>"
                 "<input port=\"scene\" from=\"other.scenes\"/></node>\n</graph>");
    auto g = run_graph(t, text);
    INFO(g.res.error << g.log);
    CHECK_FALSE(g.res.ok);
    CHECK(g.res.error.find("node 'geo'") != std::string::npos);
    CHECK(g.res.error.find("scene 'room'") != std::string::npos);
    CHECK(g.res.error.find("normals for") != std::string::npos);
  }
  SECTION("a scene not in the world frame") {
    auto g = run_graph(t, graph(path, "", "none"));
    INFO(g.res.error << g.log);
    CHECK_FALSE(g.res.ok);
    CHECK(g.res.error.find("node 'geo'") != std::string::npos);
    CHECK(g.res.error.find("scene 'room'") != std::string::npos);
    CHECK(g.res.error.find("not in the world frame") != std::string::npos);
  }
}

TEST_CASE("mOSD test3 positives lie nearer the raised surfaces than negatives", "[stages][geometry][data]") {
  TempDir t;
  // The tabletop preprocessing of graphs/parts/preprocess.xml with graphs/evaluate_context.xml's values.
  auto g = run_graph(t, R"(<graph>
  <node id="read" stage="scene.read"><param name="path" value=")" + shared_data("mosd/test3.pcd") +
                            R"("/><param name="labels" value="mosd"/></node>
  <node id="world" stage="scene.transform"><param name="reference" value="support"/><input port="scene" from="read.scenes"/></node>
  <node id="normals" stage="scene.normals"><param name="radius" value="0.015"/><input port="scene" from="world.scene"/></node>
  <node id="candidates" stage="scene.candidates">
    <param name="object_size" value="0.1"/><param name="object_class" value="object"/>
    <input port="scene" from="world.scene"/>
  </node>
  <node id="geo" stage="features.geometry">
    <param name="object_size" value="0.1"/>
    <input port="scene" from="world.scene"/>
    <input port="normals" from="normals.normals"/>
    <input port="candidates" from="candidates.candidates"/>
  </node>
</graph>)");
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto c = g.get<Candidates>("candidates", "candidates");
  auto x = g.get<Samples>("geo", "geometry");
  REQUIRE(x->dim == 8);
  REQUIRE(x->rows() == c->points.size());
  CHECK(x->scene_ids == std::vector<std::string>{"test3"});
  double pos = 0, neg = 0;
  std::size_t np = 0, nn = 0, bad = 0;
  for (std::size_t r = 0; r < x->rows(); ++r) {
    for (int k = 0; k < 8; ++k) bad += !std::isfinite(x->row(r)[k]);
    CHECK(x->y[r] == c->label[r]);
    if (x->y[r] > 0) { pos += x->row(r)[1]; ++np; }
    else { neg += x->row(r)[1]; ++nn; }
  }
  CHECK(bad == 0);
  REQUIRE(np > 0);
  REQUIRE(nn > 0);
  INFO("mean proximity: positives " << pos / np << " (" << np << "), negatives " << neg / nn << " (" << nn << ")");
  CHECK(pos / np < neg / nn);
  auto geo = node_of(read_json(g.res.out_dir + "/manifest.json"), "geo");
  WARN("features.geometry on test3: " << x->rows() << " candidates in " << geo["wall_s"].get<double>() << " s; metrics "
                                       << geo["metrics"].dump());
}

// features.join_geometry: the context samples of the hand-made room with every geometry
// column of their candidate appended (or alone), rows unchanged.
namespace {
std::string join_graph(const std::string& path, const std::string& join_params) {
  std::string g = graph(path);
  g.replace(g.find("</graph>"), 8, R"(  <node id="keypoints" stage="scene.keypoints"><param name="object_size" value="0.2"/><input port="scene" from="world.scene"/></node>
  <node id="context" stage="features.context_vfh">
    <param name="object_size" value="0.2"/>
    <input port="scene" from="world.scene"/>
    <input port="normals" from="normals.normals"/>
    <input port="candidates" from="candidates.candidates"/>
    <input port="keypoints" from="keypoints.keypoints"/>
  </node>
  <node id="join" stage="features.join_geometry">)" + join_params + R"(
    <input port="samples" from="context.samples"/>
    <input port="geometry" from="geo.geometry"/>
  </node>
</graph>)");
  return g;
}
}  // namespace

TEST_CASE("join_geometry appends each sample's candidate geometry and keeps the rows", "[stages][geometry][fast]") {
  TempDir t;
  auto path = save_room(t, "room.pcd", room(true, true, true));
  SECTION("appended") {
    auto g = run_graph(t, join_graph(path, ""));
    INFO(g.res.error << g.log);
    REQUIRE(g.res.ok);
    auto ctx = g.get<Samples>("context", "samples");
    auto geo = g.get<Samples>("geo", "geometry");
    auto out = g.get<Samples>("join", "samples");
    REQUIRE(ctx->rows() > 100);
    REQUIRE(out->rows() == ctx->rows());
    REQUIRE(out->dim == ctx->dim + 6);
    CHECK(out->y == ctx->y);
    CHECK(out->candidate == ctx->candidate);
    CHECK(out->qpoint == ctx->qpoint);
    std::size_t bad = 0;
    for (std::size_t r = 0; r < out->rows(); ++r) {
      bad += std::memcmp(out->row(r), ctx->row(r), ctx->dim * sizeof(float)) != 0;
      bad += std::memcmp(out->row(r) + ctx->dim, geo->row(ctx->candidate[r]), 6 * sizeof(float)) != 0;
    }
    CHECK(bad == 0);
    REQUIRE(out->blocks.size() == ctx->blocks.size() + 6);
    CHECK(out->blocks.back().name == "geo_count");
    CHECK(out->blocks.back().offset == ctx->dim + 5);
    CHECK(out->provenance.at("descriptor") == "context_vfh+geometry");
    CHECK(out->provenance.count("geometry.off_surface") == 1);
    CHECK(out->provenance.at("object_size") == ctx->provenance.at("object_size"));
  }
  SECTION("alone, chosen columns in the given order") {
    auto g = run_graph(t, join_graph(path, R"(<param name="columns" value="free, height"/><param name="keep_context" value="false"/>)"));
    INFO(g.res.error << g.log);
    REQUIRE(g.res.ok);
    auto ctx = g.get<Samples>("context", "samples");
    auto geo = g.get<Samples>("geo", "geometry");
    auto out = g.get<Samples>("join", "samples");
    REQUIRE(out->dim == 2);
    REQUIRE(out->rows() == ctx->rows());
    for (std::size_t r = 0; r < out->rows(); r += 97) {
      CHECK(out->row(r)[0] == geo->row(ctx->candidate[r])[4]);
      CHECK(out->row(r)[1] == geo->row(ctx->candidate[r])[0]);
    }
    CHECK(out->provenance.at("descriptor") == "geometry");
    CHECK(out->provenance.at("feature_blocks") == "geo_free:1,geo_height:1");
  }
  SECTION("an unknown column is refused with the ones there are") {
    auto g = run_graph(t, join_graph(path, R"(<param name="columns" value="height,hieght"/>)"));
    CHECK_FALSE(g.res.ok);
    CHECK(g.res.error.find("no column 'hieght'") != std::string::npos);
    CHECK(g.res.error.find("height, proximity, vertical") != std::string::npos);
  }
}
