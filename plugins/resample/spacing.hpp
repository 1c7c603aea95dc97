// A scan's point spacing: the median nearest-neighbour distance over an evenly strided
// sample of its points. Shared by scene.resample (which records it) and scene.normals
// (radius=0, "auto", falls back to it). Header-only; needs PCL's kd-tree library.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include <pcl/kdtree/kdtree_flann.h>

#include "ctx3d/artifacts.hpp"

namespace ctx3d::spacing {

// Median distance from up to `sample` points (every (n / sample)-th, so the result does not
// depend on threads or seeds) to their nearest other point at a non-zero distance
// (duplicates are skipped). 0 when the cloud has fewer than two distinct points.
inline double measure(const Cloud::ConstPtr& cloud, std::size_t sample = 2000) {
  const std::size_t n = cloud ? cloud->size() : 0;
  if (n < 2 || sample == 0) return 0;
  pcl::KdTreeFLANN<pcl::PointXYZRGBL> tree(false);
  tree.setInputCloud(cloud);
  const std::size_t m = std::min(n, sample);
  std::vector<double> d;
  d.reserve(m);
  std::vector<int> idx;
  std::vector<float> d2;
  for (std::size_t k = 0; k < m; ++k) {
    const std::size_t i = static_cast<std::size_t>((static_cast<unsigned long long>(k) * n) / m);
    const auto& p = (*cloud)[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    // A few neighbours, so points duplicated in the scan do not count as spacing 0.
    const int found = tree.nearestKSearch(p, 8, idx, d2);
    for (int j = 0; j < found; ++j)
      if (static_cast<std::size_t>(idx[j]) != i && d2[j] > 0) {
        d.push_back(std::sqrt(static_cast<double>(d2[j])));
        break;
      }
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// A positive number recorded in a scene's info, else 0 ("keep", missing, unparsable).
inline double info_number(const Scene& s, const std::string& key) {
  auto it = s.info.find(key);
  if (it == s.info.end()) return 0;
  char* end = nullptr;
  double v = std::strtod(it->second.c_str(), &end);
  return end != it->second.c_str() && std::isfinite(v) && v > 0 ? v : 0;
}

}  // namespace ctx3d::spacing
