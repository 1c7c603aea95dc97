#include "context.hpp"

#include <algorithm>
#include <cmath>

#include <pcl/features/fpfh_omp.h>

#include "hash.hpp"
#include "sizes.hpp"

namespace ctx3d::context {

namespace {
// The feature blocks a layout may name, in their order (the parameter's vocabulary too).
const std::vector<std::string> kBlockNames = {"height", "orientation", "vfh_shape", "vfh_viewpoint", "offset", "fpfh"};
}  // namespace

Layout make_layout(const std::vector<std::string>& names) {
  Layout l;
  l.height = l.orientation = l.shape = l.viewpoint = l.offset = false;
  for (auto& n : names) {
    if (n == "height") l.height = true;
    else if (n == "orientation") l.orientation = true;
    else if (n == "vfh_shape") l.shape = true;
    else if (n == "vfh_viewpoint") l.viewpoint = true;
    else if (n == "offset") l.offset = true;
    else if (n == "fpfh") l.fpfh = true;
    else {
      std::string known;
      for (auto& k : kBlockNames) known += (known.empty() ? "" : ", ") + k;
      throw Error("unknown feature block '" + n + "' (" + known + ")");
    }
  }
  auto add = [&](bool on, const char* name, uint32_t w, int& off) {
    if (!on) return;
    off = static_cast<int>(l.dim);
    l.blocks.push_back({name, l.dim, w});
    l.dim += w;
  };
  add(l.height, "height", 1, l.o_height);
  add(l.orientation, "orientation", 1, l.o_orient);
  add(l.shape, "vfh_shape", 180, l.o_shape);
  add(l.viewpoint, "vfh_viewpoint", 128, l.o_vp);
  add(l.offset, "offset", 3, l.o_offset);
  add(l.fpfh, "fpfh", kFpfhBins, l.o_fpfh);
  if (!l.dim) throw Error("no feature block selected");
  return l;
}

void declare(StageSpec& spec) {
  spec.input(kScene, "the scene in the world frame (labels unused)")
      .input(kNormals, "its normals")
      .input(kCandidates, "the candidate OPoints; their labels become the samples' labels")
      .input(kKeypoints, "the QPoints")
      .output(kSamples, "one sample per (QPoint, OPoint within S)")
      .param(sizes::object_size_param())
      .param(sizes::derived_length(kBlobRadius, sizes::kBlobRadius, "B: radius of the query blob"))
      .param(sizes::derived_length(kSearchRadius, sizes::kSearchRadius, "S: OPoints within this distance of the QPoint"))
      .param(Param::Int(kMinBlobPoints, 3).range(3, 1000000).describe("smaller blobs are skipped and counted"))
      .param(Param::Float(kNegativeShare, 1).range(0, 1).describe(
          "keep each labelled-negative pair with this probability (training sets: balancing keeps few anyway); positives and unlabelled pairs are all kept"))
      .param(Param::List(kBlocks, "height,orientation,vfh_shape,vfh_viewpoint", ParamType::String)
                 .elements_from(kBlockNames)
                 .describe("feature blocks, in this order: height, orientation, vfh_shape (180), vfh_viewpoint (128), offset (3: OPoint - blob centroid), "
                           "fpfh (33: the blob's mean FPFH)"))
      .param(sizes::derived_length(kFpfhRadius, sizes::kFpfhRadius, "block fpfh: each blob point's FPFH neighbours lie within this radius"));
}

Params read_params(const Context& ctx) {
  Params p;
  p.blob_radius = sizes::length(ctx, kBlobRadius, sizes::kBlobRadius);
  p.search_radius = sizes::length(ctx, kSearchRadius, sizes::kSearchRadius);
  p.fpfh_radius = sizes::length(ctx, kFpfhRadius, sizes::kFpfhRadius);
  p.min_blob_points = ctx.get(kMinBlobPoints);
  p.negative_share = ctx.get(kNegativeShare);
  // From the scene key, not the node's seed: both feature stages keep the same pairs.
  p.seed = 1469598103934665603ull;
  for (unsigned char ch : ctx.key()) p.seed = (p.seed ^ ch) * 1099511628211ull;
  p.layout = make_layout(ctx.get(kBlocks));
  return p;
}

Inputs read_inputs(const Context& ctx) {
  Inputs in{ctx.in(kScene), ctx.in(kNormals), ctx.in(kCandidates), ctx.in(kKeypoints)};
  const auto& id = in.scene->id;
  if (in.normals->normals->size() != in.scene->cloud->size())
    throw Error("scene '" + id + "': " + std::to_string(in.normals->normals->size()) + " normals for " +
                std::to_string(in.scene->cloud->size()) + " points (normals of another scene?)");
  for (auto i : in.keypoints->index)
    if (i >= in.scene->cloud->size()) throw Error("scene '" + id + "': keypoint index " + std::to_string(i) + " out of range");
  if (!in.candidates->label.empty() && in.candidates->label.size() != in.candidates->points.size())
    throw Error("scene '" + id + "': candidates and their labels differ in number");
  return in;
}

Index build_index(const Inputs& in) {
  Index ix;
  // Unsorted results: the traversal order is deterministic, and both stages use it.
  ix.scene_tree.reset(new pcl::search::KdTree<pcl::PointXYZRGBL>(false));
  ix.scene_tree->setInputCloud(in.scene->cloud);
  ix.candidate_cloud.reset(new pcl::PointCloud<pcl::PointXYZ>);
  for (auto& p : in.candidates->points) ix.candidate_cloud->push_back({p[0], p[1], p[2]});
  ix.candidate_tree.reset(new pcl::search::KdTree<pcl::PointXYZ>(true));
  if (!ix.candidate_cloud->empty()) ix.candidate_tree->setInputCloud(ix.candidate_cloud);
  return ix;
}

void Counters::add(const Counters& o) {
  blobs += o.blobs;
  small_blobs += o.small_blobs;
  nan_normals_dropped += o.nan_normals_dropped;
  no_opoints += o.no_opoints;
  opoint_at_centroid += o.opoint_at_centroid;
}
void Counters::report(Context& ctx) const {
  ctx.metric("blobs", static_cast<double>(blobs));
  ctx.metric("blobs_too_small", static_cast<double>(small_blobs));
  ctx.metric("blob_points_without_normal", static_cast<double>(nan_normals_dropped));
  ctx.metric("blobs_without_opoints", static_cast<double>(no_opoints));
  ctx.metric("opoints_at_centroid", static_cast<double>(opoint_at_centroid));
}

std::vector<int> blob(const Inputs& in, const Index& ix, const Params& p, std::size_t k, Counters& c) {
  std::vector<int> idx;
  std::vector<float> d2;
  ix.scene_tree->radiusSearch((*in.scene->cloud)[in.keypoints->index[k]], p.blob_radius, idx, d2);
  const auto& n = *in.normals->normals;
  auto bad = [&](int i) { return !std::isfinite(n[i].normal_x) || !std::isfinite(n[i].normal_y) || !std::isfinite(n[i].normal_z); };
  auto end = std::remove_if(idx.begin(), idx.end(), bad);
  c.nan_normals_dropped += static_cast<std::size_t>(idx.end() - end);
  idx.erase(end, idx.end());
  return idx;
}

std::vector<int> opoints(const Inputs& in, const Index& ix, const Params& p, std::size_t k) {
  std::vector<int> idx;
  std::vector<float> d2;
  if (ix.candidate_cloud->empty()) return idx;
  auto& q = in.keypoints->points[k];
  ix.candidate_tree->radiusSearch(pcl::PointXYZ(q[0], q[1], q[2]), p.search_radius, idx, d2);
  std::sort(idx.begin(), idx.end());
  if (p.negative_share < 1 && !in.candidates->label.empty()) {
    // A hash of (seed, QPoint, OPoint) decides, so the sample set is the same on any
    // number of threads and for both feature stages.
    const auto& label = in.candidates->label;
    idx.erase(std::remove_if(idx.begin(), idx.end(), [&](int j) {
                if (label[j] > 0) return false;
                const uint64_t h = fmix64(p.seed ^ (static_cast<uint64_t>(k) * 0x9e3779b97f4a7c15ull) ^
                                          (static_cast<uint64_t>(j) * 0xc2b2ae3d27d4eb4full));
                return static_cast<double>(h >> 11) / 9007199254740992.0 >= p.negative_share;
              }),
              idx.end());
  }
  return idx;
}

void head(const Inputs& in, const std::vector<int>& blob, float& h, float& theta) {
  double z = 0, nx = 0, ny = 0, nz = 0;
  for (int i : blob) {
    z += (*in.scene->cloud)[i].z;
    const auto& n = (*in.normals->normals)[i];
    nx += n.normal_x; ny += n.normal_y; nz += n.normal_z;
  }
  h = static_cast<float>(z / static_cast<double>(blob.size()));
  double norm = std::sqrt(nx * nx + ny * ny + nz * nz);
  theta = norm > 0 ? static_cast<float>(std::acos(std::max(-1.0, std::min(1.0, nz / norm)))) : static_cast<float>(M_PI / 2);
}

PointFpfh point_fpfh(const Inputs& in, const std::vector<char>& wanted, double radius, int threads) {
  const auto& cloud = *in.scene->cloud;
  const auto& n = *in.normals->normals;
  pcl::PointCloud<pcl::PointXYZ>::Ptr pts(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr nor(new pcl::PointCloud<pcl::Normal>);
  PointFpfh f;
  f.row.assign(cloud.size(), -1);
  pcl::IndicesPtr idx(new pcl::Indices);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!std::isfinite(n[i].normal_x) || !std::isfinite(n[i].normal_y) || !std::isfinite(n[i].normal_z)) continue;
    if (i < wanted.size() && wanted[i]) {
      f.row[i] = static_cast<int>(idx->size());
      idx->push_back(static_cast<int>(pts->size()));
    }
    pts->push_back(pcl::PointXYZ(cloud[i].x, cloud[i].y, cloud[i].z));
    nor->push_back(n[i]);
  }
  if (idx->empty()) return f;
  pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> est(static_cast<unsigned>(std::max(1, threads)));
  est.setInputCloud(pts);
  est.setInputNormals(nor);
  est.setIndices(idx);
  est.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>(false)));
  est.setRadiusSearch(radius);
  pcl::PointCloud<pcl::FPFHSignature33> out;
  est.compute(out);
  if (out.size() != idx->size()) throw Error("scene '" + in.scene->id + "': FPFH gave " + std::to_string(out.size()) +
                                             " signatures for " + std::to_string(idx->size()) + " points");
  f.h.resize(out.size() * kFpfhBins);
  for (std::size_t r = 0; r < out.size(); ++r) std::copy(out[r].histogram, out[r].histogram + kFpfhBins, f.h.data() + r * kFpfhBins);
  return f;
}

std::size_t blob_fpfh(const PointFpfh& f, const std::vector<int>& blob, float* out) {
  double sum[kFpfhBins] = {};
  std::size_t used = 0;
  for (int i : blob) {
    const int r = i >= 0 && static_cast<std::size_t>(i) < f.row.size() ? f.row[i] : -1;
    if (r < 0) continue;
    const float* h = f.h.data() + static_cast<std::size_t>(r) * kFpfhBins;
    bool finite = true;
    for (int b = 0; b < kFpfhBins; ++b) finite = finite && std::isfinite(h[b]);
    if (!finite) continue;
    for (int b = 0; b < kFpfhBins; ++b) sum[b] += h[b];
    ++used;
  }
  for (int b = 0; b < kFpfhBins; ++b) out[b] = used ? static_cast<float>(sum[b] / static_cast<double>(used)) : 0.f;
  return used;
}

}  // namespace ctx3d::context
