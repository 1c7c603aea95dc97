// The per-room numbers of place.features (plugins/place_learn), header-only so the tests
// check them on hand-made inputs: statistics of one class's context probabilities, the
// room's geometry from its points alone, and class names folded to column tokens.
#pragma once

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "ctx3d/artifacts.hpp"

namespace ctx3d::place_features {

// "trash bin" -> "trash_bin", "Computer-Mouse" -> "computer_mouse": lower case, every run
// of characters other than letters and digits becomes one '_', none at either end.
inline std::string token(const std::string& name) {
  std::string out;
  bool gap = false;
  for (unsigned char c : name) {
    if (std::isalnum(c)) {
      if (gap && !out.empty()) out += '_';
      out += static_cast<char>(std::tolower(c));
      gap = false;
    } else {
      gap = true;
    }
  }
  return out;
}

// The q-quantile (q in [0, 1]) with linear interpolation between order statistics
// (Hyndman-Fan type 7, numpy's default); 0 for no values.
inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  double pos = q * static_cast<double>(v.size() - 1);
  auto lo = static_cast<std::size_t>(std::floor(pos));
  std::size_t hi = std::min(lo + 1, v.size() - 1);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(lo), v.end());
  double a = v[lo];
  if (hi == lo) return a;
  double b = *std::min_element(v.begin() + static_cast<std::ptrdiff_t>(lo) + 1, v.end());
  return a + (pos - static_cast<double>(lo)) * (b - a);
}

// ---- context probabilities -------------------------------------------------------------
struct ClassStats {
  double sc = 0;                      // thesis eq. 4.3 at threshold 0.5
  double cov50 = 0, cov70 = 0, cov90 = 0;  // share of reached candidates with p >= 0.5 / 0.7 / 0.9
  double top10 = 0, top100 = 0;       // mean of the 10 / 100 highest p (all of them when fewer)
  double max = 0, mean = 0;
  std::size_t reached = 0;            // candidates the statistics are over
};

// Over the reached candidates only (reached empty: every candidate): the p of a candidate
// no sample reached is a fill value, not a prediction. With every candidate reached, sc
// equals place.score's Sc at threshold 0.5: mean p(C) · |C| / |candidates|, C = {p >= 0.5}.
inline ClassStats class_stats(const std::vector<float>& p, const std::vector<uint8_t>& reached) {
  std::vector<double> v;
  v.reserve(p.size());
  for (std::size_t k = 0; k < p.size(); ++k)
    if (reached.empty() || (k < reached.size() && reached[k])) v.push_back(p[k]);
  ClassStats s;
  s.reached = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end(), std::greater<double>());
  const double n = static_cast<double>(v.size());
  double sum = 0, sum50 = 0, n50 = 0, n70 = 0, n90 = 0;
  for (double x : v) {
    // Thresholds compared in float, the type p is stored in: p = 0.7f counts as >= 0.7.
    const float xf = static_cast<float>(x);
    sum += x;
    if (xf >= 0.5f) sum50 += x, n50 += 1;
    if (xf >= 0.7f) n70 += 1;
    if (xf >= 0.9f) n90 += 1;
  }
  s.sc = n50 > 0 ? (sum50 / n50) * (n50 / n) : 0.0;
  s.cov50 = n50 / n, s.cov70 = n70 / n, s.cov90 = n90 / n;
  auto top = [&](std::size_t k) {
    k = std::min(k, v.size());
    return std::accumulate(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), 0.0) / static_cast<double>(k);
  };
  s.top10 = top(10);
  s.top100 = top(100);
  s.max = v.front();
  s.mean = sum / n;
  return s;
}

// ---- geometry ----------------------------------------------------------------------------
constexpr double kCell = 0.10;        // m, the xy grid
constexpr double kFloorBelow = 0.15;  // m, a point below this is floor
constexpr double kFreeTop = 1.80;     // m, the band (kFloorBelow, kFreeTop) must be empty for free floor

struct Geometry {
  double floor_area = 0;      // m², grid cells holding a point with z < 0.15
  double footprint_area = 0;  // m², grid cells holding any point
  double aspect = 1;          // length / width (width at least one cell), >= 1
  double length = 0, width = 0;  // m, 2nd-98th percentile extents along the footprint's principal axes
  double ceiling = 0;         // m, 98th percentile of z
  double free_floor = 0;      // share of floor cells without a point at 0.15-1.8 m
  std::size_t points = 0;     // finite points used
};

// From the points of a cloud in the world frame (z up, floor at z = 0, metres); labels
// are never looked at.
inline Geometry room_geometry(const Cloud& cloud) {
  Geometry g;
  auto key = [](long long ix, long long iy) { return (static_cast<uint64_t>(ix) << 32) ^ (static_cast<uint64_t>(iy) & 0xffffffffull); };
  std::unordered_set<uint64_t> floor, blocked;
  std::unordered_map<uint64_t, std::pair<long long, long long>> footprint;
  std::vector<double> z;
  z.reserve(cloud.size());
  for (auto& q : cloud) {
    if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z)) continue;
    auto ix = static_cast<long long>(std::floor(q.x / kCell)), iy = static_cast<long long>(std::floor(q.y / kCell));
    uint64_t k = key(ix, iy);
    footprint.emplace(k, std::make_pair(ix, iy));
    if (q.z < kFloorBelow) floor.insert(k);
    else if (q.z <= kFreeTop) blocked.insert(k);
    z.push_back(q.z);
  }
  g.points = z.size();
  if (z.empty()) return g;
  const double cell_area = kCell * kCell;
  g.floor_area = static_cast<double>(floor.size()) * cell_area;
  g.footprint_area = static_cast<double>(footprint.size()) * cell_area;
  std::size_t free = 0;
  for (auto k : floor) free += !blocked.count(k);
  g.free_floor = floor.empty() ? 0.0 : static_cast<double>(free) / static_cast<double>(floor.size());
  g.ceiling = percentile(z, 0.98);
  // Principal axes of the occupied cells' centres (each cell once: scan density does not weigh).
  std::vector<std::pair<long long, long long>> cells;
  cells.reserve(footprint.size());
  for (auto& kv : footprint) cells.push_back(kv.second);
  std::sort(cells.begin(), cells.end());  // a fixed order: sums do not depend on hashing
  double mx = 0, my = 0;
  for (auto& c : cells) mx += (c.first + 0.5) * kCell, my += (c.second + 0.5) * kCell;
  mx /= static_cast<double>(cells.size()), my /= static_cast<double>(cells.size());
  double sxx = 0, syy = 0, sxy = 0;
  for (auto& c : cells) {
    double dx = (c.first + 0.5) * kCell - mx, dy = (c.second + 0.5) * kCell - my;
    sxx += dx * dx, syy += dy * dy, sxy += dx * dy;
  }
  double theta = 0.5 * std::atan2(2 * sxy, sxx - syy);  // major axis direction
  double ux = std::cos(theta), uy = std::sin(theta);
  std::vector<double> a, b;
  a.reserve(cells.size()), b.reserve(cells.size());
  for (auto& c : cells) {
    double x = (c.first + 0.5) * kCell, y = (c.second + 0.5) * kCell;
    a.push_back(x * ux + y * uy);
    b.push_back(-x * uy + y * ux);
  }
  double ea = percentile(a, 0.98) - percentile(a, 0.02), eb = percentile(b, 0.98) - percentile(b, 0.02);
  g.length = std::max(ea, eb);
  g.width = std::min(ea, eb);
  g.aspect = g.length / std::max(g.width, kCell);
  if (g.aspect < 1) g.aspect = 1;
  return g;
}

// Points of the cloud and of the removed points whose label is one of labels.
inline std::size_t labelled_points(const Scene& s, const std::vector<uint32_t>& labels) {
  if (labels.empty()) return 0;
  std::unordered_set<uint32_t> want(labels.begin(), labels.end());
  std::size_t n = 0;
  for (auto& q : *s.cloud) n += want.count(q.label);
  if (s.removed)
    for (auto& q : *s.removed) n += want.count(q.label);
  return n;
}

}  // namespace ctx3d::place_features
