// scene.normals — surface normals once per scene (thesis Algorithm 1, step 2), with PCL's
// NormalEstimationOMP, oriented towards the sensor position carried through the transform.
#include <cmath>

#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>

#include "../resample/provenance.hpp"
#include "../resample/spacing.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

// radius = 0 (auto): 1.5 x the scene's spacing, at least 1 cm. 1.5 spacings hold the 3 x 3
// neighbourhood of a point on a plane sampled at that spacing (synthetic rooms: 2 cm ->
// 3 cm, the rooms' default); below 1 cm a Kinect's depth noise dominates the normal.
constexpr double kAutoFactor = 1.5, kAutoFloor = 0.01;

class Normals_ : public Stage {
 public:
  static constexpr In<Scene> kScene{"scene"};
  static constexpr Out<Normals> kNormals{"normals"};
  static constexpr Par<std::string> kSearch{"search"};
  static constexpr Par<double> kRadius{"radius"};
  static constexpr Par<int> kK{"k"};
  static constexpr Par<double> kMaxInvalid{"max_invalid_fraction"};

  static StageSpec spec() {
    return StageSpec("scene.normals",
                     "Per-point normals (PCL NormalEstimationOMP, radius or k neighbours), oriented towards the "
                     "sensor. Points without enough neighbours get NaN normals; they are counted and reported. The radius used "
                     "is recorded with the normals (Normals::radius; 0 for k neighbours).")
        .input(kScene, "the scene")
        .output(kNormals, "one normal per scene point; Normals::invalid counts the NaN ones")
        .param(Param::Enum(kSearch, "radius", {"radius", "k"}).describe("neighbourhood: a radius or the k nearest"))
        .param(Param::Float(kRadius, 0.03).with_unit("m").range(0, 10).describe(
            "neighbourhood radius (search=radius); 0: auto, 1.5 x the scene's target spacing (scene.resample), "
            "else 1.5 x its measured spacing, at least 0.01"))
        .param(Param::Int(kK, 20).range(3, 1000).describe("neighbours (search=k)"))
        .param(Param::Float(kMaxInvalid, 0.5).range(0, 1).describe("more invalid normals than this share is an error"))
        .with_version("2");  // 2: the radius is recorded
  }

  void run(Context& ctx) override {
    auto scene = ctx.in(kScene);
    if (scene->cloud->empty()) throw Error("scene '" + scene->id + "' has no points");
    pcl::NormalEstimationOMP<pcl::PointXYZRGBL, pcl::Normal> ne(ctx.threads());
    ne.setInputCloud(scene->cloud);
    pcl::search::KdTree<pcl::PointXYZRGBL>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZRGBL>);
    ne.setSearchMethod(tree);
    auto out = std::make_shared<Normals>();
    out->scene_id = scene->id;
    if (ctx.get(kSearch) == "radius") {
      double radius = ctx.get(kRadius);
      if (radius <= 0) radius = auto_radius(ctx, *scene);
      ne.setRadiusSearch(radius);
      out->radius = static_cast<float>(radius);
      ctx.info("radius", provenance::num(radius));
    } else {
      ne.setKSearch(ctx.get(kK));
    }
    ne.setViewPoint(scene->sensor_origin[0], scene->sensor_origin[1], scene->sensor_origin[2]);
    ne.compute(*out->normals);
    for (auto& n : *out->normals)
      if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z)) ++out->invalid;
    double frac = static_cast<double>(out->invalid) / static_cast<double>(out->normals->size());
    ctx.metric("invalid_normals", static_cast<double>(out->invalid));
    if (out->invalid) ctx.log(std::to_string(out->invalid) + " of " + std::to_string(out->normals->size()) + " normals invalid");
    if (frac > ctx.get(kMaxInvalid))
      throw Error("scene '" + scene->id + "': " + std::to_string(out->invalid) + " of " + std::to_string(out->normals->size()) +
                  " normals are invalid (radius too small for this point density?)");
    ctx.out(kNormals, out);
  }

 private:
  static double auto_radius(Context& ctx, const Scene& scene) {
    double s = spacing::info_number(scene, "spacing");
    std::string from = "target spacing";
    if (s <= 0) {
      // No target: every scan gets its own radius, so their normals are not comparable.
      s = spacing::info_number(scene, "spacing_measured");
      if (s <= 0) s = spacing::measure(scene.cloud);
      from = "measured spacing";
      ctx.warn("scene '" + scene.id + "': radius=0 (auto) without a target spacing: from this scan's measured spacing " +
               provenance::num(s) + " m, so scans of other densities get other radii (set scene.resample's spacing)");
    }
    const double r = std::max(kAutoFactor * s, kAutoFloor);
    ctx.log("radius " + provenance::num(r) + " m (auto: 1.5 x the " + from + " " + provenance::num(s) + " m, at least " +
            provenance::num(kAutoFloor) + ")");
    return r;
  }
};

}  // namespace

CTX3D_PLUGIN("normals", "1.0", Normals_)
