// The synthetic rooms' exact geometry (scene.synthesize's parts.csv, world frame) and the
// distance of a point to a part's surface, for tests that check points against the source.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "ctx3d/kernel/util.hpp"

namespace synth_parts {
using ctx3d::split;

struct PartRow {
  uint32_t label;
  bool box;
  double lo[3], hi[3];
};
std::vector<PartRow> read_parts(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<PartRow> out;
  while (std::getline(in, line)) {
    auto c = split(line, ',');
    PartRow r;
    r.label = static_cast<uint32_t>(std::stoul(c[0]));
    r.box = c[1] == "box";
    for (int k = 0; k < 3; ++k) r.lo[k] = std::stod(c[2 + k]), r.hi[k] = std::stod(c[5 + k]);
    out.push_back(r);
  }
  return out;
}
// Distance from a point to the surface of a part.
double surface_distance(const PartRow& r, const double q[3]) {
  if (r.box) {
    double out = 0, in = 1e9;
    for (int k = 0; k < 3; ++k) {
      double d = std::max({r.lo[k] - q[k], 0.0, q[k] - r.hi[k]});
      out += d * d;
      in = std::min({in, q[k] - r.lo[k], r.hi[k] - q[k]});
    }
    return out > 0 ? std::sqrt(out) : std::max(0.0, in);
  }
  double cx = (r.lo[0] + r.hi[0]) / 2, cy = (r.lo[1] + r.hi[1]) / 2, rad = (r.hi[0] - r.lo[0]) / 2;
  double radial = std::hypot(q[0] - cx, q[1] - cy) - rad;
  double below = r.lo[2] - q[2], above = q[2] - r.hi[2];
  double axial = std::max(below, above);
  if (radial <= 0 && axial <= 0) return std::min(-radial, -axial);
  return std::hypot(std::max(radial, 0.0), std::max(axial, 0.0));
}
}  // namespace synth_parts
