// "Is any point within R of q?" for the candidate lattice, answered exactly as the
// nearest-neighbour test it replaces (PCL's KdTreeFLANN, FLANN's L2_Simple<float>) decides:
// the squared distance of a point is computed in float in FLANN's order
// ((q0 - p0)^2 + (q1 - p1)^2) + (q2 - p2)^2, and "the nearest point passes a monotone test"
// is "some point passes it". A uniform grid of columns over (x, y), each column's points
// sorted by z, is built in O(n) and queried in the 3 x 3 columns around q within |dz| <= h:
// the cost of a query no longer grows with the distance to the nearest point, which the
// kd-tree's did (a free cell metres from any surface visited hundreds of leaves).
// Exactness: the cell size h is R (1 + 1e-3) + 1e-6, so every point whose float distance
// passes a test against R (true distance < R (1 + 1e-6)) lies in those columns and z range;
// a coarser grid (kept to at most kMaxColumns columns) only costs time.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "../common/parallel.hpp"

namespace ctx3d::candidates {

using P3 = std::array<float, 3>;

// FLANN's L2_Simple<float> for 3 dimensions, term by term in its order.
inline float flann_d2(const P3& q, const P3& p) {
  float r = 0, d;
  d = q[0] - p[0];
  r += d * d;
  d = q[1] - p[1];
  r += d * d;
  d = q[2] - p[2];
  r += d * d;
  return r;
}

class PointGrid {
 public:
  static constexpr long long kMaxColumns = 1ll << 22;  // 32 MiB of column offsets at most

  // Non-finite points are left out: FLANN never accepts their (NaN or infinite) distance.
  PointGrid(Context& ctx, const std::vector<P3>& points, double radius) {
    h_ = std::max(radius * (1 + 1e-3) + 1e-6, 1e-6);
    std::vector<const P3*> finite;
    finite.reserve(points.size());
    double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    double hi[2] = {-lo[0], -lo[1]};
    for (auto& p : points)
      if (std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2])) {
        finite.push_back(&p);
        for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], double(p[k])), hi[k] = std::max(hi[k], double(p[k]));
      }
    if (finite.empty()) return;
    ox_ = lo[0], oy_ = lo[1];
    for (;;) {
      nx_ = static_cast<long long>(std::floor((hi[0] - ox_) / h_)) + 1;
      ny_ = static_cast<long long>(std::floor((hi[1] - oy_) / h_)) + 1;
      if (static_cast<double>(nx_) * static_cast<double>(ny_) <= static_cast<double>(kMaxColumns)) break;
      h_ *= 2;
    }
    // Counting sort by column, then each column by z (the order within a column decides
    // nothing: a query asks whether any point passes).
    std::vector<uint32_t> col(finite.size());
    start_.assign(static_cast<std::size_t>(nx_ * ny_) + 1, 0);
    for (std::size_t k = 0; k < finite.size(); ++k) {
      col[k] = static_cast<uint32_t>(column_of((*finite[k])[0], (*finite[k])[1]));
      ++start_[col[k] + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    pts_.resize(finite.size());
    {
      std::vector<std::size_t> next(start_.begin(), start_.end() - 1);
      for (std::size_t k = 0; k < finite.size(); ++k) pts_[next[col[k]]++] = *finite[k];
    }
    const std::size_t blocks = 256;
    const std::size_t per = (start_.size() - 1 + blocks - 1) / blocks;
    parallel_for(ctx, blocks, [&](std::size_t b) {
      for (std::size_t c = b * per; c < std::min(start_.size() - 1, (b + 1) * per); ++c)
        std::sort(pts_.begin() + start_[c], pts_.begin() + start_[c + 1], [](const P3& a, const P3& b) { return a[2] < b[2]; });
    });
  }

  bool empty() const { return pts_.empty(); }

  // Whether some point p has pass(flann_d2(q, p)); pass must hold only for distances the
  // grid was built for (at most its radius).
  template <class Pass>
  bool any(const P3& q, Pass&& pass) const {
    if (pts_.empty()) return false;
    long long ix = static_cast<long long>(std::floor((double(q[0]) - ox_) / h_));
    long long iy = static_cast<long long>(std::floor((double(q[1]) - oy_) / h_));
    const double zlo = double(q[2]) - h_, zhi = double(q[2]) + h_;
    for (long long x = std::max(0ll, ix - 1); x <= std::min(nx_ - 1, ix + 1); ++x)
      for (long long y = std::max(0ll, iy - 1); y <= std::min(ny_ - 1, iy + 1); ++y) {
        std::size_t c = static_cast<std::size_t>(x * ny_ + y);
        auto b = pts_.begin() + start_[c], e = pts_.begin() + start_[c + 1];
        if (b == e) continue;
        for (auto it = std::lower_bound(b, e, zlo, [](const P3& p, double z) { return double(p[2]) < z; });
             it != e && double((*it)[2]) <= zhi; ++it)
          if (pass(flann_d2(q, *it))) return true;
      }
    return false;
  }

 private:
  long long column_of(float x, float y) const {
    long long ix = std::min(nx_ - 1, std::max(0ll, static_cast<long long>(std::floor((double(x) - ox_) / h_))));
    long long iy = std::min(ny_ - 1, std::max(0ll, static_cast<long long>(std::floor((double(y) - oy_) / h_))));
    return ix * ny_ + iy;
  }
  double h_ = 1, ox_ = 0, oy_ = 0;
  long long nx_ = 0, ny_ = 0;
  std::vector<std::size_t> start_;
  std::vector<P3> pts_;
};

}  // namespace ctx3d::candidates
