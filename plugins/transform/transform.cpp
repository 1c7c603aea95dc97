// scene.transform — into the world frame (z up, floor or support plane at z = 0, metres).
//
// The pose comes from a pose file, from the PCD VIEWPOINT, or is estimated: planes are
// found with RANSAC on a voxel-downsampled copy, gravity is the normal of the reference
// plane (oriented by up_hint and refined by a least-squares fit to its full-resolution
// inliers), and the reference is the lowest large horizontal plane (the floor) or, for
// tabletop scans where no floor is seen, the largest one (the support plane).
//
// Which frame the points are in decides what "up" is before anything is estimated: a
// reader that knows (info["frame"] = "z_up", e.g. ScanNet after its axisAlignment) is
// believed; otherwise, with an identity VIEWPOINT, both a z-up hypothesis (up = +z) and the
// sensor-frame hypothesis (up = up_hint, Kinect -y) are fitted and the one whose floor lies
// under the scene wins (see choose). What was assumed and why goes to the manifest,
// and a frame that still looks wrong afterwards (points under the floor, a large plane
// below it, the sensor outside the room) is a warning, never silent.
#include <cmath>
#include <fstream>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <pcl/ModelCoefficients.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "../common/geometry.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

struct PlaneFound {
  Eigen::Vector3d n;  // unit, oriented towards up_hint
  double d;           // n.p + d = 0
  std::size_t inliers;
};

Mat4 read_pose_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("cannot read pose file '" + path + "'");
  std::vector<double> v;
  std::string tok;
  while (in >> tok) {
    if (tok[0] == '#') { std::getline(in, tok); continue; }
    try { v.push_back(std::stod(tok)); } catch (...) { throw Error("pose file '" + path + "': '" + tok + "' is not a number"); }
  }
  if (v.size() == 16) {
    Mat4 m;
    for (int k = 0; k < 16; ++k) m[k] = static_cast<float>(v[k]);
    if (std::fabs(m[12]) > 1e-6 || std::fabs(m[13]) > 1e-6 || std::fabs(m[14]) > 1e-6 || std::fabs(m[15] - 1) > 1e-6)
      throw Error("pose file '" + path + "': the last row of the 4x4 matrix must be 0 0 0 1");
    return m;
  }
  if (v.size() == 7) return geom::from_quaternion(v[3], v[4], v[5], v[6], v[0], v[1], v[2]);
  throw Error("pose file '" + path + "' holds " + std::to_string(v.size()) +
              " numbers; expected 16 (a row-major 4x4 sensor-to-world matrix) or 7 (tx ty tz qw qx qy qz)");
}

using XYZ = pcl::PointCloud<pcl::PointXYZ>;

// The frame decision (choose below) and the checks after the transform (check_room).
constexpr double kBelowMargin = 0.05;     // a point this far under the floor lies below it (m)
constexpr double kBelowShare = 0.02;      // more than this share below: the floor is not under the scene
constexpr double kLargeShare = 0.03;      // a 4 cm height band with this share of the points: a large horizontal plane
constexpr double kOutsideMargin = 1.0;    // the sensor this far outside the points' x/y bounds is outside the room (m)
constexpr double kOutsideOneView = 3.0;   // one view looks in from the edge of its points, but sees the floor within 3 m
constexpr double kMaxSensorHeight = 3.0;  // a sensor higher above the floor than this is not a room scanner (m)
constexpr double kMaxRoomHeight = 4.5;    // a floor-to-ceiling (or top) height above this is no room's (m)
constexpr double kMaxPitch = 45;          // the sensor hypothesis looks for up this far from up_hint (deg)
constexpr double kSingleView = 0.98;      // this share of the points in a 90 x 90 deg cone in front of the origin: one view
constexpr double kOriginClear = 0.10;     // a sensor has free space around it: no points this close (m)...
constexpr std::size_t kOnSurface = 3;     // ...fewer than this many of the downsampled copy

// Share of the points in front of a sensor at o looking along +z (the sensor frame), within
// 45 degrees of its axis both ways: a single depth image from o has all of them there, so
// its sensor lies at the edge of the points, not inside them.
double view_share(const Cloud& c, const std::array<float, 3>& o) {
  std::size_t in = 0, n = 0;
  for (auto& p : c) {
    if (!std::isfinite(p.z)) continue;
    double x = p.x - o[0], y = p.y - o[1], z = p.z - o[2];
    ++n;
    in += z > 0.05 && std::fabs(x) <= z && std::fabs(y) <= z;
  }
  return n ? static_cast<double>(in) / n : 0.0;
}

std::string num(double v, int decimals = 2) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(decimals);
  s << v;
  return s.str();
}
std::string pct(double share) { return num(100 * share, share < 0.1 ? 1 : 0) + "%"; }
std::string vec(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << v[0] << "," << v[1] << "," << v[2];
  return s.str();
}
double deg_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::max(-1.0, std::min(1.0, a.dot(b)))) * 180 / M_PI;
}

// One answer to "which way is up", fitted (gravity and floor) and then assessed.
struct Hypothesis {
  std::string name;        // "sensor" or "z-up"
  std::string label;       // how the manifest names it
  Eigen::Vector3d hint = Eigen::Vector3d::UnitZ();  // up before the normal vote
  bool origin_is_sensor = false;  // the floor is searched below the origin, which must be a sensor position
  bool ok = false;
  std::string error;       // why it could not be fitted
  Eigen::Vector3d g = Eigen::Vector3d::UnitZ();
  double floor = 0;        // g.p on the floor
  std::size_t votes = 0, cand = 0, floor_points = 0, valid_normals = 0;
  double below = 0;        // share of the points more than kBelowMargin under the floor
  double height = 0;       // floor to the highest large horizontal cluster (a ceiling), else the 99th percentile
  bool ceiling = false;
  double sensor_h = 0;     // the origin above the floor
  double sensor_out = 0;   // how far the origin lies outside the points' x/y bounds (0: inside)
  double support = 0;      // share of the valid normals that voted for g
  std::string pitch_note;  // up was found beyond max_tilt (a pitched sensor)
  std::vector<std::string> problems;  // what contradicts it
  std::string source;      // pose_source text when chosen
};

class Transform : public Stage {
 public:
  static constexpr In<Scene> kSceneIn{"scene"};
  static constexpr Out<Scene> kSceneOut{"scene"};
  static constexpr Par<std::string> kPose{"pose"};
  static constexpr Par<std::string> kPoseFile{"pose_file"};
  static constexpr Par<std::string> kFrame{"frame"};
  static constexpr Par<std::string> kReference{"reference"};
  static constexpr Par<std::vector<double>> kUpHint{"up_hint"};
  static constexpr Par<double> kMaxTilt{"max_tilt"};
  static constexpr Par<double> kDistance{"distance"};
  static constexpr Par<double> kVoxel{"voxel"};
  static constexpr Par<int> kMaxPlanes{"max_planes"};
  static constexpr Par<double> kMinPlaneFraction{"min_plane_fraction"};

  static StageSpec spec() {
    return StageSpec("scene.transform",
                     "Brings a scene to the world frame (z up, floor at z = 0) from a pose file, the PCD VIEWPOINT, "
                     "or an estimate of gravity and the floor (or support plane) by RANSAC; decides whether an "
                     "unposed scan is in a sensor frame or already z-up, and says which and why.")
        .input(kSceneIn, "a scene in its sensor frame (or already z-up)")
        .output(kSceneOut, "the scene in the world frame")
        .param(Param::Enum(kPose, "auto", {"auto", "file", "viewpoint", "estimate", "none"})
                   .describe("auto: the scene's pose file, else estimate when the reader says the points are z-up, else a "
                             "non-identity VIEWPOINT, else estimate"))
        .param(Param::Path(kPoseFile, "").describe("sensor-to-world pose (16 or 7 numbers); overrides the scene list"))
        .param(Param::Enum(kFrame, "auto", {"auto", "sensor", "z_up"})
                   .describe("estimate: the frame the points are in. auto: the scene's info frame (a reader's z_up), else "
                             "with an identity VIEWPOINT both z-up and sensor (up_hint) are tried and the floor that lies "
                             "under the scene wins; sensor: up is up_hint; z_up: up is +z (tilted by at most max_tilt)"))
        .param(Param::Enum(kReference, "floor", {"floor", "support"})
                   .describe("estimate: z = 0 at the lowest large horizontal plane (floor) or the largest (support)"))
        .param(Param::List(kUpHint, "0,-1,0").describe("rough up direction in the sensor frame (Kinect: -y)"))
        .param(Param::Float(kMaxTilt, 15).with_unit("deg").range(1, 89).describe("planes within this angle of up_hint count as horizontal"))
        .param(Param::Float(kDistance, 0.02).with_unit("m").range(0.001, 1).describe("RANSAC inlier distance"))
        .param(Param::Float(kVoxel, 0.03).with_unit("m").range(0.001, 1).describe("leaf of the copy planes are searched in"))
        .param(Param::Int(kMaxPlanes, 8).range(1, 50).describe("planes to extract at most"))
        .param(Param::Float(kMinPlaneFraction, 0.01).range(0.0001, 1).describe("a plane needs this share of the points"));
  }

  void run(Context& ctx) override {
    auto in = ctx.in(kSceneIn);
    auto out = std::make_shared<Scene>(*in);
    out->cloud.reset(new Cloud(*in->cloud));
    std::string mode = ctx.get(kPose);
    std::string pose_file = ctx.get(kPoseFile);
    if (pose_file.empty() && in->info.count("pose_file")) pose_file = in->info.at("pose_file");
    Mat4 vp = identity4();
    if (in->info.count("viewpoint")) {
      std::istringstream ss(in->info.at("viewpoint"));
      for (auto& x : vp) ss >> x;
    }
    // The frame the points are in: the parameter, else what the reader says.
    std::string frame = ctx.get(kFrame), frame_why;
    std::string declared = in->info.count("frame") ? in->info.at("frame") : "";
    std::string declared_why = in->info.count("frame_reason") ? in->info.at("frame_reason") : "";
    if (frame == "auto") {
      if (declared == "z_up" || declared == "z-up") {
        frame = "z_up";
        frame_why = "reader" + (declared_why.empty() ? std::string() : ": " + declared_why);
      } else if (declared == "sensor") {
        frame = "sensor";
        frame_why = "reader" + (declared_why.empty() ? std::string() : ": " + declared_why);
      } else {
        if (!declared.empty()) ctx.warn("the scene's info frame = '" + declared + "' is not one scene.transform knows (z_up, sensor); ignored");
        frame_why = "";
      }
    } else {
      frame_why = "parameter frame=" + frame;
    }
    bool vp_identity = geom::is_identity(vp);
    if (mode == "auto") {
      if (!pose_file.empty()) mode = "file";
      else if (frame == "z_up") {
        mode = "estimate";
        if (!vp_identity) ctx.log("the VIEWPOINT is not applied: the points are already z-up (" + frame_why + ")");
      } else mode = !vp_identity ? "viewpoint" : "estimate";
    }
    // One depth image seen from its sensor (the sensor at the edge of its points) or a scan
    // around it; only meaningful where the origin is the sensor.
    bool single_view = view_share(*in->cloud, mode == "estimate" || mode == "none" ? in->sensor_origin
                                                                                  : std::array<float, 3>{{0, 0, 0}}) >= kSingleView;
    Mat4 world_from_sensor = identity4();
    std::string source, assumed;
    bool sensor_known = true;  // out->sensor_origin is where a sensor was (else an arbitrary origin)
    if (mode == "file") {
      if (pose_file.empty()) throw Error("pose=file but no pose file is given (parameter pose_file or the scene list's pose=)");
      ctx.read_file(pose_file);
      world_from_sensor = read_pose_file(pose_file);
      source = "pose file " + pose_file;
      assumed = "sensor (its pose from the pose file)";
    } else if (mode == "viewpoint") {
      world_from_sensor = vp;
      source = "PCD VIEWPOINT";
      assumed = "sensor (its pose from the PCD VIEWPOINT)";
    } else if (mode == "estimate") {
      world_from_sensor = estimate(ctx, *in, frame, frame_why, !vp_identity, single_view, source, assumed, sensor_known);
    } else {
      source = "none (identity)";
      assumed = "as read (pose=none)";
      sensor_known = false;
    }
    if (frame == "z_up" && (mode == "file" || mode == "viewpoint")) {
      double tilt = std::acos(std::max(-1.0, std::min(1.0, static_cast<double>(world_from_sensor[10])))) * 180 / M_PI;
      if (tilt > ctx.get(kMaxTilt))
        ctx.warn("the points are z-up (" + frame_why + ") but the " + source + " tilts them by " + num(tilt, 1) + " deg");
    }
    // The VIEWPOINT translation is the sensor origin in the file's frame; points are in that frame.
    // Removed object points (scene.remove_objects) travel with the scene, in the same frame.
    out->removed.reset(new Cloud(*in->removed));
    for (auto* c : {out->cloud.get(), out->removed.get()})
      for (auto& p : *c) {
        auto q = geom::apply(world_from_sensor, {p.x, p.y, p.z});
        p.x = q[0]; p.y = q[1]; p.z = q[2];
      }
    if (mode == "estimate" || mode == "none") out->sensor_origin = geom::apply(world_from_sensor, in->sensor_origin);
    else out->sensor_origin = geom::apply(world_from_sensor, {0, 0, 0});
    out->pose = geom::mul(in->pose, geom::inverse_rigid(world_from_sensor));
    out->world_frame = mode != "none";
    out->info["pose_source"] = source;
    std::ostringstream ws;
    for (int k = 0; k < 16; ++k) ws << (k ? " " : "") << world_from_sensor[k];
    out->info["world_from_sensor"] = ws.str();
    out->info["frame_assumed"] = assumed;
    if (out->world_frame) {
      // The points are z-up now: a later scene.transform must not look for another up.
      out->info["frame"] = "z_up";
      out->info["frame_reason"] = "scene.transform: " + assumed;
    }
    ctx.info("frame", assumed);
    ctx.info("pose_source", source);
    ctx.info("world_from_sensor", ws.str());
    if (out->world_frame && ctx.get(kReference) == "floor") {
      std::string check = check_room(ctx, *out, sensor_known, single_view);
      if (!check.empty()) {
        out->info["frame_check"] = check;
        ctx.info("frame_check", check);
      }
    }
    ctx.log("frame: " + assumed);
    ctx.log("pose: " + source);
    ctx.out(kSceneOut, out);
  }

 private:
  // After the transform (reference=floor): does the result look like a room standing on
  // z = 0? Warns when more than kBelowShare of the points lie under the floor, when a large
  // horizontal plane (a 4 cm height band holding kLargeShare of the points) lies below it
  // (the floor is not the lowest one), or when the sensor is outside the room: outside the
  // points' x/y bounds by more than kOutsideMargin (kOutsideOneView for a single view),
  // under the floor, above the ceiling (the highest large band 1.8 m up or more), or higher
  // than kMaxSensorHeight. Returns a one-line summary for the manifest.
  static std::string check_room(Context& ctx, const Scene& s, bool sensor_known, bool single_view) {
    const Cloud& c = *s.cloud;
    if (c.size() < 100) return "";
    std::vector<float> z, x, y;
    z.reserve(c.size()), x.reserve(c.size()), y.reserve(c.size());
    std::size_t below = 0;
    for (auto& p : c) {
      if (!std::isfinite(p.z)) continue;
      z.push_back(p.z), x.push_back(p.x), y.push_back(p.y);
      below += p.z < -kBelowMargin;
    }
    if (z.size() < 100) return "";
    const double n = static_cast<double>(z.size());
    auto quantile = [](std::vector<float> v, double q) {
      auto k = static_cast<std::size_t>(q * (v.size() - 1));
      std::nth_element(v.begin(), v.begin() + k, v.end());
      return static_cast<double>(v[k]);
    };
    // Heights in 4 cm bands over the 0.1-99.9% range (stray points do not size the histogram).
    double lo = std::min(quantile(z, 0.001), -0.1), hi = std::min(std::max(quantile(z, 0.999), 0.1), lo + 1000);
    const double band = 0.04;
    std::vector<std::size_t> hist(static_cast<std::size_t>((hi - lo) / band) + 1, 0);
    for (float v : z)
      if (v >= lo && v <= hi) ++hist[static_cast<std::size_t>((v - lo) / band)];
    auto centre = [&](std::size_t b) { return lo + (b + 0.5) * band; };
    const auto large = static_cast<std::size_t>(kLargeShare * n);
    std::ostringstream sum;
    sum << pct(below / n) << " of the points more than " << num(kBelowMargin * 100, 0) << " cm below the floor";
    if (below / n > kBelowShare)
      ctx.warn(pct(below / n) + " of the points lie more than " + num(kBelowMargin * 100, 0) +
               " cm below the floor at z = 0: the floor (or up) is probably wrong; give a pose file or set frame=");
    // The lowest large band under the floor, if any.
    for (std::size_t b = 0; b < hist.size() && centre(b) < -0.1; ++b)
      if (hist[b] >= large && hist[b] >= 30) {
        ctx.warn("a large horizontal surface (" + pct(hist[b] / n) + " of the points) lies " + num(-centre(b)) +
                 " m below the floor at z = 0: the floor is not the lowest large plane");
        sum << "; a large plane " << num(-centre(b)) << " m below it";
        break;
      }
    // The ceiling: the highest large band at least 1.8 m up.
    double ceiling = NAN;
    for (std::size_t b = hist.size(); b-- > 0 && centre(b) >= 1.8;)
      if (hist[b] >= large && hist[b] >= 30) { ceiling = centre(b); break; }
    if (!std::isnan(ceiling)) sum << "; ceiling at " << num(ceiling) << " m";
    if (!sensor_known) {
      sum << "; no sensor position (the origin of a z-up scan is arbitrary)";
      return sum.str();
    }
    double sx = s.sensor_origin[0], sy = s.sensor_origin[1], sz = s.sensor_origin[2];
    double x0 = quantile(x, 0.005), x1 = quantile(x, 0.995), y0 = quantile(y, 0.005), y1 = quantile(y, 0.995);
    double out = std::hypot(std::max({x0 - sx, 0.0, sx - x1}), std::max({y0 - sy, 0.0, sy - y1}));
    sum << "; sensor " << num(sz) << " m above the floor, " << (out > 0 ? num(out) + " m outside" : std::string("inside"))
        << " the points' x/y bounds" << (single_view ? " (one view, looking in from their edge)" : "");
    std::vector<std::string> why;
    if (out > (single_view ? kOutsideOneView : kOutsideMargin)) why.push_back(num(out) + " m outside the x/y bounds of the points");
    if (sz < 0) why.push_back(num(-sz) + " m below the floor");
    if (sz > kMaxSensorHeight) why.push_back(num(sz) + " m above the floor, higher than a room scanner");
    if (!std::isnan(ceiling) && sz > ceiling) why.push_back("above the ceiling at " + num(ceiling) + " m");
    if (!why.empty()) {
      std::string w;
      for (auto& s2 : why) w += (w.empty() ? "" : ", ") + s2;
      ctx.warn("the sensor (" + num(sx) + ", " + num(sy) + ", " + num(sz) + ") lies outside the room: " + w +
               "; the pose is probably wrong");
      sum << " (outside the room)";
    }
    return sum.str();
  }

  // Planes by repeated RANSAC on `cloud`, largest first.
  static std::vector<PlaneFound> find_planes(Context& ctx, XYZ::Ptr cloud, const Eigen::Vector3d& sensor) {
    std::vector<PlaneFound> planes;
    std::size_t n0 = cloud->size();
    auto rest = cloud;
    for (int k = 0; k < ctx.get(kMaxPlanes) && rest->size() >= 50; ++k) {
      pcl::SACSegmentation<pcl::PointXYZ> seg;
      seg.setOptimizeCoefficients(true);
      seg.setModelType(pcl::SACMODEL_PLANE);
      seg.setMethodType(pcl::SAC_RANSAC);
      seg.setDistanceThreshold(ctx.get(kDistance));
      seg.setMaxIterations(1000);
      seg.setInputCloud(rest);
      pcl::PointIndices::Ptr inl(new pcl::PointIndices);
      pcl::ModelCoefficients coef;
      seg.segment(*inl, coef);
      if (inl->indices.size() < ctx.get(kMinPlaneFraction) * n0 || coef.values.size() != 4) break;
      Eigen::Vector3d n(coef.values[0], coef.values[1], coef.values[2]);
      double norm = n.norm(), d = coef.values[3] / norm;
      n /= norm;
      // Orient every plane towards the sensor: the sensor looks down on floors and tables.
      if (n.dot(sensor) + d < 0) { n = -n; d = -d; }
      planes.push_back({n, d, inl->indices.size()});
      std::ostringstream ps;
      ps.precision(3);
      ps << "plane " << k << ": n = (" << n[0] << ", " << n[1] << ", " << n[2] << "), " << inl->indices.size()
         << " inliers, sensor " << n.dot(sensor) + d << " m above";
      ctx.info("plane_" + std::to_string(k), ps.str());
      pcl::ExtractIndices<pcl::PointXYZ> ex;
      ex.setInputCloud(rest);
      ex.setIndices(inl);
      ex.setNegative(true);
      XYZ::Ptr next(new XYZ);
      ex.filter(*next);
      rest = next;
    }
    return planes;
  }

  static pcl::PointCloud<pcl::Normal> ds_normals(Context& ctx, XYZ::Ptr ds) {
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(ctx.threads());
    ne.setInputCloud(ds);
    ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    ne.setRadiusSearch(3.5 * ctx.get(kVoxel));
    pcl::PointCloud<pcl::Normal> normals;
    ne.compute(normals);
    return normals;
  }

  // The direction most normals within cone_deg of hint are parallel to (within 5 degrees),
  // refined by averaging the normals that agree with it (2-5 degrees). `cand`: normals in the
  // cone; `votes`: those within 5 degrees of the result; `valid`: finite normals.
  static Eigen::Vector3d vote_up(const pcl::PointCloud<pcl::Normal>& normals, const Eigen::Vector3d& hint, double cone_deg,
                                 std::size_t& votes_out, std::size_t& cand_out, std::size_t& valid_out) {
    double cos_tilt = std::cos(cone_deg * M_PI / 180.0);
    std::vector<Eigen::Vector3d> cand;  // normals near the hint, oriented to it
    std::size_t valid = 0;
    for (auto& n : normals) {
      Eigen::Vector3d v(n.normal_x, n.normal_y, n.normal_z);
      if (!v.allFinite()) continue;
      ++valid;
      if (v.dot(hint) < 0) v = -v;
      if (v.dot(hint) >= cos_tilt) cand.push_back(v);
    }
    valid_out = valid;
    cand_out = cand.size();
    auto votes = [&](const Eigen::Vector3d& g, double cos_a) {
      std::size_t c = 0;
      for (auto& v : cand) c += v.dot(g) >= cos_a;
      return c;
    };
    const double five = std::cos(5.0 * M_PI / 180.0);
    std::size_t stride = std::max<std::size_t>(1, cand.size() / 400), best_votes = 0;
    Eigen::Vector3d g = hint;
    for (std::size_t i = 0; i < cand.size(); i += stride) {
      std::size_t v = votes(cand[i], five);
      if (v > best_votes) { best_votes = v; g = cand[i]; }
    }
    for (double deg : {5.0, 3.0, 2.0}) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double c = std::cos(deg * M_PI / 180.0);
      for (auto& v : cand)
        if (v.dot(g) >= c) sum += v;
      if (sum.norm() > 0) g = sum.normalized();
    }
    votes_out = votes(g, five);
    return g;
  }

  // Floor mode, one hypothesis. Gravity: the direction most surface normals are parallel
  // to, searched within max_tilt of the hypothesis' up and refined by averaging the normals
  // that agree with it (floors, tables, counters and ceilings all vote). Floor: among points
  // on horizontal surfaces (below the sensor when the origin is the sensor), the lowest
  // height where enough of them gather. Throws when the hypothesis finds no floor.
  static void fit_floor(Context& ctx, const XYZ& ds, const pcl::PointCloud<pcl::Normal>& normals, const Eigen::Vector3d& sensor,
                        Hypothesis& H) {
    const Eigen::Vector3d& up_hint = H.hint;
    const double max_tilt = ctx.get(kMaxTilt), five = std::cos(5.0 * M_PI / 180.0);
    std::size_t cand = 0, votes = 0;
    Eigen::Vector3d g = vote_up(normals, up_hint, max_tilt, votes, cand, H.valid_normals);
    // A sensor may be pitched further than max_tilt (a Kinect held looking down): when the
    // normals agree far better with a direction up to kMaxPitch from up_hint, that is up.
    if (H.origin_is_sensor && max_tilt < kMaxPitch) {
      std::size_t wcand = 0, wvotes = 0, valid = 0;
      Eigen::Vector3d w = vote_up(normals, up_hint, kMaxPitch, wvotes, wcand, valid);
      if (deg_between(w, up_hint) > max_tilt && wvotes > 2 * votes && wvotes >= 20) {
        H.pitch_note = "up " + num(deg_between(w, up_hint), 1) + " deg from up_hint, beyond max_tilt " + num(max_tilt, 0) +
                       " (a pitched sensor: " + std::to_string(wvotes) + " normals agree there, " + std::to_string(votes) +
                       " within max_tilt)";
        std::size_t c2 = 0, v2 = 0;
        g = vote_up(normals, w, max_tilt, v2, c2, valid);
        votes = v2, cand = c2;
      }
    }
    H.cand = cand;
    if (cand < 20)
      throw Error("no horizontal surfaces found (" + std::to_string(cand) + " normals within max_tilt of " +
                  (H.origin_is_sensor ? "up_hint); give a pose file, check up_hint, or use reference=support"
                                      : "+z); if the points are not z-up, give a pose file or set frame=sensor"));
    // Heights of points on horizontal surfaces, relative to the sensor (negative: below it);
    // with an arbitrary origin, relative to it and all of them.
    std::vector<double> h;
    double hs = H.origin_is_sensor ? g.dot(sensor) : 0.0;
    for (std::size_t i = 0; i < ds.size(); ++i) {
      Eigen::Vector3d v(normals[i].normal_x, normals[i].normal_y, normals[i].normal_z);
      if (!v.allFinite() || std::fabs(v.dot(g)) < five) continue;
      double z = g.dot(Eigen::Vector3d(ds[i].x, ds[i].y, ds[i].z)) - hs;
      if (!H.origin_is_sensor || z < -0.2) h.push_back(z);
    }
    if (h.empty())
      throw Error(H.origin_is_sensor ? "no horizontal surface lies below the sensor; give a pose file or use reference=support"
                                     : "no horizontal surface found; give a pose file or use reference=support");
    const double bin = 0.02;
    double lo = *std::min_element(h.begin(), h.end());
    double hi = H.origin_is_sensor ? -0.2 : *std::max_element(h.begin(), h.end());
    std::vector<std::size_t> hist(static_cast<std::size_t>((hi - lo) / bin) + 2, 0);
    for (double z : h) ++hist[static_cast<std::size_t>((z - lo) / bin)];
    std::size_t peak = *std::max_element(hist.begin(), hist.end());
    std::size_t need = std::max<std::size_t>(30, peak / 5);
    std::size_t floor_bin = 0;
    for (std::size_t b = 0; b < hist.size(); ++b) {
      std::size_t c = hist[b] + (b + 1 < hist.size() ? hist[b + 1] : 0);
      if (c >= need) { floor_bin = b; break; }
    }
    double centre = lo + (floor_bin + 1) * bin;
    std::vector<double> near;
    for (double z : h)
      if (std::fabs(z - centre) < 2 * bin) near.push_back(z);
    std::nth_element(near.begin(), near.begin() + near.size() / 2, near.end());
    H.g = g;
    H.floor = near[near.size() / 2] + hs;  // g.p of the floor
    H.votes = votes;
    H.floor_points = near.size();
    H.ok = true;
    std::ostringstream ss;
    ss.precision(3);
    ss << "estimated: floor from " << near.size() << " horizontal-surface points, up from " << H.votes << " of "
       << cand << " normals, " << std::acos(std::min(1.0, g.dot(up_hint))) * 180 / M_PI << " deg from "
       << (H.origin_is_sensor ? "up_hint" : "+z");
    if (H.origin_is_sensor) ss << ", sensor " << hs - H.floor << " m above the floor";
    if (!H.pitch_note.empty()) ss << "; " << H.pitch_note;
    H.source = ss.str();
  }

  // How well a fitted hypothesis explains a room: the share of the points under its floor,
  // the floor-to-ceiling height, and, when the origin is the sensor, where the sensor is.
  static void assess(const XYZ& ds, const pcl::PointCloud<pcl::Normal>& normals, const Eigen::Vector3d& sensor, bool single_view,
                     std::size_t at_origin, Hypothesis& H) {
    const double five = std::cos(5.0 * M_PI / 180.0);
    Mat4 m4 = axes(H.g, -H.floor);
    Eigen::Vector3d X(m4[0], m4[1], m4[2]), Y(m4[4], m4[5], m4[6]);
    std::vector<double> z, x, y, hz;
    z.reserve(ds.size()), x.reserve(ds.size()), y.reserve(ds.size());
    std::size_t below = 0;
    for (std::size_t i = 0; i < ds.size(); ++i) {
      Eigen::Vector3d p(ds[i].x, ds[i].y, ds[i].z);
      double zi = H.g.dot(p) - H.floor;
      z.push_back(zi), x.push_back(X.dot(p)), y.push_back(Y.dot(p));
      below += zi < -kBelowMargin;
      Eigen::Vector3d v(normals[i].normal_x, normals[i].normal_y, normals[i].normal_z);
      if (v.allFinite() && std::fabs(v.dot(H.g)) >= five) hz.push_back(zi);
    }
    H.below = static_cast<double>(below) / std::max<std::size_t>(1, ds.size());
    H.support = static_cast<double>(H.votes) / std::max<std::size_t>(1, H.valid_normals);
    auto quantile = [](std::vector<double> v, double q) {
      auto k = static_cast<std::size_t>(q * (v.size() - 1));
      std::nth_element(v.begin(), v.begin() + k, v.end());
      return v[k];
    };
    // The ceiling: the highest 4 cm band of horizontal-surface points at least 1.5 m above
    // the floor holding a fifth of the largest band's points (and 30).
    H.ceiling = false;
    H.height = quantile(z, 0.99);
    if (!hz.empty()) {
      const double band = 0.04;
      double top = std::max(1.5, quantile(hz, 0.999));
      std::vector<std::size_t> hist(static_cast<std::size_t>(top / band) + 1, 0);
      std::size_t peak = 0;
      for (double v : hz)
        if (v >= 0 && v <= top) peak = std::max(peak, ++hist[static_cast<std::size_t>(v / band)]);
      std::size_t need = std::max<std::size_t>(30, peak / 5);
      for (std::size_t b = hist.size(); b-- > 0 && (b + 0.5) * band >= 1.5;)
        if (hist[b] >= need) { H.height = (b + 0.5) * band; H.ceiling = true; break; }
    }
    double x0 = quantile(x, 0.005), x1 = quantile(x, 0.995), y0 = quantile(y, 0.005), y1 = quantile(y, 0.995);
    double sx = X.dot(sensor), sy = Y.dot(sensor);
    H.sensor_h = H.g.dot(sensor) - H.floor;
    H.sensor_out = std::hypot(std::max({x0 - sx, 0.0, sx - x1}), std::max({y0 - sy, 0.0, sy - y1}));
    H.problems.clear();
    if (H.below > kBelowShare) H.problems.push_back(pct(H.below) + " of the points below its floor");
    if (H.origin_is_sensor) {
      if (H.sensor_h > kMaxSensorHeight) H.problems.push_back("the sensor " + num(H.sensor_h) + " m above its floor");
      if (H.sensor_out > (single_view ? kOutsideOneView : kOutsideMargin)) H.problems.push_back("the sensor " + num(H.sensor_out) + " m outside the scene");
      if (H.ceiling && H.sensor_h > H.height) H.problems.push_back("the sensor above its ceiling");
      if (at_origin >= kOnSurface)
        H.problems.push_back("the origin lies on a surface (" + std::to_string(at_origin) + " points within " +
                             num(kOriginClear * 100, 0) + " cm), where no sensor can be");
    }
  }

  static std::string describe(const Hypothesis& H, bool single_view) {
    if (!H.ok) return H.label + ": " + H.error;
    std::ostringstream s;
    s << H.label << ": up " << num(deg_between(H.g, H.hint), 1) << " deg from " << vec(H.hint) << " (" << pct(H.support)
      << " of the normals agree), " << pct(H.below) << " of the points below the floor, "
      << (H.ceiling ? "ceiling " : "top ") << num(H.height) << " m above it";
    if (!H.pitch_note.empty()) s << " (" << H.pitch_note << ")";
    if (H.origin_is_sensor) {
      s << ", sensor " << num(H.sensor_h) << " m above the floor";
      if (H.sensor_out > 0) s << " and " << num(H.sensor_out) << " m outside the scene";
      if (single_view) s << " (one view: its points all lie in front of it)";
    }
    if (!H.problems.empty()) {
      s << "; against it:";
      for (std::size_t k = 0; k < H.problems.size(); ++k) s << (k ? "," : "") << " " << H.problems[k];
    }
    return s.str();
  }

  // Which hypothesis explains the scan. What contradicts one: more than kBelowShare of the
  // points under its floor; for the sensor hypothesis (where the origin is the sensor) a
  // sensor no room scanner can be at: more than kMaxSensorHeight above the floor, above its
  // ceiling, on a surface (points within kOriginClear of it), or more than kOutsideMargin
  // outside the points' x/y bounds (kOutsideOneView for one view, whose sensor looks in from
  // their edge). The origin of a z-up scan may be anywhere, so it never counts against z-up.
  // In order:
  //  1. fewer contradictions wins (a single view under the wrong up has a large share of
  //     its points under the "floor": decided here);
  //  2. a floor-to-ceiling (or top) height above kMaxRoomHeight is no room's: the other wins
  //     (a wall taken for the floor of a large scan);
  //  3. a scan open above its floor wins over one with a large plane facing its floor: a
  //     wall taken for the floor always has the opposite wall facing it, while scans rarely
  //     see their ceiling (sensors at head height, pitched down);
  //  4. more normals agreeing with up wins: floors, ceilings, tables, seats and shelves vote
  //     for the vertical, only one pair of walls for a horizontal direction (a whole-room
  //     scan with its ceiling, where a wall looks like a floor from the other frame).
  // Doubtful (a warning): both are contradicted, step 3 decided against 1.5 times as many
  // agreeing normals, or step 4 decided by less than 1.25 to 1.
  static std::size_t choose(const std::vector<Hypothesis>& hs, std::string& why, bool& doubtful) {
    doubtful = false;
    why = "";
    std::vector<std::size_t> ok;
    for (std::size_t k = 0; k < hs.size(); ++k)
      if (hs[k].ok) ok.push_back(k);
    if (ok.size() == 1) {
      for (std::size_t k = 0; k < hs.size(); ++k)
        if (!hs[k].ok) why = hs[k].name + " hypothesis rejected: " + hs[k].error.substr(0, hs[k].error.find(';'));
      return ok[0];
    }
    auto problems = [&](std::size_t k) {
      std::string s;
      for (auto& p : hs[k].problems) s += (s.empty() ? "" : ", ") + p;
      return s;
    };
    std::size_t a = ok[0], b = ok[1];
    auto other = [&](std::size_t w) { return w == a ? b : a; };
    std::size_t pa = hs[a].problems.size(), pb = hs[b].problems.size();
    std::string neither;
    if (pa && pb) {
      doubtful = true;
      neither = "neither frame fits (" + hs[a].name + ": " + problems(a) + "; " + hs[b].name + ": " + problems(b) + "); ";
    }
    if (pa != pb) {
      std::size_t w = pa < pb ? a : b, l = other(w);
      why = neither + hs[l].name + " hypothesis rejected: " + problems(l);
      return w;
    }
    auto room = [](const Hypothesis& h) { return h.height <= kMaxRoomHeight; };
    if (room(hs[a]) != room(hs[b])) {
      std::size_t w = room(hs[a]) ? a : b, l = other(w);
      why = neither + hs[l].name + " hypothesis rejected: " + num(hs[l].height) + " m from its floor to its " +
            (hs[l].ceiling ? "ceiling" : "top") + " is no room's height";
      return w;
    }
    if (hs[a].ceiling != hs[b].ceiling) {
      std::size_t w = hs[a].ceiling ? b : a, l = other(w);
      why = neither + hs[l].name + " hypothesis rejected: a large plane (a wall?) faces its floor " + num(hs[l].height) +
            " m above it, while the " + hs[w].name + " scan is open above its floor (no ceiling seen)";
      if (hs[l].support > 1.5 * hs[w].support) {
        doubtful = true;
        why += " (though more normals agree with the " + hs[l].name + " up: " + pct(hs[l].support) + " against " +
               pct(hs[w].support) + ")";
      }
      return w;
    }
    std::size_t w = hs[a].support >= hs[b].support ? a : b, l = other(w);
    why = neither + hs[l].name + " hypothesis rejected: fewer normals agree with its up (" + pct(hs[l].support) +
          " against " + pct(hs[w].support) + ")";
    if (hs[w].support < 1.25 * hs[l].support) doubtful = true;
    return w;
  }

  // World axes: z = up; x = the sensor's x axis laid flat; y = z cross x; z_world = up.p + d.
  static Mat4 axes(const Eigen::Vector3d& up, double d) {
    Eigen::Vector3d z = up, x(1, 0, 0);
    x = x - x.dot(z) * z;
    if (x.norm() < 1e-3) x = Eigen::Vector3d(0, 0, 1) - z.z() * z;
    x.normalize();
    Eigen::Vector3d y = z.cross(x);
    Mat4 m4 = identity4();
    for (int j = 0; j < 3; ++j) {
      m4[0 * 4 + j] = static_cast<float>(x[j]);
      m4[1 * 4 + j] = static_cast<float>(y[j]);
      m4[2 * 4 + j] = static_cast<float>(z[j]);
    }
    m4[11] = static_cast<float>(d);
    return m4;
  }

  // Floor mode: fit the hypotheses, assess them, keep the one that explains a room.
  static Mat4 estimate_floor(Context& ctx, XYZ::Ptr ds, const Eigen::Vector3d& up_hint, const Eigen::Vector3d& sensor,
                             const std::string& frame, const std::string& frame_why, bool vp_posed, bool single_view,
                             std::string& source, std::string& assumed, bool& sensor_known) {
    auto normals = ds_normals(ctx, ds);
    double cos_tilt = std::cos(ctx.get(kMaxTilt) * M_PI / 180.0);
    std::string hint_name = "up_hint " + vec(up_hint);
    if (up_hint.isApprox(Eigen::Vector3d(0, -1, 0))) hint_name = "Kinect -y up";
    std::vector<Hypothesis> hs;
    auto make = [](std::string name, std::string label, const Eigen::Vector3d& hint, bool origin_is_sensor) {
      Hypothesis h;
      h.name = std::move(name), h.label = std::move(label), h.hint = hint, h.origin_is_sensor = origin_is_sensor;
      return h;
    };
    Hypothesis sensor_h = make("sensor", "sensor (" + hint_name + ")", up_hint, true);
    Hypothesis zup_h = make("z-up", "z-up", Eigen::Vector3d::UnitZ(), false);
    // Both are tried unless the frame is known, the VIEWPOINT poses the sensor (the points
    // are then in its frame), or up_hint is +z already.
    bool both = frame == "auto" && !vp_posed && up_hint.dot(Eigen::Vector3d::UnitZ()) < cos_tilt;
    if (frame == "z_up") hs.push_back(zup_h);
    else if (frame == "sensor" || !both) hs.push_back(sensor_h);
    else { hs.push_back(sensor_h); hs.push_back(zup_h); }
    std::size_t at_origin = 0;
    for (auto& p : *ds) at_origin += (Eigen::Vector3d(p.x, p.y, p.z) - sensor).norm() < kOriginClear;
    for (auto& H : hs) {
      try {
        fit_floor(ctx, *ds, normals, sensor, H);
        assess(*ds, normals, sensor, single_view, at_origin, H);
      } catch (const Error& e) {
        H.ok = false;
        H.error = e.what();
      }
      ctx.info(H.name == "z-up" ? "frame_tried_z_up" : "frame_tried_" + H.name, describe(H, single_view));
    }
    std::size_t ok = 0;
    for (auto& H : hs) ok += H.ok;
    if (!ok) {
      if (hs.size() == 1) throw Error(hs[0].error);
      throw Error("no floor found in either frame: " + describe(hs[0], single_view) + "; " + describe(hs[1], single_view));
    }
    std::string why;
    bool doubtful = false;
    std::size_t w = choose(hs, why, doubtful);
    const Hypothesis& H = hs[w];
    sensor_known = H.origin_is_sensor;
    std::ostringstream a;
    a << H.label;
    if (!frame_why.empty()) a << " (" << frame_why << ")";
    a << ": floor ";
    if (H.origin_is_sensor) a << num(H.sensor_h) << " m below the sensor";
    else a << "at z = " << num(H.floor);
    a << ", up " << num(deg_between(H.g, H.hint), 1) << " deg from " << vec(H.hint);
    if (!why.empty()) a << "; " << why;
    assumed = a.str();
    source = H.source;
    if (doubtful)
      ctx.warn("the frame is uncertain: assumed " + assumed + (hs.size() > 1 ? " (" + describe(hs[w == 0 ? 1 : 0], single_view) + ")" : "") +
               "; give a pose file or set frame=z_up / frame=sensor");
    return axes(H.g, -H.floor);
  }

  static Mat4 estimate(Context& ctx, const Scene& s, const std::string& frame, const std::string& frame_why, bool vp_posed,
                       bool single_view, std::string& source, std::string& assumed, bool& sensor_known) {
    auto hint = ctx.get(kUpHint);
    if (hint.size() != 3) throw Error("up_hint needs 3 numbers, got " + std::to_string(hint.size()));
    Eigen::Vector3d up_hint(hint[0], hint[1], hint[2]);
    if (up_hint.norm() == 0) throw Error("up_hint is the zero vector");
    up_hint.normalize();
    Eigen::Vector3d sensor(s.sensor_origin[0], s.sensor_origin[1], s.sensor_origin[2]);
    double dist = ctx.get(kDistance);
    XYZ::Ptr xyz(new XYZ), ds(new XYZ);
    xyz->reserve(s.cloud->size());
    for (auto& p : *s.cloud) xyz->push_back({p.x, p.y, p.z});
    pcl::VoxelGrid<pcl::PointXYZ> vg;
    vg.setInputCloud(xyz);
    float leaf = static_cast<float>(ctx.get(kVoxel));
    vg.setLeafSize(leaf, leaf, leaf);
    vg.filter(*ds);
    if (ds->size() < 50) throw Error("too few points (" + std::to_string(ds->size()) + " after downsampling) to estimate the floor");
    if (ctx.get(kReference) == "floor")
      return estimate_floor(ctx, ds, up_hint, sensor, frame, frame_why, vp_posed, single_view, source, assumed, sensor_known);
    // Support plane: the points' frame gives up (z-up: +z; else up_hint); no guessing here.
    bool zup = frame == "z_up";
    if (zup) up_hint = Eigen::Vector3d::UnitZ();
    sensor_known = !zup;
    const PlaneFound* ref = nullptr;
    std::vector<PlaneFound> planes;
    std::string how;
    double cos_tilt = std::cos(ctx.get(kMaxTilt) * M_PI / 180.0);
    {
      // Tabletop: the largest plane near up_hint, else the largest plane at all.
      planes = find_planes(ctx, ds, zup ? Eigen::Vector3d(0, 0, 1e6) : sensor);
      for (auto& p : planes)
        if (std::fabs(p.n.dot(up_hint)) >= cos_tilt && (!ref || p.inliers > ref->inliers)) ref = &p;
      how = "support plane (largest near up_hint)";
      if (!ref && zup)
        throw Error("the points are z-up (" + frame_why + ") but no plane lies within max_tilt of +z; give a pose file");
      if (!ref) {
        for (auto& p : planes)
          if (!ref || p.inliers > ref->inliers) ref = &p;
        how = "support plane (largest plane; none was within max_tilt of up_hint)";
      }
      if (!ref) throw Error("no plane found; give a pose file");
    }
    // Refine with a least-squares fit to the full-resolution points near the plane.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    std::size_t m = 0;
    for (auto& p : *xyz) {
      Eigen::Vector3d q(p.x, p.y, p.z);
      if (std::fabs(ref->n.dot(q) + ref->d) < dist) { mean += q; ++m; }
    }
    Eigen::Vector3d n = ref->n;
    double d = ref->d;
    if (m >= 3) {
      mean /= static_cast<double>(m);
      for (auto& p : *xyz) {
        Eigen::Vector3d q(p.x, p.y, p.z);
        if (std::fabs(ref->n.dot(q) + ref->d) < dist) cov += (q - mean) * (q - mean).transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
      n = es.eigenvectors().col(0);
      d = -n.dot(mean);
      if (zup ? n.z() < 0 : n.dot(sensor) + d < 0) { n = -n; d = -d; }
    }
    Mat4 m4 = axes(n, d);
    std::ostringstream ss;
    ss.precision(3);
    double tilt = std::acos(std::min(1.0, std::fabs(n.dot(up_hint)))) * 180 / M_PI;
    ss << "estimated: " << how << ", " << m << " inliers, " << tilt << " deg from up_hint, sensor "
       << (n.dot(sensor) + d) << " m above it";
    source = ss.str();
    assumed = zup ? "z-up (" + frame_why + "): support plane within " + num(tilt, 1) + " deg of +z"
                  : "sensor (" + vec(up_hint) + " up): support plane " + num(n.dot(sensor) + d) + " m below the sensor";
    return m4;
  }
};

}  // namespace

CTX3D_PLUGIN("transform", "1.1", Transform)
