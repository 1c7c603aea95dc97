// scene.resample — every scan to one point spacing before anything looks at it (issue #14,
// density-independent preprocessing): a voxel grid of edge `spacing`, aligned to the
// origin of the scene's current frame, and one point per occupied voxel at the centroid of
// its points, with their mean colour, the majority label, and the majority instance id
// among the points of that label (so labels and instances stay consistent). The removed
// points (scene.remove_objects) go through the same grid with their own labels and
// instances. Voxels are output in order of their integer keys, so the result does not
// depend on the input's point order or on threads. spacing = 0 keeps the scan as it is.
// The spacing before and after (median nearest-neighbour distance, spacing.hpp) goes into
// the scene's info (spacing, spacing_measured), the node's info and metrics.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"
#include "provenance.hpp"
#include "spacing.hpp"

using namespace ctx3d;

namespace {

constexpr double kSparse = 1.5;  // measured > 1.5 x spacing: the scan is sparser than the target

struct Voxelised {
  Cloud::Ptr cloud{new Cloud};
  std::vector<uint32_t> instance;
  std::size_t dropped = 0;  // non-finite points
};

// The most frequent value of v[first, last) (indices into `of`), the smallest on a tie.
template <class Get>
uint32_t majority(const std::vector<uint32_t>& order, std::size_t a, std::size_t b, Get get, std::vector<uint32_t>& scratch) {
  scratch.clear();
  for (std::size_t j = a; j < b; ++j) scratch.push_back(get(order[j]));
  std::sort(scratch.begin(), scratch.end());
  uint32_t best = scratch[0];
  std::size_t best_n = 0;
  for (std::size_t j = 0; j < scratch.size();) {
    std::size_t e = j;
    while (e < scratch.size() && scratch[e] == scratch[j]) ++e;
    if (e - j > best_n) best_n = e - j, best = scratch[j];
    j = e;
  }
  return best;
}

Voxelised voxelise(const Cloud& in, const std::vector<uint32_t>& ids, double leaf) {
  Voxelised out;
  const bool has_ids = !ids.empty();
  std::vector<std::array<int64_t, 3>> key(in.size());
  std::vector<uint32_t> order;
  order.reserve(in.size());
  const double inv = 1.0 / leaf;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const auto& p = in[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      ++out.dropped;
      continue;
    }
    key[i] = {static_cast<int64_t>(std::floor(p.x * inv)), static_cast<int64_t>(std::floor(p.y * inv)),
              static_cast<int64_t>(std::floor(p.z * inv))};
    order.push_back(static_cast<uint32_t>(i));
  }
  // By voxel key, then by point index: each voxel's points are summed in input order.
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return key[a] != key[b] ? key[a] < key[b] : a < b; });
  std::vector<uint32_t> scratch;
  for (std::size_t a = 0; a < order.size();) {
    std::size_t b = a;
    while (b < order.size() && key[order[b]] == key[order[a]]) ++b;
    double s[7] = {0, 0, 0, 0, 0, 0, 0};
    for (std::size_t j = a; j < b; ++j) {
      const auto& p = in[order[j]];
      s[0] += p.x, s[1] += p.y, s[2] += p.z, s[3] += p.r, s[4] += p.g, s[5] += p.b, s[6] += p.a;
    }
    const double n = static_cast<double>(b - a);
    pcl::PointXYZRGBL q;
    q.x = static_cast<float>(s[0] / n);
    q.y = static_cast<float>(s[1] / n);
    q.z = static_cast<float>(s[2] / n);
    q.r = static_cast<uint8_t>(std::lround(s[3] / n));
    q.g = static_cast<uint8_t>(std::lround(s[4] / n));
    q.b = static_cast<uint8_t>(std::lround(s[5] / n));
    q.a = static_cast<uint8_t>(std::lround(s[6] / n));
    q.label = majority(order, a, b, [&](uint32_t i) { return in[i].label; }, scratch);
    out.cloud->push_back(q);
    if (has_ids) {
      // The instance among the points that carry the voxel's label: a voxel labelled as an
      // object never takes the id 0 of background points it shares.
      const uint32_t label = q.label;
      std::vector<uint32_t> same;
      for (std::size_t j = a; j < b; ++j)
        if (in[order[j]].label == label) same.push_back(order[j]);
      out.instance.push_back(majority(same, 0, same.size(), [&](uint32_t i) { return ids[i]; }, scratch));
    }
    a = b;
  }
  out.cloud->width = static_cast<uint32_t>(out.cloud->size());
  out.cloud->height = 1;
  out.cloud->is_dense = true;
  return out;
}

class Resample : public Stage {
 public:
  static constexpr In<Scene> kIn{"scene"};
  static constexpr Out<Scene> kOut{"scene"};
  static constexpr Par<double> kSpacing{"spacing"};
  static constexpr Par<int> kMeasure{"measure_points"};

  static StageSpec spec() {
    return StageSpec("scene.resample",
                     "Voxel-grid resampling to a target point spacing, so scans of any sensor enter normals and features "
                     "at one density: one point per occupied voxel (edge = spacing, aligned to the frame's origin) at "
                     "the centroid of its points, mean colour, majority label, majority instance id of that label; the "
                     "removed points the same way. Records the spacing before and after (median nearest-neighbour "
                     "distance) in the scene's info; warns when the scan is sparser than the target.")
        .input(kIn, "the scene (any frame; the world frame keeps the grid the same for every scan)")
        .output(kOut, "the resampled scene; info: spacing (the target, 'keep' for 0), spacing_measured")
        .param(Param::Float(kSpacing, 0).with_unit("m").range(0, 10)
                   .describe("voxel edge: the target spacing (0: keep the scan as it is, only measure it)"))
        .param(Param::Int(kMeasure, 2000).range(10, 100000000)
                   .describe("points (evenly strided) whose nearest-neighbour distances give the measured spacing"))
        .with_version("1");
  }

  void run(Context& ctx) override {
    auto in = ctx.in(kIn);
    const std::string name = "scene '" + in->id + "'";
    if (in->cloud->empty()) throw Error(name + " has no points");
    if (!in->instance.empty() && in->instance.size() != in->cloud->size())
      throw Error(name + " has " + std::to_string(in->instance.size()) + " instance ids for " +
                  std::to_string(in->cloud->size()) + " points");
    if (!in->removed_instance.empty() && in->removed_instance.size() != in->removed->size())
      throw Error(name + " has " + std::to_string(in->removed_instance.size()) + " removed instance ids for " +
                  std::to_string(in->removed->size()) + " removed points");
    const double spacing = ctx.get(kSpacing);
    const auto sample = static_cast<std::size_t>(ctx.get(kMeasure));
    const double before = spacing::measure(in->cloud, sample);
    // A shallow copy: with spacing 0 the points, removed points and ids are the input's own.
    auto out = std::make_shared<Scene>(*in);
    std::size_t dropped = 0;
    if (spacing > 0) {
      auto v = voxelise(*in->cloud, in->instance, spacing);
      if (v.cloud->empty()) throw Error(name + " has no finite points");
      out->cloud = v.cloud;
      out->instance = std::move(v.instance);
      dropped += v.dropped;
      auto r = voxelise(*in->removed, in->removed_instance, spacing);
      out->removed = r.cloud;
      out->removed_instance = std::move(r.instance);
      dropped += r.dropped;
    }
    const double after = spacing > 0 ? spacing::measure(out->cloud, sample) : before;
    const std::string target = spacing > 0 ? provenance::num(spacing) : "keep";
    out->info["spacing"] = target;
    out->info["spacing_measured"] = provenance::num(after);
    if (spacing > 0) out->info["spacing_measured_input"] = provenance::num(before);
    ctx.info("spacing", target);
    ctx.info("spacing_measured", provenance::num(after));
    ctx.metric("spacing_measured_input", before);
    ctx.metric("spacing_measured", after);
    ctx.metric("points_input", static_cast<double>(in->cloud->size()));
    ctx.metric("points", static_cast<double>(out->cloud->size()));
    ctx.metric("removed_points", static_cast<double>(out->removed->size()));
    if (dropped) ctx.metric("non_finite_dropped", static_cast<double>(dropped));
    if (spacing > 0) {
      ctx.log(name + ": " + std::to_string(in->cloud->size()) + " -> " + std::to_string(out->cloud->size()) +
              " points, spacing " + provenance::num(before) + " -> " + provenance::num(after) + " m (target " + target + ")");
      if (before > kSparse * spacing)
        ctx.warn(name + " is sparser than the target spacing: its points are " + provenance::num(before) +
                 " m apart (median nearest-neighbour distance), more than 1.5 x " + target +
                 " m; resampling adds no points, so normals and features see a sparser scan than intended "
                 "(normals may fail: raise spacing or the normal radius)");
    }
    ctx.out(kOut, out);
  }
};

}  // namespace

CTX3D_PLUGIN("resample", "1.0", Resample)
