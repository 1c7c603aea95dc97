// Dataset layouts scene.read knows besides single cloud files: ScanNet scans (a folder
// sceneXXXX_YY with the _vh_clean_2.ply mesh, segments, aggregation and the .txt holding
// axisAlignment and sceneType) and S3DIS rooms (Area_N/ROOM/ROOM.txt with
// Annotations/CLASS_K.txt per object). Both arrive z-up; the scene says so
// (info["frame"] = "z_up") so scene.transform only finds the floor height.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "../common/label_map.hpp"
#include "ctx3d/artifacts.hpp"

namespace ctx3d::datasets {

enum class Layout { None, ScanNet, S3dis };
const char* layout_name(Layout l);

// The layout of one scan/room folder (None when it is neither).
Layout detect(const std::filesystem::path& dir);
// The scan/room folders inside a container (ScanNet's scans/, an S3DIS Area_N, the S3DIS
// root holding Area_*), sorted naturally; `pattern` filters their names ('*', '?').
// Empty when `dir` holds none.
std::vector<std::filesystem::path> expand(const std::filesystem::path& dir, const std::string& pattern);

struct Options {
  bool sample_mesh = true;      // ScanNet: sample the mesh surface (false: its vertices)
  double sample_spacing = 0.01; // metres between surface samples
  std::size_t max_points = 50000000;
  const LabelMap* classes = nullptr;
  const LabelMap* places = nullptr;
};

struct Loaded {
  std::shared_ptr<Scene> scene;
  std::vector<std::string> files;  // every file read, for the run's provenance
};

// The scene id a scan/room gets: ScanNet's scan name, Area_N_ROOM for S3DIS.
std::string default_id(Layout l, const std::filesystem::path& dir);

Loaded load(Layout l, const std::filesystem::path& dir, const Options& o);

// Shared with the PLY-mesh path of scene.read: class names through the map, recording
// what was renamed in scene.info["class_synonyms"].
void apply_class_map(Scene& s, const std::string& dataset, const LabelMap* map);
// Whole-room scans have no single sensor position; normals are oriented towards the scene's
// sensor_origin, so it is set inside the room: the centre of the points' x/y bounds, 1.5 m
// above the lowest points (info["sensor_origin"] says so).
void set_virtual_sensor(Scene& s);
// A dataset's room type -> ctx3d's place name (the map's row, else lower case, '_' for blanks).
std::string map_place(const std::string& dataset, const std::string& type, const LabelMap* map);

}  // namespace ctx3d::datasets
