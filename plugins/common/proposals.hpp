// The robot's question — where should I look first? — answered from candidate scores:
// greedy non-maximum suppression, best first, with the object size as the radius, so each
// proposal is a distinct place rather than the next lattice cell of the same blob.
// Equal scores are ordered by a seeded hash of the candidate index (not by index, which
// would favour one corner of the lattice). Header-only; the evaluator's success@k and the
// query stage use this one function.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <unordered_map>
#include <vector>

namespace ctx3d::proposals {

struct Proposal {
  std::size_t candidate = 0;  // index into the scene's candidates
  float score = 0;
  std::array<float, 3> at{{0, 0, 0}};
};

inline uint64_t mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// Candidate indices best first; equal scores in the seeded hash order, non-finite scores
// last (a NaN would break the sort's strict weak ordering). The proposals below and the
// evaluator's "top fraction" both rank with this one order.
inline std::vector<std::size_t> order(const std::vector<float>& score, uint64_t seed = 0) {
  std::vector<std::size_t> idx(score.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::vector<uint64_t> tie(score.size());
  for (std::size_t c = 0; c < tie.size(); ++c) tie[c] = mix(seed ^ mix(c));
  auto key_of = [&](std::size_t c) { return std::isfinite(score[c]) ? score[c] : -std::numeric_limits<float>::infinity(); };
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
    float sa = key_of(a), sb = key_of(b);
    return sa != sb ? sa > sb : tie[a] < tie[b];
  });
  return idx;
}

// Values kept in cubic cells of edge `cell`: near(p, f) calls f on every value in p's cell
// and the 26 around it (all within `cell` of p among them) until f returns true.
template <class T>
class Grid {
 public:
  explicit Grid(double cell) : cell_(cell) {}
  void add(const std::array<float, 3>& p, T v) { cells_[key(p)].push_back(v); }
  template <class F>
  bool near(const std::array<float, 3>& p, F&& f) const {
    auto kc = key(p);
    for (long long dx = -1; dx <= 1; ++dx)
      for (long long dy = -1; dy <= 1; ++dy)
        for (long long dz = -1; dz <= 1; ++dz) {
          auto it = cells_.find({kc[0] + dx, kc[1] + dy, kc[2] + dz});
          if (it == cells_.end()) continue;
          for (const T& v : it->second)
            if (f(v)) return true;
        }
    return false;
  }

 private:
  using Key = std::array<long long, 3>;
  struct KeyHash {
    std::size_t operator()(const Key& q) const {
      return static_cast<std::size_t>(q[0] * 73856093ll ^ q[1] * 19349663ll ^ q[2] * 83492791ll);
    }
  };
  Key key(const std::array<float, 3>& p) const {
    return {static_cast<long long>(std::floor(p[0] / cell_)), static_cast<long long>(std::floor(p[1] / cell_)),
            static_cast<long long>(std::floor(p[2] / cell_))};
  }
  double cell_;
  std::unordered_map<Key, std::vector<T>, KeyHash> cells_;
};

// Each finite score replaced by the mean of the finite scores within `radius` of its
// candidate (itself included): a place where many neighbouring cells score high outranks a
// lone high cell. Saturated probabilities (many cells near 1 over a room) leave greedy NMS
// choosing among equals; the mean prefers the broadest high region. radius <= 0: a copy.
inline std::vector<float> smooth(const std::vector<std::array<float, 3>>& pts, const std::vector<float>& score, double radius) {
  if (radius <= 0) return score;
  Grid<std::size_t> at(radius);
  for (std::size_t c = 0; c < pts.size() && c < score.size(); ++c)
    if (std::isfinite(score[c])) at.add(pts[c], c);
  std::vector<float> out(score.size(), std::numeric_limits<float>::quiet_NaN());
  double r2 = radius * radius;
  for (std::size_t c = 0; c < pts.size() && c < score.size(); ++c) {
    if (!std::isfinite(score[c])) continue;
    double sum = 0;
    std::size_t n = 0;
    at.near(pts[c], [&](std::size_t j) {
      double ex = pts[j][0] - pts[c][0], ey = pts[j][1] - pts[c][1], ez = pts[j][2] - pts[c][2];
      if (ex * ex + ey * ey + ez * ez <= r2) sum += score[j], ++n;
      return false;
    });
    out[c] = static_cast<float>(sum / static_cast<double>(n));
  }
  return out;
}

// Each finite score replaced by its rank among the finite scores, as a share in (0, 1]
// (ties share their mean rank; non-finite stay NaN). Any increasing transform of the scores
// gives the same ranks, so smoothing ranks does not depend on a ranking's scale (a
// probability, a distance, a rule's offset of -1000 outside its band).
inline std::vector<float> ranks(const std::vector<float>& score) {
  std::vector<std::size_t> idx;
  for (std::size_t c = 0; c < score.size(); ++c)
    if (std::isfinite(score[c])) idx.push_back(c);
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return score[a] < score[b]; });
  std::vector<float> out(score.size(), std::numeric_limits<float>::quiet_NaN());
  const double n = static_cast<double>(idx.size());
  for (std::size_t i = 0; i < idx.size();) {
    std::size_t j = i;
    while (j < idx.size() && score[idx[j]] == score[idx[i]]) ++j;
    const float share = static_cast<float>((static_cast<double>(i + j + 1) / 2.0) / n);  // mean of ranks i+1 .. j
    for (std::size_t k = i; k < j; ++k) out[idx[k]] = share;
    i = j;
  }
  return out;
}

// At most k proposals; candidates with reached[c] == 0 (no sample saw them) are skipped
// when `reached` is given and non-empty.
inline std::vector<Proposal> nms(const std::vector<std::array<float, 3>>& pts, const std::vector<float>& score,
                                 double radius, std::size_t k, uint64_t seed = 0,
                                 const std::vector<uint8_t>* reached = nullptr) {
  auto ranked = order(score, seed);
  Grid<std::size_t> kept_at(std::max(radius, 1e-6));  // indices into out
  std::vector<Proposal> out;
  double r2 = radius * radius;
  for (std::size_t c : ranked) {
    if (out.size() >= k) break;
    if (reached && !reached->empty() && !(*reached)[c]) continue;
    if (!std::isfinite(score[c])) continue;
    bool suppressed = kept_at.near(pts[c], [&](std::size_t j) {
      const auto& q = out[j].at;
      double ex = q[0] - pts[c][0], ey = q[1] - pts[c][1], ez = q[2] - pts[c][2];
      return ex * ex + ey * ey + ez * ez < r2;
    });
    if (suppressed) continue;
    kept_at.add(pts[c], out.size());
    out.push_back({c, score[c], pts[c]});
  }
  return out;
}

}  // namespace ctx3d::proposals
