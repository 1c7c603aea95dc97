// scene.keypoints — QPoints (thesis Algorithm 3, step 1): a VoxelGrid over the scene with a
// leaf tied to the object size; each QPoint is the real scene point nearest its voxel's centroid.
#include <pcl/filters/voxel_grid.h>
#include <pcl/search/kdtree.h>

#include "../common/sizes.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class Keypoints_ : public Stage {
 public:
  static constexpr In<Scene> kScene{"scene"};
  static constexpr Out<Keypoints> kKeypoints{"keypoints"};
  static constexpr Par<double> kLeaf{"leaf"};

  static StageSpec spec() {
    return StageSpec("scene.keypoints",
                     "QPoints: the scene points nearest the centroids of a VoxelGrid (leaf tied to the object size).")
        .input(kScene, "the scene")
        .output(kKeypoints, "indices of the chosen scene points")
        .param(sizes::object_size_param())
        .param(sizes::derived_length(kLeaf.name, sizes::kVoxelLeaf, "VoxelGrid leaf size"));
  }

  void run(Context& ctx) override {
    auto scene = ctx.in(kScene);
    if (scene->cloud->empty()) throw Error("scene '" + scene->id + "' has no points");
    float leaf = static_cast<float>(sizes::length(ctx, kLeaf.name, sizes::kVoxelLeaf));
    pcl::PointCloud<pcl::PointXYZRGBL> centroids;
    pcl::VoxelGrid<pcl::PointXYZRGBL> vg;
    vg.setInputCloud(scene->cloud);
    vg.setLeafSize(leaf, leaf, leaf);
    vg.filter(centroids);
    pcl::search::KdTree<pcl::PointXYZRGBL> tree;
    tree.setInputCloud(scene->cloud);
    auto out = std::make_shared<Keypoints>();
    out->scene_id = scene->id;
    out->leaf = leaf;
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    std::vector<uint8_t> taken(scene->cloud->size(), 0);
    for (auto& c : centroids) {
      if (tree.nearestKSearch(c, 1, idx, d2) < 1) continue;
      if (taken[idx[0]]++) continue;  // two voxels may share a nearest point
      out->index.push_back(static_cast<uint32_t>(idx[0]));
      auto& p = (*scene->cloud)[idx[0]];
      out->points.push_back({p.x, p.y, p.z});
    }
    ctx.metric("keypoints", static_cast<double>(out->index.size()));
    ctx.out(kKeypoints, out);
  }
};

}  // namespace

CTX3D_PLUGIN("keypoints", "1.0", Keypoints_)
