// features.context_vfh — thesis Algorithm 3, factored. PCL's VFH (features/impl/vfh.hpp)
// has two parts: the 180 shape bins depend on the blob alone (pair features of each point
// against the blob's centroid and mean normal), and only the 128 viewpoint bins depend on
// the viewpoint, through d = normalize(viewpoint - centroid). So the shape part is computed
// once per blob, and each OPoint costs one dot product and one increment per blob point.
//
// Exactness: samples must equal pcl::VFHEstimation's bin for bin, so the arithmetic follows
// PCL's: the centroid from pcl::compute3DCentroid (its 4th component is 1, so d is
// normalised as a 4-vector with w = -1 and is not quite a unit vector), pair features from
// pcl::computePairFeatures, the dot product summed in the order of Eigen's 4-float
// reduction ((x + z) + y), the bin index computed in double, and every bin accumulated by
// repeated float additions in point order, as PCL does.
#include <cmath>

#include <pcl/common/centroid.h>
#include <pcl/features/pfh_tools.h>

#include "../common/context.hpp"
#include "shape_avx2.hpp"
#include "../common/parallel.hpp"
#include "../common/sizes.hpp"
#include "../resample/provenance.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

constexpr int kShapeBins = 45, kVpBins = 128;

// pcl::computePairFeatures for p1 = blob centroid, n1 = mean normal, inlined with the same
// float operations in the same order: Eigen's 4-float dot and squared norm sum as
// (x + z) + (y + w), cross3 is mul-then-sub per component, and the acos comparison that
// picks the source point is decided by |angle| unless the two are too close to call, when
// acosf decides exactly as PCL does.
inline float dot4(float ax, float ay, float az, float bx, float by, float bz) { return (ax * bx + az * bz) + ay * by; }

// f[1], f[2], f[3] as pcl::computePairFeatures; f[0] = atan2(*y0, *x0) is left to the
// caller, which bins it (shape_bin_f0) without calling atan2 for most points.
inline bool pair_features(const float p1[3], const float n1[3], const float p2[3], const float n2[3], float f[4],
                          float* y0, float* x0) {
  float dx = p2[0] - p1[0], dy = p2[1] - p1[1], dz = p2[2] - p1[2];
  f[3] = std::sqrt(dot4(dx, dy, dz, dx, dy, dz));
  if (f[3] == 0.0f) return false;
  float angle1 = dot4(n1[0], n1[1], n1[2], dx, dy, dz) / f[3];
  float angle2 = dot4(n2[0], n2[1], n2[2], dx, dy, dz) / f[3];
  float a1 = std::fabs(angle1), a2 = std::fabs(angle2);
  bool swap = std::fabs(a1 - a2) > 1e-5f ? a1 < a2 : std::acos(a1) > std::acos(a2);
  const float* u = n1;
  const float* t = n2;
  if (swap) {
    u = n2;
    t = n1;
    dx = -dx; dy = -dy; dz = -dz;
    f[2] = -angle2;
  } else {
    f[2] = angle1;
  }
  float vx = dy * u[2] - dz * u[1], vy = dz * u[0] - dx * u[2], vz = dx * u[1] - dy * u[0];
  float vn = std::sqrt(dot4(vx, vy, vz, vx, vy, vz));
  if (vn == 0.0f) return false;
  vx /= vn; vy /= vn; vz /= vn;
  float wx = u[1] * vz - u[2] * vy, wy = u[2] * vx - u[0] * vz, wz = u[0] * vy - u[1] * vx;
  f[1] = dot4(vx, vy, vz, t[0], t[1], t[2]);
  *y0 = dot4(wx, wy, wz, t[0], t[1], t[2]);
  *x0 = dot4(u[0], u[1], u[2], t[0], t[1], t[2]);
  return true;
}

// PCL's shape bin of a feature value f: floor(45 (f + pi) d_pi), in double, clamped.
inline int shape_bin(double f, double d_pi) {
  int raw = static_cast<int>(std::floor(kShapeBins * ((f + M_PI) * d_pi)));
  return std::max(std::min(raw, kShapeBins - 1), 0);
}

// atan2 in double to within 1e-7 rad: octant reduction and an odd polynomial of degree 15
// for atan on [0, 1] (fitted for ctx3d, max error 3.8e-8 there, checked on 1e7 points).
inline double atan2_close(double y, double x) {
  double ax = std::fabs(x), ay = std::fabs(y);
  double mn = std::min(ax, ay), mx = std::max(ax, ay);
  double a = mn / mx, s = a * a;
  double r = (((((((-0.0040545670071650093 * s + 0.021862957571515521) * s - 0.05591232719782574) * s +
                  0.096421974482630721) * s - 0.13908629647741594) * s + 0.1994656568665247) * s -
               0.33329860789833332) * s + 0.99999933558101894) * a;
  if (ay > ax) r = M_PI_2 - r;
  if (x < 0) r = M_PI - r;
  return y < 0 ? -r : r;
}

// The bin of f[0] = atan2f(y, x), exactly as PCL bins it. Bin edges are 2 pi / 45 apart
// (the first and last at -pi and pi); where the close value is more than kEdge (1e-5 rad,
// over 30x the worst error of atan2_close plus atan2f's own) from every edge, it lies in
// the same bin as atan2f's value. Nearer an edge, or for zero or non-finite input, atan2f
// decides, as in PCL.
constexpr double kEdge = 1e-5;
inline int shape_bin_f0(float y, float x, double d_pi, std::size_t& exact_calls) {
  if (std::fabs(x) + std::fabs(y) > 0) {  // false for zero and NaN
    double a = atan2_close(y, x);
    double t = kShapeBins * ((a + M_PI) * d_pi);
    double edge_dist = std::fabs(t - std::nearbyint(t)) * (2 * M_PI / kShapeBins);
    if (edge_dist > kEdge) return std::max(std::min(static_cast<int>(std::floor(t)), kShapeBins - 1), 0);
  }
  ++exact_calls;
  return shape_bin(std::atan2(y, x), d_pi);
}

// The blob's points and normals, gathered once in the blob's order (structure of arrays).
struct BlobPoints {
  std::vector<float> px, py, pz, nx, ny, nz;
  void gather(const Cloud& cloud, const pcl::PointCloud<pcl::Normal>& normals, const std::vector<int>& b) {
    const std::size_t n = b.size();
    for (auto* v : {&px, &py, &pz, &nx, &ny, &nz}) v->resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const auto& p = cloud[b[i]];
      const auto& q = normals[b[i]];
      px[i] = p.x; py[i] = p.y; pz[i] = p.z;
      nx[i] = q.normal_x; ny[i] = q.normal_y; nz[i] = q.normal_z;
    }
  }
};

// The 180 shape bins of VFH for one blob (the fourth 45-bin block, the distance
// component, stays zero: PCL's default size_component = false). Every point adds the
// same increment, so a bin's value depends only on its count: counted in integers, then
// looked up in `sums` (the float value after k additions, as PCL accumulates it).
// With simd, shape_avx2.cpp bins 8 points at a time and hands back the few it cannot
// decide exactly (kScalar), which the scalar code below bins; the result is the same.
void shape_histogram(const BlobPoints& bp, const Eigen::Vector4f& c, const Eigen::Vector4f& nc,
                     const std::vector<float>& sums, bool simd, float* out, std::size_t& exact_calls) {
  const float d_pi_f = 1.0f / (2.0f * static_cast<float>(M_PI));
  const double d_pi = d_pi_f;
  const float p1[3] = {c[0], c[1], c[2]}, n1[3] = {nc[0], nc[1], nc[2]};
  uint32_t counts[3 * kShapeBins] = {};
  const std::size_t n = bp.px.size();
  auto scalar = [&](std::size_t i) {
    float f[4], y0, x0;
    const float p2[3] = {bp.px[i], bp.py[i], bp.pz[i]};
    const float n2[3] = {bp.nx[i], bp.ny[i], bp.nz[i]};
    if (!pair_features(p1, n1, p2, n2, f, &y0, &x0)) return;
    ++counts[shape_bin_f0(y0, x0, d_pi, exact_calls)];
    ++counts[kShapeBins + shape_bin(f[1], d_pi)];
    ++counts[2 * kShapeBins + shape_bin(f[2], d_pi)];
  };
  std::size_t done = 0;
  if (simd && n >= 8) {
    thread_local std::vector<int32_t> b;
    b.resize(3 * n);
    done = vfh::shape_bins_avx2(bp.px.data(), bp.py.data(), bp.pz.data(), bp.nx.data(), bp.ny.data(), bp.nz.data(), n,
                                p1, n1, d_pi, kEdge, b.data(), b.data() + n, b.data() + 2 * n);
    for (std::size_t i = 0; i < done; ++i) {
      const int32_t b0 = b[i];
      if (b0 >= 0) {
        ++counts[b0];
        ++counts[kShapeBins + b[n + i]];
        ++counts[2 * kShapeBins + b[2 * n + i]];
      } else if (b0 == vfh::kScalar) {
        scalar(i);
      }
    }
  }
  for (std::size_t i = done; i < n; ++i) scalar(i);
  for (int k = 0; k < 3 * kShapeBins; ++k) out[k] = sums[counts[k]];
  std::fill(out + 3 * kShapeBins, out + 4 * kShapeBins, 0.f);
}

// PCL adds the same increment to a bin once per point, in float. The value after k
// additions is a function of k alone, so the viewpoint loop counts in integers and looks
// the value up here: exact, and free of the load-add-store chain of a float histogram.
std::vector<float> repeated_sums(float incr, std::size_t n) {
  std::vector<float> s(n + 1, 0.f);
  for (std::size_t k = 1; k <= n; ++k) s[k] = s[k - 1] + incr;
  return s;
}

// Viewpoint bins of n normals for one direction d. PCL's index is floor((dot + 1) * 64)
// in double; since dot * 64 is exact in float and 64 is an integer, that equals
// floor(dot * 64) + 64, computed here in float (vectorisable). A negative index (dot < -1)
// lands in the last bin, as PCL's cast of a negative floor to size_t does.
// Bin indices first (a plain loop the compiler vectorises), then counts in four lane
// histograms so consecutive increments of one bin do not wait on each other.
inline void viewpoint_bins(const float* nx, const float* ny, const float* nz, std::size_t n, float dx, float dy,
                           float dz, int* bins) {
  for (std::size_t i = 0; i < n; ++i) {
    const float u = ((nx[i] * dx + nz[i] * dz) + ny[i] * dy) * 64.0f;
    int t = static_cast<int>(u);
    t -= static_cast<float>(t) > u;  // floor
    int b = t + 64;
    b = b < 0 ? kVpBins - 1 : b;
    bins[i] = b > kVpBins - 1 ? kVpBins - 1 : b;
  }
}

template <class Count>
void viewpoint_counts(const int* bins, std::size_t n, Count* counts /* 4 x kVpBins */) {
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    ++counts[bins[i]];
    ++counts[kVpBins + bins[i + 1]];
    ++counts[2 * kVpBins + bins[i + 2]];
    ++counts[3 * kVpBins + bins[i + 3]];
  }
  for (; i < n; ++i) ++counts[bins[i]];
}

template <class Count>
void viewpoint_histogram(const float* nx, const float* ny, const float* nz, std::size_t n, const float d[3],
                         const std::vector<float>& sums, int* bins, float* hv) {
  Count counts[4 * kVpBins] = {};
  viewpoint_bins(nx, ny, nz, n, d[0], d[1], d[2], bins);
  viewpoint_counts(bins, n, counts);
  for (int bin = 0; bin < kVpBins; ++bin)
    hv[bin] = sums[static_cast<std::size_t>(counts[bin]) + counts[kVpBins + bin] + counts[2 * kVpBins + bin] +
                   counts[3 * kVpBins + bin]];
}

class ContextVfh : public Stage {
 public:
  static constexpr Par<bool> kSimd{"simd"};

  static StageSpec spec() {
    StageSpec s("features.context_vfh",
                "Context features [h, theta, VFH_308(blob, viewpoint = OPoint)] for every QPoint and every candidate "
                "OPoint within S; exactly pcl::VFHEstimation's values, with the shape part computed once per blob.");
    context::declare(s);
    s.with_version("2");  // 2: samples carry their provenance
    s.chunkable_output(context::kSamples);
    s.param(Param::Bool(kSimd, true).describe("AVX2 for the shape bins where the CPU has it (false: baseline code; the samples are identical)"));
    return s;
  }

  void run(Context& ctx) override {
    auto in = context::read_inputs(ctx);
    auto p = context::read_params(ctx);
    auto ix = context::build_index(in);
    const auto& L = p.layout;
    const Cloud& cloud = *in.scene->cloud;
    const auto& normals = *in.normals->normals;
    const std::size_t nq = in.keypoints->index.size();
    const bool simd = ctx.get(kSimd) && vfh::have_avx2();
    // Pass 1: blobs and OPoints of every QPoint, so samples can be written in place.
    struct Q {
      std::vector<int> blob, ops;
      context::Counters c;
      std::size_t first = 0;        // first sample row
      std::size_t exact_atan2 = 0;  // shape points near a bin edge of f0 (atan2f decided)
    };
    std::vector<Q> qs(nq);
    parallel_for(ctx, nq, [&](std::size_t k) {
      auto& q = qs[k];
      q.blob = context::blob(in, ix, p, k, q.c);
      if (static_cast<int>(q.blob.size()) < p.min_blob_points) {
        ++q.c.small_blobs;
        q.blob.clear();
        return;
      }
      q.ops = context::opoints(in, ix, p, k);
      if (q.ops.empty()) { ++q.c.no_opoints; q.blob.clear(); return; }
      ++q.c.blobs;
    });
    std::size_t rows = 0;
    for (auto& q : qs) { q.first = rows; rows += q.ops.size(); }
    context::PointFpfh fpfh;  // block fpfh: every blob point's signature, once per scene
    if (L.fpfh) {
      std::vector<char> wanted(cloud.size(), 0);
      for (auto& q : qs)
        for (int i : q.blob) wanted[i] = 1;
      fpfh = context::point_fpfh(in, wanted, p.fpfh_radius, ctx.threads());
    }
    // The output whole, or (ctx3d run --chunks) in chunks of whole QPoints of about
    // chunk_rows rows each, made and handed over one after another: the same rows in the
    // same order either way.
    const std::size_t chunk_rows = ctx.chunk_rows(context::kSamples);
    std::vector<std::size_t> cut{0};  // QPoint k0 of each part, then nq
    for (std::size_t k = 0, part_rows = 0; chunk_rows > 0 && k < nq; ++k) {
      part_rows += qs[k].ops.size();
      if (part_rows >= chunk_rows && k + 1 < nq) cut.push_back(k + 1), part_rows = 0;
    }
    cut.push_back(nq);
    for (std::size_t part = 0; part + 1 < cut.size(); ++part) {
      const std::size_t k0 = cut[part], k1 = cut[part + 1];
      const std::size_t row0 = k0 < nq ? qs[k0].first : rows, part_rows = (k1 < nq ? qs[k1].first : rows) - row0;
      auto out = std::make_shared<Samples>();
      out->dim = L.dim;
      out->blocks = L.blocks;
      out->scene_ids = {in.scene->id};
      provenance::add_context_vfh(out->provenance, *in.scene, *in.normals, "features.context_vfh", ctx.get(sizes::kObjectSize),
                                  p.blob_radius, p.search_radius, L.blocks,
                                  L.fpfh ? p.fpfh_radius : 0);
      out->x.resize(part_rows * L.dim);  // every element is written below
      out->y.resize(part_rows);
      out->scene.assign(part_rows, 0);
      out->qpoint.resize(part_rows);
      out->candidate.resize(part_rows);
      // Pass 2: every blob's samples, written straight into the output.
      parallel_for(ctx, k1 - k0, [&](std::size_t kk) {
        const std::size_t k = k0 + kk;
        auto& q = qs[k];
        if (q.ops.empty()) return;
        const auto& b = q.blob;
        float h, theta;
        context::head(in, b, h, theta);
        Eigen::Vector4f c;
        pcl::compute3DCentroid(cloud, b, c);
        Eigen::Vector4f nc = Eigen::Vector4f::Zero();
        for (int i : b) nc.noalias() += normals[i].getNormalVector4fMap();
        nc /= static_cast<float>(b.size());
        const std::size_t n = b.size();
        BlobPoints bp;  // one gather of the blob for both parts
        bp.gather(cloud, normals, b);
        float shape[4 * kShapeBins], blob_fpfh[context::kFpfhBins];
        if (L.fpfh) context::blob_fpfh(fpfh, b, blob_fpfh);
        if (L.shape)
          shape_histogram(bp, c, nc, repeated_sums(100.0f / static_cast<float>(n - 1), n), simd, shape, q.exact_atan2);
        const auto& nx = bp.nx;
        const auto& ny = bp.ny;
        const auto& nz = bp.nz;
        std::vector<int> bins(n);
        const auto sums = repeated_sums(static_cast<float>(100.0 / static_cast<double>(n)), n);
        for (std::size_t s = 0; s < q.ops.size(); ++s) {
          const std::size_t row = q.first - row0 + s;
          const int j = q.ops[s];
          const auto& v = in.candidates->points[j];
          float* r = out->x.data() + row * L.dim;
          if (L.height) r[L.o_height] = h;
          if (L.orientation) r[L.o_orient] = theta;
          if (L.shape) std::copy(shape, shape + 4 * kShapeBins, r + L.o_shape);
          if (L.offset)
            for (int d = 0; d < 3; ++d) r[L.o_offset + d] = v[d] - c[d];
          if (L.fpfh) std::copy(blob_fpfh, blob_fpfh + context::kFpfhBins, r + L.o_fpfh);
          if (L.viewpoint) {
            Eigen::Vector4f d = Eigen::Vector4f(v[0], v[1], v[2], 0) - c;
            if (d[0] == 0 && d[1] == 0 && d[2] == 0) ++q.c.opoint_at_centroid;  // PCL's w = -1 keeps d finite
            d.normalize();
            const float dd[3] = {d[0], d[1], d[2]};
            // 16-bit lane counters while a lane cannot overflow them, else 32-bit.
            if (n < 4 * 65535) viewpoint_histogram<uint16_t>(nx.data(), ny.data(), nz.data(), n, dd, sums, bins.data(), r + L.o_vp);
            else viewpoint_histogram<uint32_t>(nx.data(), ny.data(), nz.data(), n, dd, sums, bins.data(), r + L.o_vp);
          }
          out->y[row] = in.candidates->label.empty() ? 0 : in.candidates->label[j];
          out->qpoint[row] = static_cast<uint32_t>(k);
          out->candidate[row] = static_cast<uint32_t>(j);
        }
        std::vector<int>().swap(q.blob);
      });
      if (chunk_rows > 0) ctx.output_chunk(context::kSamples, out);
      else ctx.out(context::kSamples, out);
    }
    context::Counters total;
    std::size_t exact_atan2 = 0;
    for (auto& q : qs) {
      total.add(q.c);
      exact_atan2 += q.exact_atan2;
    }
    ctx.metric("shape_points_binned_by_atan2f", static_cast<double>(exact_atan2));
    total.report(ctx);
    ctx.metric("samples", static_cast<double>(rows));
  }
};

}  // namespace

CTX3D_PLUGIN("context_vfh", "1.0", ContextVfh)
