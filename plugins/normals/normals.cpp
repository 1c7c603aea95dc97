// scene.normals — surface normals once per scene (thesis Algorithm 1, step 2), with PCL's
// NormalEstimationOMP, oriented towards the sensor position carried through the transform.
#include <cmath>

#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class Normals_ : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("scene.normals",
                     "Per-point normals (PCL NormalEstimationOMP, radius or k neighbours), oriented towards the "
                     "sensor. Points without enough neighbours get NaN normals; they are counted and reported.")
        .input("scene", "scene", "the scene")
        .output("normals", "normals", "one normal per scene point; Normals::invalid counts the NaN ones")
        .param(Param::Enum("search", "radius", {"radius", "k"}).describe("neighbourhood: a radius or the k nearest"))
        .param(Param::Float("radius", 0.03).with_unit("m").range(0.001, 10).describe("neighbourhood radius (search=radius)"))
        .param(Param::Int("k", 20).range(3, 1000).describe("neighbours (search=k)"))
        .param(Param::Float("max_invalid_fraction", 0.5).range(0, 1).describe("more invalid normals than this share is an error"));
  }

  void run(Context& ctx) override {
    auto scene = ctx.input<Scene>("scene");
    if (scene->cloud->empty()) throw Error("scene '" + scene->id + "' has no points");
    pcl::NormalEstimationOMP<pcl::PointXYZRGBL, pcl::Normal> ne(ctx.threads());
    ne.setInputCloud(scene->cloud);
    pcl::search::KdTree<pcl::PointXYZRGBL>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZRGBL>);
    ne.setSearchMethod(tree);
    if (ctx.get<std::string>("search") == "radius") ne.setRadiusSearch(ctx.get<double>("radius"));
    else ne.setKSearch(ctx.get<int>("k"));
    ne.setViewPoint(scene->sensor_origin[0], scene->sensor_origin[1], scene->sensor_origin[2]);
    auto out = std::make_shared<Normals>();
    out->scene_id = scene->id;
    ne.compute(*out->normals);
    for (auto& n : *out->normals)
      if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z)) ++out->invalid;
    double frac = static_cast<double>(out->invalid) / static_cast<double>(out->normals->size());
    ctx.metric("invalid_normals", static_cast<double>(out->invalid));
    if (out->invalid) ctx.log(std::to_string(out->invalid) + " of " + std::to_string(out->normals->size()) + " normals invalid");
    if (frac > ctx.get<double>("max_invalid_fraction"))
      throw Error("scene '" + scene->id + "': " + std::to_string(out->invalid) + " of " + std::to_string(out->normals->size()) +
                  " normals are invalid (radius too small for this point density?)");
    ctx.output("normals", out);
  }
};

}  // namespace

CTX3D_PLUGIN("normals", "1.0", Normals_)
