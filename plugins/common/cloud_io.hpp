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
// The header is checked first (check_cloud_header), so a lying or garbage header fails
// at once instead of making PCL allocate or parse what the file does not hold.
ReadResult read_cloud(const std::string& path);

// The checks read_cloud makes before any data is parsed, for any reader of .pcd/.ply
// files (point clouds or PLY meshes); throws ctx3d::Error naming the file and what is
// wrong. PCD: known header keys in PCL's order, FIELDS/SIZE/TYPE/COUNT of one length, valid
// SIZE/TYPE pairs (F 4/8, U/I 1/2/4/8), COUNT >= 1, WIDTH x HEIGHT = POINTS, at most
// 2^31 - 1 points, a 7-number VIEWPOINT, and the data the header promises present (ascii:
// enough bytes and lines; binary: POINTS x point size bytes; binary_compressed: the
// block's uncompressed size equal to that and its compressed size within the file). PLY:
// the 'ply' magic, format ascii/binary_little_endian/binary_big_endian 1.0, well-formed
// element/property lines, an element vertex with x, y, z, the data every element (vertex,
// face, ...) needs present (binary: bytes; ascii: bytes and lines), and none of the vertex
// layouts PCL's PLY reader writes out of bounds on (list properties on vertices, colour
// bytes not as red green blue [alpha] in a row, obj_info num_cols x num_rows other than the
// vertex count, range_grid elements, repeated elements or properties).
void check_cloud_header(const std::string& path);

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
