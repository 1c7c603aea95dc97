// scene.transform's frames (issue #14, "frames that do not go wrong silently"): a scan that
// is already z-up is never rotated onto a wall, whether a reader says so (info frame=z_up)
// or the estimate finds it (a z-up and a sensor-frame hypothesis, the floor that lies under
// the scene wins); sensor frames (NYU, synthetic rooms without their VIEWPOINT) still find
// their floor; the manifest says which frame was assumed and why; a frame that still looks
// wrong is a warning.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>

#include <Eigen/Core>
#include <pcl/io/pcd_io.h>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"
#include "stage_context.hpp"

using namespace ctx3d;

namespace {

struct Result {
  std::shared_ptr<const Scene> scene;
  std::map<std::string, std::string> info;  // what the manifest gets (ctx.info)
  std::vector<std::string> warnings;
  std::string all() const {
    std::string s;
    for (auto& kv : info) s += kv.first + ": " + kv.second + "\n";
    for (auto& w : warnings) s += "warning: " + w + "\n";
    return s;
  }
  bool warned(const std::string& needle) const {
    for (auto& w : warnings)
      if (w.find(needle) != std::string::npos) return true;
    return false;
  }
};

Result transform(std::shared_ptr<const Scene> s, const std::map<std::string, std::string>& params = {}) {
  auto* info = stage_registry().find("scene.transform");
  REQUIRE(info);
  FakeContext ctx(*info);
  ctx.id_ = "world";
  ctx.threads_ = 2;
  for (auto& kv : params) ctx.set(kv.first, kv.second);
  ctx.in["scene"] = s;
  ctx.run();
  Result r;
  r.scene = data_cast<Scene>(ctx.out.at("scene"));
  r.info = ctx.infos;
  r.warnings = ctx.warnings;
  return r;
}

std::string p(const std::string& k, const std::string& v) { return "<param name=\"" + k + "\" value=\"" + v + "\"/>"; }

// Five synthetic rooms (one per place category), made once: a few views, small images.
const std::vector<std::shared_ptr<const Scene>>& rooms() {
  static TempDir t;
  static std::vector<std::shared_ptr<const Scene>> r;
  if (r.empty()) {
    auto g = run_graph(t, "<graph seed=\"1\"><node id=\"synth\" stage=\"scene.synthesize\">" + p("rooms", "5") + p("views", "6") +
                              p("width", "320") + p("height", "240") + p("write", "false") + "</node></graph>");
    INFO(g.res.error << g.log);
    REQUIRE(g.res.ok);
    for (std::size_t k = 0; k < g.count("synth", "scenes"); ++k) r.push_back(g.get<Scene>("synth", "scenes", k));
  }
  return r;
}

Mat4 viewpoint_of(const Scene& s) {
  Mat4 m = identity4();
  std::istringstream ss(s.info.at("viewpoint"));
  for (auto& x : m) ss >> x;
  return m;
}

// The room in its world frame (floor at z = 0, from its VIEWPOINT), centred on the origin,
// turned by yaw about z and shifted by (dx, dy, dz): a z-up scan whose origin is arbitrary,
// with no pose (identity VIEWPOINT).
std::shared_ptr<Scene> z_up_scan(const Scene& src, double yaw_deg, double dx, double dy, double dz) {
  auto s = std::make_shared<Scene>(src);
  s->cloud.reset(new Cloud(*src.cloud));
  Mat4 vp = viewpoint_of(src);
  std::vector<std::array<double, 3>> w(src.cloud->size());
  double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
  for (std::size_t i = 0; i < w.size(); ++i) {
    auto& q = (*src.cloud)[i];
    for (int r = 0; r < 3; ++r) w[i][r] = vp[r * 4] * q.x + vp[r * 4 + 1] * q.y + vp[r * 4 + 2] * q.z + vp[r * 4 + 3];
    for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], w[i][k]), hi[k] = std::max(hi[k], w[i][k]);
  }
  double cx = (lo[0] + hi[0]) / 2, cy = (lo[1] + hi[1]) / 2;
  double c = std::cos(yaw_deg * M_PI / 180), sn = std::sin(yaw_deg * M_PI / 180);
  for (std::size_t i = 0; i < w.size(); ++i) {
    auto& q = (*s->cloud)[i];
    double x = w[i][0] - cx, y = w[i][1] - cy;
    q.x = static_cast<float>(c * x - sn * y + dx);
    q.y = static_cast<float>(sn * x + c * y + dy);
    q.z = static_cast<float>(w[i][2] + dz);
  }
  s->info.erase("viewpoint");
  s->sensor_origin = {0, 0, 0};
  return s;
}

// The room in its first sensor's frame (Kinect: x right, y down, z forward), with no pose:
// a registered scan saved without its VIEWPOINT.
std::shared_ptr<Scene> sensor_scan(const Scene& src) {
  auto s = std::make_shared<Scene>(src);
  s->info.erase("viewpoint");
  return s;
}

double median_z(const Scene& s, const std::string& cls) {
  auto ids = s.labels_of(cls);
  std::vector<double> z;
  for (auto& q : *s.cloud)
    for (auto id : ids)
      if (q.label == id) z.push_back(q.z);
  if (z.empty()) return NAN;
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  return z[z.size() / 2];
}

// The world z axis in the input frame (row 2 of world_from_sensor).
Eigen::Vector3d world_up(const Scene& s) {
  std::istringstream ss(s.info.at("world_from_sensor"));
  std::vector<double> m(16);
  for (auto& x : m) ss >> x;
  return Eigen::Vector3d(m[8], m[9], m[10]);
}
double deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::max(-1.0, std::min(1.0, a.normalized().dot(b.normalized())))) * 180 / M_PI;
}

}  // namespace

bool has(const std::string& text, const std::string& needle) { return text.find(needle) != std::string::npos; }

TEST_CASE("a z-up scan with an arbitrary origin is not turned onto a wall: its floor goes to z = 0",
          "[frames][stages]") {
  // Each room in its world frame, turned about z and shifted, with no pose: the floor at
  // z = 1.3 (a ScanNet-like export) with the origin below the floor, beside the room or
  // under its middle, and at z = 0 with the origin on the floor in the middle of the room.
  struct Variant {
    const char* name;
    double yaw, dx, dy, dz;
  };
  for (auto v : {Variant{"floor at 1.3, turned 37 deg, shifted", 37, 2.5, -1.7, 1.3},
                 Variant{"floor at 1.3, turned 200 deg, centred", 200, 0, 0, 1.3},
                 Variant{"floor at 0, turned 90 deg, centred", 90, 0, 0, 0}}) {
    for (auto& room : rooms()) {
      auto in = z_up_scan(*room, v.yaw, v.dx, v.dy, v.dz);
      auto r = transform(in);
      INFO(room->id << ", " << v.name << "\n" << r.all());
      double fz = median_z(*r.scene, "floor");
      CHECK(std::fabs(fz) < 0.02);
      CHECK(deg(world_up(*r.scene), {0, 0, 1}) < 1.0);  // up is +z: nothing was turned over
      CHECK(r.scene->world_frame);
      CHECK(has(r.info.at("frame"), "z-up"));
      CHECK(has(r.info.at("frame"), "sensor hypothesis rejected"));
      CHECK(r.scene->info.at("frame_assumed") == r.info.at("frame"));
      CHECK(r.scene->info.at("frame") == "z_up");
      CHECK(has(r.info.at("frame_tried_sensor"), "sensor (Kinect -y up)"));
      CHECK(has(r.info.at("frame_check"), "no sensor position"));
      CHECK(r.warnings.empty());
    }
  }
}

TEST_CASE("a z-up PCD file with an identity VIEWPOINT through scene.read: the manifest says which frame", "[frames][stages]") {
  TempDir t;
  auto& room = *rooms().front();
  auto in = z_up_scan(room, 123, -3.2, 4.1, 1.3);
  std::string pcd = t / "zup.pcd";
  REQUIRE(pcl::io::savePCDFileBinary(pcd, *in->cloud) == 0);
  std::string legend;
  for (auto& kv : in->classes) legend += "label " + std::to_string(kv.first) + " " + kv.second + "\n";
  t.file("zup.txt", legend);
  auto g = run_graph(t, "<graph><node id=\"read\" stage=\"scene.read\">" + p("path", pcd) +
                            "</node><node id=\"world\" stage=\"scene.transform\"><input port=\"scene\" from=\"read.scenes\"/>"
                            "</node></graph>");
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto s = g.get<Scene>("world", "scene");
  CHECK(std::fabs(median_z(*s, "floor")) < 0.02);
  CHECK(deg(world_up(*s), {0, 0, 1}) < 1.0);
  auto node = node_of(read_json(g.res.out_dir + "/manifest.json"), "world");
  auto info = node["info"]["zup"];
  INFO(info.dump(1));
  std::string frame = info.value("frame", "");
  CHECK(has(frame, "z-up: floor at z = 1.30"));
  CHECK(has(frame, "sensor hypothesis rejected"));
  CHECK(info.contains("frame_tried_sensor"));
  CHECK(info.contains("frame_tried_z_up"));
  CHECK(has(info.value("pose_source", ""), "estimated"));
  CHECK(node["warnings"].empty());
}

TEST_CASE("a registered scan in its Kinect frame with an identity VIEWPOINT still finds its floor", "[frames][stages]") {
  // The rooms' first sensor is pitched 18 deg down, beyond max_tilt (15) of up_hint: the
  // sensor hypothesis looks for up up to 45 deg away when the normals agree far better there.
  for (auto& room : rooms()) {
    auto r = transform(sensor_scan(*room));
    INFO(room->id << "\n" << r.all());
    CHECK(std::fabs(median_z(*r.scene, "floor")) < 0.02);
    // The same up as the VIEWPOINT's (its third row is world z in the sensor frame).
    Mat4 vp = viewpoint_of(*room);
    CHECK(deg(world_up(*r.scene), {vp[8], vp[9], vp[10]}) < 1.0);
    CHECK(has(r.info.at("frame"), "sensor (Kinect -y up): floor "));
    CHECK(has(r.info.at("frame"), "z-up hypothesis rejected"));
    CHECK(has(r.info.at("pose_source"), "a pitched sensor"));
    CHECK(r.warnings.empty());
    // The sensor it found is the VIEWPOINT's, at the same height.
    CHECK(r.scene->sensor_origin[2] == Approx(vp[11]).margin(0.02));
  }
}

TEST_CASE("NYU frames are camera frames: floor at z = 0 and ceiling above 2 m as the manifest says",
          "[frames][stages][data]") {
  TempDir t;
  auto g = run_graph(t, "<graph><node id=\"read\" stage=\"scene.read\">" + p("path", shared_data("nyu")) +
                            p("glob", "nyu_*.pcd") +
                            "</node><node id=\"world\" stage=\"scene.transform\"><input port=\"scene\" from=\"read.scenes\"/>"
                            "</node></graph>");
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  REQUIRE(g.count("world", "scene") == 2);
  auto manifest = read_json(g.res.out_dir + "/manifest.json");
  auto node = node_of(manifest, "world");
  CHECK(node["warnings"].empty());
  for (std::size_t i = 0; i < 2; ++i) {
    auto s = g.get<Scene>("world", "scene", i);
    auto info = node["info"][s->id];
    INFO(s->id << ": " << info.dump(1));
    double floor = median_z(*s, "floor"), ceiling = median_z(*s, "ceiling");
    WARN(s->id << ": floor-labelled median z " << floor << " m, ceiling-labelled median z " << ceiling << " m; frame: "
               << info.value("frame", ""));
    CHECK(std::fabs(floor) < 0.03);
    CHECK(ceiling > 2.0);
    std::string frame = info.value("frame", "");
    CHECK(has(frame, "sensor (Kinect -y up): floor "));
    CHECK(has(frame, "z-up hypothesis rejected"));
    CHECK(has(frame, "of the points below its floor"));
    CHECK(s->info.at("pose_source").rfind("estimated: floor from", 0) == 0);
  }
}

TEST_CASE("a reader's frame=z_up is honoured: never turned by more than max_tilt", "[frames][stages]") {
  auto& room = *rooms()[1];
  // A z-up scan the reader vouches for: the floor found, nothing turned.
  auto in = z_up_scan(room, 15, 1, 2, 0.8);
  in->info["frame"] = "z_up";
  in->info["frame_reason"] = "ScanNet axisAlignment applied";
  auto r = transform(in);
  INFO(r.all());
  CHECK(std::fabs(median_z(*r.scene, "floor")) < 0.02);
  CHECK(deg(world_up(*r.scene), {0, 0, 1}) < 1.0);
  CHECK(r.info.at("frame").rfind("z-up (reader: ScanNet axisAlignment applied): floor at z = 0.80", 0) == 0);
  CHECK_FALSE(r.info.count("frame_tried_sensor"));  // nothing else was tried
  // A scene that is not z-up at all but says it is (its sensor frame, the VIEWPOINT still
  // there): the VIEWPOINT is not applied and up stays within max_tilt of +z, or, when no
  // surface lies within max_tilt of +z, it is an error, never a turn onto a wall.
  auto liar = std::make_shared<Scene>(room);
  liar->info["frame"] = "z_up";
  int turned = 0, refused = 0;
  for (std::string tilt : {"5", "15", "30"}) {
    INFO("max_tilt " << tilt);
    try {
      auto l = transform(liar, {{"max_tilt", tilt}});
      INFO(l.all());
      CHECK(deg(world_up(*l.scene), {0, 0, 1}) <= std::stod(tilt) + 1e-3);
      CHECK(has(l.info.at("frame"), "z-up (reader)"));
      CHECK(has(l.info.at("pose_source"), "estimated"));
      ++turned;
    } catch (const std::exception& e) {
      CHECK(has(e.what(), "normals within max_tilt of +z"));
      ++refused;
    }
  }
  CHECK(turned >= 1);
  CHECK(turned + refused == 3);
  // The parameter says the same without the reader.
  auto plain = z_up_scan(room, 15, 1, 2, 0.8);
  auto q = transform(plain, {{"frame", "z_up"}});
  CHECK(has(q.info.at("frame"), "z-up (parameter frame=z_up)"));
  CHECK(std::fabs(median_z(*q.scene, "floor")) < 0.02);
  // And frame=sensor keeps the sensor hypothesis only.
  auto k = transform(sensor_scan(room), {{"frame", "sensor"}});
  CHECK(has(k.info.at("frame"), "sensor (Kinect -y up) (parameter frame=sensor)"));
  CHECK_FALSE(k.info.count("frame_tried_z_up"));
}

TEST_CASE("a pose that puts the sensor outside the room or the floor above points is a warning",
          "[frames][stages]") {
  auto& room = *rooms().front();
  auto moved = [&](double dz) {  // the VIEWPOINT's sensor dz higher
    auto s = std::make_shared<Scene>(room);
    Mat4 vp = viewpoint_of(room);
    vp[11] += static_cast<float>(dz);
    std::ostringstream ss;
    for (int k = 0; k < 16; ++k) ss << (k ? " " : "") << vp[k];
    s->info["viewpoint"] = ss.str();
    return s;
  };
  // The right VIEWPOINT: no warning.
  auto ok = transform(moved(0));
  INFO(ok.all());
  CHECK(ok.warnings.empty());
  CHECK(has(ok.info.at("frame"), "PCD VIEWPOINT"));
  CHECK(has(ok.info.at("frame_check"), "inside the points' x/y bounds"));
  // The points 8 m beside the sensor (a VIEWPOINT that belongs to another scan): the room
  // moves 8 m along world x, the sensor does not.
  {
    auto s = moved(0);
    s->cloud.reset(new Cloud(*room.cloud));
    Mat4 vp = viewpoint_of(room);
    for (auto& q : *s->cloud) q.x += 8 * vp[0], q.y += 8 * vp[1], q.z += 8 * vp[2];  // + R^T (8, 0, 0)
    auto r = transform(s);
    INFO(r.all());
    CHECK(r.warned("lies outside the room"));
    CHECK(r.warned("outside the x/y bounds of the points"));
    CHECK(has(r.info.at("frame_check"), "(outside the room)"));
  }
  // A VIEWPOINT 0.5 m too low: the floor at z = -0.5, points under z = 0, the sensor still above.
  {
    auto r = transform(moved(-0.5));
    INFO(r.all());
    CHECK(r.warned("below the floor at z = 0"));
    CHECK(r.warned("the floor is not the lowest large plane"));
  }
  // A VIEWPOINT 1.8 m too low: the sensor under the floor.
  {
    auto r = transform(moved(-1.8));
    INFO(r.all());
    CHECK(r.warned("lies outside the room"));
    CHECK(r.warned("below the floor"));
  }
}
