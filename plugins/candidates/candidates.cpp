// scene.candidates — the thesis's TFP cloud: a regular lattice of candidate object positions
// (OPoints) over the scene's bounding box, kept only in free space. The lattice is aligned
// to multiples of the step in the world frame, so it is the same for training and prediction.
#include <cmath>

#include <pcl/kdtree/kdtree_flann.h>

#include "../common/sizes.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class Candidates_ : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("scene.candidates",
                     "Candidate object positions: a lattice over the scene's bounding box, free cells only (no scene "
                     "point within the clearance), optionally only near a surface; labelled positive where an object "
                     "point of object_class lies within positive_radius.")
        .input("scene", "scene", "the scene (world frame)")
        .output("candidates", "candidates", "lattice points in free space, with labels when object_class is set")
        .param(sizes::object_size_param())
        .param(sizes::derived_length("step", sizes::kLatticeStep, "lattice step"))
        .param(Param::Float("clearance", 0).with_unit("m").range(0, 100).describe("free if no scene point is this close (0: step / 2)"))
        .param(Param::Float("max_surface_distance", 0).with_unit("m").range(0, 100)
                   .describe("keep only candidates with a scene point within this distance (0: keep all)"))
        .param(Param::String("object_class", "").describe("class whose points make a candidate positive ('' : unlabelled)"))
        .param(sizes::derived_length("positive_radius", sizes::kOPointRadius, "OPoint radius r for the label"))
        .param(Param::Int("max_candidates", 20000000).range(1, 2000000000).describe("refuse lattices larger than this"));
  }

  void run(Context& ctx) override {
    auto scene = ctx.input<Scene>("scene");
    const auto& cloud = *scene->cloud;
    if (cloud.empty()) throw Error("scene '" + scene->id + "' has no points");
    double step = sizes::length(ctx, "step", sizes::kLatticeStep);
    double clearance = ctx.get<double>("clearance") > 0 ? ctx.get<double>("clearance") : step / 2;
    double max_surf = ctx.get<double>("max_surface_distance");
    float lo[3] = {cloud[0].x, cloud[0].y, cloud[0].z}, hi[3] = {lo[0], lo[1], lo[2]};
    // Removed objects (scene.remove_objects) still span the box: the lattice is the one the
    // scene had with them, so the cells where they stood exist (on a tabletop scan the objects
    // are the highest points, and without them no cell would lie above the table).
    for (const Cloud* c : {scene->cloud.get(), scene->removed.get()})
      for (auto& p : *c) {
        const float v[3] = {p.x, p.y, p.z};
        for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], v[k]); hi[k] = std::max(hi[k], v[k]); }
      }
    long long first[3], count[3], total = 1;
    for (int k = 0; k < 3; ++k) {
      first[k] = static_cast<long long>(std::ceil(lo[k] / step));
      count[k] = std::max(0ll, static_cast<long long>(std::floor(hi[k] / step)) - first[k] + 1);
      total *= count[k];
    }
    if (total > ctx.get<int>("max_candidates"))
      throw Error("the lattice would hold " + std::to_string(total) + " cells (step " + std::to_string(step) +
                  " m); raise step or max_candidates");
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
    xyz->reserve(cloud.size());
    for (auto& p : cloud) xyz->push_back({p.x, p.y, p.z});
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(xyz);
    auto out = std::make_shared<Candidates>();
    out->scene_id = scene->id;
    out->step = static_cast<float>(step);
    std::vector<std::vector<std::array<float, 3>>> rows(static_cast<std::size_t>(count[0]));
#pragma omp parallel for schedule(dynamic) num_threads(ctx.threads())
    for (long long i = 0; i < count[0]; ++i) {
      std::vector<int> idx(1);
      std::vector<float> d2(1);
      for (long long j = 0; j < count[1]; ++j)
        for (long long k = 0; k < count[2]; ++k) {
          pcl::PointXYZ q(static_cast<float>((first[0] + i) * step), static_cast<float>((first[1] + j) * step),
                          static_cast<float>((first[2] + k) * step));
          if (tree.nearestKSearch(q, 1, idx, d2) < 1) continue;
          double d = std::sqrt(d2[0]);
          if (d < clearance) continue;                   // occupied
          if (max_surf > 0 && d > max_surf) continue;    // too far from any surface
          rows[static_cast<std::size_t>(i)].push_back({q.x, q.y, q.z});
        }
    }
    for (auto& r : rows) out->points.insert(out->points.end(), r.begin(), r.end());
    auto cls = ctx.get<std::string>("object_class");
    if (!cls.empty()) label(ctx, *scene, cls, sizes::length(ctx, "positive_radius", sizes::kOPointRadius), *out);
    ctx.metric("candidates", static_cast<double>(out->points.size()));
    ctx.output("candidates", out);
  }

  static void label(Context& ctx, const Scene& s, const std::string& cls, double r, Candidates& c) {
    auto ids = s.labels_of(cls);
    // The object is its points in the scan and those scene.remove_objects took out: a
    // removed object's context is labelled by where it stood, exactly as in training.
    pcl::PointCloud<pcl::PointXYZ>::Ptr obj(new pcl::PointCloud<pcl::PointXYZ>);
    const Cloud* sources[] = {s.cloud.get(), s.removed.get()};
    for (const Cloud* src : sources)
      if (src)
        for (auto& p : *src)
          if (std::find(ids.begin(), ids.end(), p.label) != ids.end()) obj->push_back({p.x, p.y, p.z});
    c.label.assign(c.points.size(), -1);
    if (obj->empty()) {
      ctx.warn("scene '" + s.id + "' has no points of class '" + cls + "' (in the scan or removed): every candidate is negative");
      ctx.metric("positives", 0);
      return;
    }
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(obj);
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    std::size_t pos = 0;
    for (std::size_t k = 0; k < c.points.size(); ++k) {
      pcl::PointXYZ q(c.points[k][0], c.points[k][1], c.points[k][2]);
      if (tree.nearestKSearch(q, 1, idx, d2) > 0 && d2[0] <= r * r) {
        c.label[k] = 1;
        ++pos;
      }
    }
    ctx.metric("positives", static_cast<double>(pos));
  }
};

}  // namespace

CTX3D_PLUGIN("candidates", "1.0", Candidates_)
