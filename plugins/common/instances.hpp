// Objects as instances, not labels: the points of one class grouped into connected
// objects. A scan's own instance ids are used when it has them (Scene::instance); otherwise
// the class's points are clustered by Euclidean distance (two points closer than the
// tolerance belong to the same object), on a hash grid so no PCL library is needed.
// The points scene.remove_objects took out (Scene::removed) are objects too: they are
// where the object stood. Header-only; used by the evaluator, the renderer and the
// removal stage, so all three see the same objects.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "ctx3d/artifacts.hpp"

namespace ctx3d::instances {

using P3 = std::array<float, 3>;

struct Instance {
  uint32_t id = 0;             // 1, 2, ... within the scene, in order of the first point
  std::string cls;             // class name
  bool removed = false;        // its points are the scene's removed points
  std::vector<P3> points;
  std::vector<uint32_t> index; // into cloud (or into removed, when removed)
  P3 centre{{0, 0, 0}};        // mean of the points
  P3 lo{{0, 0, 0}}, hi{{0, 0, 0}};
  float radius = 0;            // largest distance of a point from the centre
};

namespace detail {
struct Key {
  long long x, y, z;
  bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct KeyHash {
  std::size_t operator()(const Key& k) const {
    return static_cast<std::size_t>(k.x * 73856093ll ^ k.y * 19349663ll ^ k.z * 83492791ll);
  }
};
inline Key key(const P3& p, double cell) {
  return {static_cast<long long>(std::floor(p[0] / cell)), static_cast<long long>(std::floor(p[1] / cell)),
          static_cast<long long>(std::floor(p[2] / cell))};
}

// Connected components of pts under "closer than tol"; returns a component per point.
inline std::vector<uint32_t> components(const std::vector<P3>& pts, double tol) {
  std::unordered_map<Key, std::vector<uint32_t>, KeyHash> grid;
  for (uint32_t k = 0; k < pts.size(); ++k) grid[key(pts[k], tol)].push_back(k);
  std::vector<uint32_t> comp(pts.size(), UINT32_MAX);
  uint32_t next = 0;
  double t2 = tol * tol;
  std::vector<uint32_t> stack;
  for (uint32_t s = 0; s < pts.size(); ++s) {
    if (comp[s] != UINT32_MAX) continue;
    comp[s] = next;
    stack.assign(1, s);
    while (!stack.empty()) {
      uint32_t a = stack.back();
      stack.pop_back();
      Key c = key(pts[a], tol);
      for (long long dx = -1; dx <= 1; ++dx)
        for (long long dy = -1; dy <= 1; ++dy)
          for (long long dz = -1; dz <= 1; ++dz) {
            auto it = grid.find({c.x + dx, c.y + dy, c.z + dz});
            if (it == grid.end()) continue;
            for (uint32_t b : it->second) {
              if (comp[b] != UINT32_MAX) continue;
              double ex = pts[a][0] - pts[b][0], ey = pts[a][1] - pts[b][1], ez = pts[a][2] - pts[b][2];
              if (ex * ex + ey * ey + ez * ez <= t2) {
                comp[b] = next;
                stack.push_back(b);
              }
            }
          }
    }
    ++next;
  }
  return comp;
}

inline void finish(Instance& in) {
  double c[3] = {0, 0, 0};
  in.lo = in.hi = in.points[0];
  for (auto& p : in.points)
    for (int k = 0; k < 3; ++k) {
      c[k] += p[k];
      in.lo[k] = std::min(in.lo[k], p[k]);
      in.hi[k] = std::max(in.hi[k], p[k]);
    }
  for (int k = 0; k < 3; ++k) in.centre[k] = static_cast<float>(c[k] / static_cast<double>(in.points.size()));
  double r2 = 0;
  for (auto& p : in.points) {
    double ex = p[0] - in.centre[0], ey = p[1] - in.centre[1], ez = p[2] - in.centre[2];
    r2 = std::max(r2, ex * ex + ey * ey + ez * ez);
  }
  in.radius = static_cast<float>(std::sqrt(r2));
}

// Instances among the points of one cloud whose label is in `labels`.
inline void group(const Cloud& cloud, const std::vector<uint32_t>& ids, const std::vector<uint32_t>& labels,
                  const std::string& cls, bool removed, double tol, std::size_t min_points, std::vector<Instance>& out) {
  std::vector<P3> pts;
  std::vector<uint32_t> idx;
  for (uint32_t k = 0; k < cloud.size(); ++k) {
    const auto& q = cloud[k];
    if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z)) continue;
    if (std::find(labels.begin(), labels.end(), q.label) == labels.end()) continue;
    pts.push_back({q.x, q.y, q.z});
    idx.push_back(k);
  }
  if (pts.empty()) return;
  std::vector<uint32_t> comp;
  bool own_ids = ids.size() == cloud.size();
  if (own_ids) {
    // The scan's instance ids; points without one (0) are clustered among themselves.
    std::vector<P3> loose;
    std::vector<uint32_t> loose_at;
    std::map<uint32_t, uint32_t> remap;
    comp.assign(pts.size(), 0);
    for (uint32_t k = 0; k < pts.size(); ++k) {
      uint32_t id = ids[idx[k]];
      if (id == 0) {
        loose.push_back(pts[k]);
        loose_at.push_back(k);
        continue;
      }
      auto it = remap.emplace(id, static_cast<uint32_t>(remap.size())).first;
      comp[k] = it->second;
    }
    auto lc = components(loose, tol);
    auto base = static_cast<uint32_t>(remap.size());
    for (uint32_t k = 0; k < loose.size(); ++k) comp[loose_at[k]] = base + lc[k];
  } else {
    comp = components(pts, tol);
  }
  std::map<uint32_t, Instance> by;  // ordered by component number = order of first point
  for (uint32_t k = 0; k < pts.size(); ++k) {
    auto& in = by[comp[k]];
    in.points.push_back(pts[k]);
    in.index.push_back(idx[k]);
  }
  // A fragment smaller than min_points (a few stray labelled points) is not an object,
  // unless it is all the class has.
  std::size_t largest = 0;
  for (auto& kv : by) largest = std::max(largest, kv.second.points.size());
  for (auto& kv : by) {
    auto& in = kv.second;
    if (in.points.size() < min_points && in.points.size() < largest) continue;
    in.cls = cls;
    in.removed = removed;
    finish(in);
    out.push_back(std::move(in));
  }
}
}  // namespace detail

struct Options {
  double tolerance = 0.05;     // metres: points closer than this are one object
  std::size_t min_points = 10; // smaller fragments are dropped (unless the class has nothing else)
};

// Every instance of class `cls` in the scene: its own points and those removed from it.
inline std::vector<Instance> of_class(const Scene& s, const std::string& cls, const Options& o = {}) {
  std::vector<Instance> out;
  auto labels = s.labels_of(cls);
  if (labels.empty()) return out;
  detail::group(*s.cloud, s.instance, labels, cls, false, o.tolerance, o.min_points, out);
  if (s.removed) detail::group(*s.removed, s.removed_instance, labels, cls, true, o.tolerance, o.min_points, out);
  for (std::size_t k = 0; k < out.size(); ++k) out[k].id = static_cast<uint32_t>(k + 1);
  return out;
}

// Distance from q to the nearest point of the instance.
inline double distance(const Instance& in, const P3& q) {
  double best = 1e300;
  for (auto& p : in.points) {
    double ex = p[0] - q[0], ey = p[1] - q[1], ez = p[2] - q[2];
    best = std::min(best, ex * ex + ey * ey + ez * ez);
  }
  return std::sqrt(best);
}

}  // namespace ctx3d::instances
