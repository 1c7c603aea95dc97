// What the fast and the reference context-feature stages share: parameters, blobs (query
// blobs around QPoints), the OPoints of each blob, the [h, theta] head of a sample, and
// the sample layout. Both stages use exactly this code, so their samples can be compared
// bin for bin.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <pcl/search/kdtree.h>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/stage.hpp"

namespace ctx3d::context {

struct Layout {
  bool height = true, orientation = true, shape = true, viewpoint = true, offset = false, fpfh = false;
  uint32_t dim = 0;
  int o_height = -1, o_orient = -1, o_shape = -1, o_vp = -1, o_offset = -1, o_fpfh = -1;
  std::vector<FeatureBlock> blocks;
};
Layout make_layout(const std::vector<std::string>& names);  // throws on unknown names

struct Params {
  double blob_radius = 0, search_radius = 0, fpfh_radius = 0;
  int min_blob_points = 3;
  double negative_share = 1;  // keep each negative (QPoint, OPoint) pair with this probability
  uint64_t seed = 0;
  Layout layout;
};
// The ports and parameters both stages declare (declare()), and reading them (read_params,
// read_inputs; lengths derive from object_size).
constexpr In<Scene> kScene{"scene"};
constexpr In<Normals> kNormals{"normals"};
constexpr In<Candidates> kCandidates{"candidates"};
constexpr In<Keypoints> kKeypoints{"keypoints"};
constexpr Out<Samples> kSamples{"samples"};
constexpr Par<double> kBlobRadius{"blob_radius"};
constexpr Par<double> kSearchRadius{"search_radius"};
constexpr Par<int> kMinBlobPoints{"min_blob_points"};
constexpr Par<double> kNegativeShare{"negative_share"};
constexpr Par<std::vector<std::string>> kBlocks{"blocks"};
constexpr Par<double> kFpfhRadius{"fpfh_radius"};
void declare(StageSpec& spec);
Params read_params(const Context& ctx);

struct Inputs {
  std::shared_ptr<const Scene> scene;
  std::shared_ptr<const Normals> normals;
  std::shared_ptr<const Candidates> candidates;
  std::shared_ptr<const Keypoints> keypoints;
};
Inputs read_inputs(const Context& ctx);  // checks that they belong together

// Search structures built once per scene and shared by every blob (a tree per call
// would make any speed comparison meaningless).
struct Index {
  pcl::search::KdTree<pcl::PointXYZRGBL>::Ptr scene_tree;
  pcl::search::KdTree<pcl::PointXYZ>::Ptr candidate_tree;
  pcl::PointCloud<pcl::PointXYZ>::Ptr candidate_cloud;
};
Index build_index(const Inputs& in);

struct Counters {
  std::size_t blobs = 0, small_blobs = 0, nan_normals_dropped = 0, no_opoints = 0, opoint_at_centroid = 0;
  void add(const Counters& o);
  void report(Context& ctx) const;
};

// The blob of QPoint k: scene points within B with a valid normal, in ascending index order.
std::vector<int> blob(const Inputs& in, const Index& ix, const Params& p, std::size_t k, Counters& c);
// Candidate indices within S of QPoint k, ascending.
std::vector<int> opoints(const Inputs& in, const Index& ix, const Params& p, std::size_t k);
// h (mean height of the blob) and theta (angle of its mean normal to +z, radians).
void head(const Inputs& in, const std::vector<int>& blob, float& h, float& theta);

// The fpfh block, a PCL descriptor beside VFH: pcl::FPFHEstimation's 33 bins at every
// scene point some blob holds (neighbours within fpfh_radius, among the points that have a
// normal: PCL would bin a NaN normal's pair features as if they were -pi), and a blob's
// block is the mean signature of its points. Each point's signature depends on the scene
// alone, so the block is the same on any number of threads.
struct PointFpfh {
  std::vector<int> row;  // scene point -> its row in h, or -1
  std::vector<float> h;  // 33 floats per row (non-finite where PCL found no neighbour pair)
};
constexpr int kFpfhBins = 33;
PointFpfh point_fpfh(const Inputs& in, const std::vector<char>& wanted, double radius, int threads);
// The mean signature of the blob's points that have one (zeros if none); returns how many.
std::size_t blob_fpfh(const PointFpfh& f, const std::vector<int>& blob, float* out);

// Fills a Samples object's provenance columns for one sample.
inline void provenance(Samples& s, int8_t y, uint32_t scene, uint32_t q, uint32_t cand) {
  s.y.push_back(y);
  s.scene.push_back(scene);
  s.qpoint.push_back(q);
  s.candidate.push_back(cand);
}

}  // namespace ctx3d::context
