// Generated rooms written in the layouts of public datasets, so the dataset readers of
// scene.read (and a user's own tools) can be tested on files whose answer is known:
// ScanNet (a triangle mesh of the room's boxes and cylinders, segments, an aggregation
// with ScanNet's raw category names, a .txt with axisAlignment and sceneType) and S3DIS
// (the registered scan in a z-up area frame, one Annotations/CLASS_K.txt per object).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "layout.hpp"

namespace synth {

struct ExportPoint {
  float x, y, z;  // world frame
  uint8_t r, g, b;
  uint32_t label;  // object index + 1, 0 = none
};

// What each dataset calls a generator class (so the class-synonym map is exercised) and
// its name for a place category.
std::string scannet_class(const std::string& cls);
std::string scannet_scene_type(const std::string& place);
std::string s3dis_class(const std::string& cls);
std::string s3dis_room(const std::string& place);

// Writes <dir>/<id>/ in ScanNet's layout. The mesh is stored rotated about z by `yaw` and
// shifted by (dx, dy); the .txt's axisAlignment undoes it. Returns the files written.
// Files are named relative to `dir`; `path_for(relative)` gives the path to write each to
// (the run's temporary name for it).
using PathFor = std::function<std::string(const std::string&)>;

std::vector<std::string> export_scannet(const PathFor& path_for, const std::string& dir, const std::string& id, const Layout& L,
                                        const std::string& place, double yaw, double dx, double dy);

// Writes <area_dir>/<room>/<room>.txt and <area_dir>/<room>/Annotations/CLASS_K.txt,
// points raised by z_offset (S3DIS floors are not at z = 0). Unlabelled points go to
// clutter_K. Returns the files written.
std::vector<std::string> export_s3dis(const PathFor& path_for, const std::string& area_dir, const std::string& room, const Layout& L,
                                      const std::vector<ExportPoint>& pts, double z_offset);

}  // namespace synth
