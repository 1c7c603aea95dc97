// One rough object size d sets the defaults of every length in the method (SPEC,
// "Parameters"). Stages declare the length with default 0 meaning "derive from d";
// the ratios below are the project's choice, documented in docs/stages.md.
#pragma once

#include <string>

#include "ctx3d/stage.hpp"

namespace ctx3d::sizes {

constexpr double kLatticeStep = 0.5;     // candidate lattice step = d / 2
constexpr double kVoxelLeaf = 0.5;       // keypoint VoxelGrid leaf = d / 2
constexpr double kBlobRadius = 0.75;     // B: query blob radius = 0.75 d
constexpr double kSearchRadius = 1.5;    // S: OPoints within 1.5 d of a QPoint
constexpr double kOPointRadius = 0.5;    // r: positive if an object point lies within d / 2
constexpr double kFpfhRadius = 0.25;     // FPFH neighbours of a blob point within d / 4

// d itself: declared by object_size_param(), read with ctx.get(sizes::kObjectSize).
constexpr Par<double> kObjectSize{"object_size"};

inline ParamSpec object_size_param() {
  return Param::Float(kObjectSize, 0.3).with_unit("m").range(0.005, 10)
      .describe("rough size of the object class; sets the defaults of every length below");
}
inline ParamSpec derived_length(const std::string& name, double ratio, const std::string& what) {
  return Param::Float(name, 0).with_unit("m").range(0, 100)
      .describe(what + " (0: " + Param::format_number(ratio) + " x object_size)");
}
// From a typed handle, which the stage declares once for spec() and run().
inline ParamSpec derived_length(Par<double> h, double ratio, const std::string& what) {
  return derived_length(std::string(h.name), ratio, what);
}
inline double length(const Context& ctx, Par<double> h, double ratio) {
  double v = ctx.get(h);
  return v > 0 ? v : ratio * ctx.get(kObjectSize);
}
inline double length(const Context& ctx, const std::string& name, double ratio) {
  return length(ctx, Par<double>{name.c_str()}, ratio);
}

}  // namespace ctx3d::sizes
