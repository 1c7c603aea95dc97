// Triangle meshes (PLY with faces: ScanNet's _vh_clean_2.ply, any reconstructed room) and
// uniform sampling of their surface, so a mesh enters the pipeline as a scan of the
// density the graph asks for, not at whatever spacing its vertices happen to have.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace ctx3d::mesh {

struct Mesh {
  std::vector<std::array<float, 3>> vertex;
  std::vector<uint32_t> rgb;                  // packed 0x00RRGGBB per vertex
  std::vector<std::array<uint32_t, 3>> face;  // triangles (polygons fanned)
  std::size_t dropped_faces = 0;              // degenerate or with an out-of-range index
};

// Faces in a PLY header (0 for a point cloud); throws ctx3d::Error naming the file when the
// header is not PLY.
std::size_t ply_face_count(const std::string& path);

// Reads vertices, colours and faces; throws ctx3d::Error naming the file.
Mesh read_ply(const std::string& path);

struct Sample {
  float x, y, z;
  uint32_t rgb;
  uint32_t vertex;  // the triangle's vertex nearest the sample (its labels go to the sample)
};

// Points on the surface, uniformly by area, about one per spacing^2 (stochastic rounding per
// triangle; the same seed gives the same points). Colours are interpolated.
std::vector<Sample> sample_surface(const Mesh& m, double spacing, uint64_t seed, std::size_t max_points);

}  // namespace ctx3d::mesh
