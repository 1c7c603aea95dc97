// scene.transform — into the world frame (z up, floor or support plane at z = 0, metres).
//
// The pose comes from a pose file, from the PCD VIEWPOINT, or is estimated: planes are
// found with RANSAC on a voxel-downsampled copy, gravity is the normal of the reference
// plane (oriented by up_hint and refined by a least-squares fit to its full-resolution
// inliers), and the reference is the lowest large horizontal plane (the floor) or, for
// tabletop scans where no floor is seen, the largest one (the support plane).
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

class Transform : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("scene.transform",
                     "Brings a scene to the world frame (z up, floor at z = 0) from a pose file, the PCD VIEWPOINT, "
                     "or an estimate of gravity and the floor (or support plane) by RANSAC.")
        .input("scene", "scene", "a scene in its sensor frame")
        .output("scene", "scene", "the scene in the world frame")
        .param(Param::Enum("pose", "auto", {"auto", "file", "viewpoint", "estimate", "none"})
                   .describe("auto: the scene's pose file, else a non-identity VIEWPOINT, else estimate"))
        .param(Param::Path("pose_file", "").describe("sensor-to-world pose (16 or 7 numbers); overrides the scene list"))
        .param(Param::Enum("reference", "floor", {"floor", "support"})
                   .describe("estimate: z = 0 at the lowest large horizontal plane (floor) or the largest (support)"))
        .param(Param::List("up_hint", "0,-1,0", ParamType::Float).describe("rough up direction in the sensor frame (Kinect: -y)"))
        .param(Param::Float("max_tilt", 15).with_unit("deg").range(1, 89).describe("planes within this angle of up_hint count as horizontal"))
        .param(Param::Float("distance", 0.02).with_unit("m").range(0.001, 1).describe("RANSAC inlier distance"))
        .param(Param::Float("voxel", 0.03).with_unit("m").range(0.001, 1).describe("leaf of the copy planes are searched in"))
        .param(Param::Int("max_planes", 8).range(1, 50).describe("planes to extract at most"))
        .param(Param::Float("min_plane_fraction", 0.01).range(0.0001, 1).describe("a plane needs this share of the points"));
  }

  void run(Context& ctx) override {
    auto in = ctx.input<Scene>("scene");
    auto out = std::make_shared<Scene>(*in);
    out->cloud.reset(new Cloud(*in->cloud));
    std::string mode = ctx.get<std::string>("pose");
    std::string pose_file = ctx.get<std::string>("pose_file");
    if (pose_file.empty() && in->info.count("pose_file")) pose_file = in->info.at("pose_file");
    Mat4 vp = identity4();
    if (in->info.count("viewpoint")) {
      std::istringstream ss(in->info.at("viewpoint"));
      for (auto& x : vp) ss >> x;
    }
    if (mode == "auto") mode = !pose_file.empty() ? "file" : !geom::is_identity(vp) ? "viewpoint" : "estimate";
    Mat4 world_from_sensor = identity4();
    std::string source;
    if (mode == "file") {
      if (pose_file.empty()) throw Error("pose=file but no pose file is given (parameter pose_file or the scene list's pose=)");
      ctx.read_file(pose_file);
      world_from_sensor = read_pose_file(pose_file);
      source = "pose file " + pose_file;
    } else if (mode == "viewpoint") {
      world_from_sensor = vp;
      source = "PCD VIEWPOINT";
    } else if (mode == "estimate") {
      world_from_sensor = estimate(ctx, *in, source);
    } else {
      source = "none (identity)";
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
    ctx.info("pose_source", source);
    ctx.info("world_from_sensor", ws.str());
    ctx.log("pose: " + source);
    ctx.output("scene", out);
  }

 private:
  // Planes by repeated RANSAC on `cloud`, largest first.
  static std::vector<PlaneFound> find_planes(Context& ctx, pcl::PointCloud<pcl::PointXYZ>::Ptr cloud,
                                             const Eigen::Vector3d& sensor) {
    std::vector<PlaneFound> planes;
    std::size_t n0 = cloud->size();
    auto rest = cloud;
    for (int k = 0; k < ctx.get<int>("max_planes") && rest->size() >= 50; ++k) {
      pcl::SACSegmentation<pcl::PointXYZ> seg;
      seg.setOptimizeCoefficients(true);
      seg.setModelType(pcl::SACMODEL_PLANE);
      seg.setMethodType(pcl::SAC_RANSAC);
      seg.setDistanceThreshold(ctx.get<double>("distance"));
      seg.setMaxIterations(1000);
      seg.setInputCloud(rest);
      pcl::PointIndices::Ptr inl(new pcl::PointIndices);
      pcl::ModelCoefficients coef;
      seg.segment(*inl, coef);
      if (inl->indices.size() < ctx.get<double>("min_plane_fraction") * n0 || coef.values.size() != 4) break;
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
      pcl::PointCloud<pcl::PointXYZ>::Ptr next(new pcl::PointCloud<pcl::PointXYZ>);
      ex.filter(*next);
      rest = next;
    }
    return planes;
  }

  // Floor mode. Gravity: the direction most surface normals are parallel to, searched
  // within max_tilt of up_hint and refined by averaging the normals that agree with it
  // (floors, tables, counters and ceilings all vote). Floor: among points on horizontal
  // surfaces below the sensor, the lowest height where enough of them gather.
  static Mat4 estimate_floor(Context& ctx, pcl::PointCloud<pcl::PointXYZ>::Ptr ds, const Eigen::Vector3d& up_hint,
                             const Eigen::Vector3d& sensor, std::string& source) {
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(ctx.threads());
    ne.setInputCloud(ds);
    ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    ne.setRadiusSearch(3.5 * ctx.get<double>("voxel"));
    pcl::PointCloud<pcl::Normal> normals;
    ne.compute(normals);
    double cos_tilt = std::cos(ctx.get<double>("max_tilt") * M_PI / 180.0);
    std::vector<Eigen::Vector3d> cand;  // normals near up_hint, oriented to it
    for (auto& n : normals) {
      Eigen::Vector3d v(n.normal_x, n.normal_y, n.normal_z);
      if (!v.allFinite()) continue;
      if (v.dot(up_hint) < 0) v = -v;
      if (v.dot(up_hint) >= cos_tilt) cand.push_back(v);
    }
    if (cand.size() < 20)
      throw Error("no horizontal surfaces found (" + std::to_string(cand.size()) +
                  " normals within max_tilt of up_hint); give a pose file, check up_hint, or use reference=support");
    auto votes = [&](const Eigen::Vector3d& g, double cos_a) {
      std::size_t c = 0;
      for (auto& v : cand) c += v.dot(g) >= cos_a;
      return c;
    };
    const double five = std::cos(5.0 * M_PI / 180.0);
    std::size_t stride = std::max<std::size_t>(1, cand.size() / 400), best_votes = 0;
    Eigen::Vector3d g = up_hint;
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
    // Heights of points on horizontal surfaces, relative to the sensor (negative: below it).
    std::vector<double> h;
    double hs = g.dot(sensor);
    for (std::size_t i = 0; i < ds->size(); ++i) {
      Eigen::Vector3d v(normals[i].normal_x, normals[i].normal_y, normals[i].normal_z);
      if (!v.allFinite() || std::fabs(v.dot(g)) < five) continue;
      double z = g.dot(Eigen::Vector3d((*ds)[i].x, (*ds)[i].y, (*ds)[i].z)) - hs;
      if (z < -0.2) h.push_back(z);
    }
    if (h.empty()) throw Error("no horizontal surface lies below the sensor; give a pose file or use reference=support");
    const double bin = 0.02;
    double lo = *std::min_element(h.begin(), h.end());
    std::vector<std::size_t> hist(static_cast<std::size_t>((-0.2 - lo) / bin) + 2, 0);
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
    double floor_h = near[near.size() / 2] + hs;  // g.p of the floor
    Mat4 m4 = axes(g, -floor_h);
    std::ostringstream ss;
    ss.precision(3);
    ss << "estimated: floor from " << near.size() << " horizontal-surface points, up from " << votes(g, five) << " of "
       << cand.size() << " normals, " << std::acos(std::min(1.0, g.dot(up_hint))) * 180 / M_PI
       << " deg from up_hint, sensor " << hs - floor_h << " m above the floor";
    source = ss.str();
    return m4;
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

  static Mat4 estimate(Context& ctx, const Scene& s, std::string& source) {
    auto hint = ctx.get<std::vector<double>>("up_hint");
    if (hint.size() != 3) throw Error("up_hint needs 3 numbers, got " + std::to_string(hint.size()));
    Eigen::Vector3d up_hint(hint[0], hint[1], hint[2]);
    if (up_hint.norm() == 0) throw Error("up_hint is the zero vector");
    up_hint.normalize();
    Eigen::Vector3d sensor(s.sensor_origin[0], s.sensor_origin[1], s.sensor_origin[2]);
    double dist = ctx.get<double>("distance");
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>), ds(new pcl::PointCloud<pcl::PointXYZ>);
    xyz->reserve(s.cloud->size());
    for (auto& p : *s.cloud) xyz->push_back({p.x, p.y, p.z});
    pcl::VoxelGrid<pcl::PointXYZ> vg;
    vg.setInputCloud(xyz);
    float leaf = static_cast<float>(ctx.get<double>("voxel"));
    vg.setLeafSize(leaf, leaf, leaf);
    vg.filter(*ds);
    if (ds->size() < 50) throw Error("too few points (" + std::to_string(ds->size()) + " after downsampling) to estimate the floor");
    if (ctx.get<std::string>("reference") == "floor") return estimate_floor(ctx, ds, up_hint, sensor, source);
    const PlaneFound* ref = nullptr;
    std::vector<PlaneFound> planes;
    std::string how;
    double cos_tilt = std::cos(ctx.get<double>("max_tilt") * M_PI / 180.0);
    {
      // Tabletop: the largest plane near up_hint, else the largest plane at all.
      planes = find_planes(ctx, ds, sensor);
      for (auto& p : planes)
        if (std::fabs(p.n.dot(up_hint)) >= cos_tilt && (!ref || p.inliers > ref->inliers)) ref = &p;
      how = "support plane (largest near up_hint)";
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
      if (n.dot(sensor) + d < 0) { n = -n; d = -d; }
    }
    Mat4 m4 = axes(n, d);
    std::ostringstream ss;
    ss.precision(3);
    double tilt = std::acos(std::min(1.0, std::fabs(n.dot(up_hint)))) * 180 / M_PI;
    ss << "estimated: " << how << ", " << m << " inliers, " << tilt << " deg from up_hint, sensor "
       << (n.dot(sensor) + d) << " m above it";
    source = ss.str();
    return m4;
  }
};

}  // namespace

CTX3D_PLUGIN("transform", "1.0", Transform)
