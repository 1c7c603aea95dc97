// Reading PCD/PLY files into ctx3d's point type, and writing coloured clouds that
// pcl_viewer and CloudCompare open.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "ctx3d/artifacts.hpp"

namespace ctx3d::cloudio {

struct ReadResult {
  Cloud::Ptr cloud{new Cloud};
  bool has_rgb = false, has_label = false;
  std::size_t total = 0;        // points in the file
  std::size_t nan_dropped = 0;  // points with a non-finite coordinate, removed
  uint32_t width = 0, height = 0;
  std::array<float, 3> origin{{0, 0, 0}};            // VIEWPOINT translation
  std::array<float, 4> orientation{{1, 0, 0, 0}};    // VIEWPOINT quaternion w x y z
  std::vector<std::string> fields;
};

// Throws ctx3d::Error naming the file for a missing, truncated or malformed file.
ReadResult read_cloud(const std::string& path);

// Colour maps for scalar fields: t in [0, 1] -> packed 0x00RRGGBB.
uint32_t turbo(double t);
uint32_t label_colour(uint32_t label);

struct ColouredCloud {
  std::vector<std::array<float, 3>> xyz;
  std::vector<uint32_t> rgb;      // packed 0x00RRGGBB
  std::vector<float> scalar;      // optional; written as a scalar field
  std::string scalar_name = "scalar";
};
// format "pcd" (binary: x y z rgb + scalar) or "ply" (binary little endian; the scalar
// as a property named scalar_<name>, which CloudCompare shows as a scalar field).
void write_coloured(const std::string& path, const ColouredCloud& c, const std::string& format);

}  // namespace ctx3d::cloudio
