// ctx3d-annotate (run as `ctx3d annotate SCENE`) — thesis Algorithm 2 with the mouse: the
// cloud opens in a PCL viewer, each shift+click on a point adds an object centre of the
// current class, and the centres file scene.annotate reads ("x y z class radius") is
// rewritten (temporary name, then rename) after every change, so quitting at any moment
// leaves a complete file. Centres are in the file's own frame, the frame scene.annotate
// sees when it comes straight after scene.read. An existing file is loaded and extended.
#include <pcl/common/centroid.h>
#include <pcl/visualization/pcl_visualizer.h>
#include <vtkLogger.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "../common/centres.hpp"
#include "../common/cloud_io.hpp"
#include "ctx3d/kernel/util.hpp"

using namespace ctx3d;
namespace fs = std::filesystem;

namespace {

const char* kUsage =
    "usage: ctx3d annotate SCENE [--out FILE] [--classes A,B,...] [--radius R] [--point-size N]\n"
    "  Opens SCENE (PCD or PLY) in a viewer. shift+click a point: add a centre of the current\n"
    "  class; n / N: next / previous class; d or BackSpace: remove the last centre;\n"
    "  [ / ]: radius smaller / larger; j: screenshot; q: quit. The file is written after every\n"
    "  change, in the format scene.annotate reads (x y z class radius, in SCENE's frame).\n"
    "  --out FILE       centres file (default: SCENE's name with .centres.txt, in the current folder);\n"
    "                   an existing file is loaded and extended\n"
    "  --classes LIST   comma-separated class names to cycle through (default: object)\n"
    "  --radius R       labelling radius in metres (default 0.05)\n"
    "  --point-size N   rendered point size in pixels (default 2)\n";

struct State {
  std::vector<centres::Centre> picks;
  std::vector<std::string> classes{"object"};
  std::size_t current = 0;
  double radius = 0.05;
  std::string out;
  pcl::visualization::PCLVisualizer* viewer = nullptr;
  std::size_t shapes = 0;  // spheres and labels drawn so far (ids pick_<k>, label_<k>)
};

std::array<double, 3> class_colour(const State& s, const std::string& cls) {
  auto it = std::find(s.classes.begin(), s.classes.end(), cls);
  uint32_t c = cloudio::label_colour(static_cast<uint32_t>(it - s.classes.begin()) + 1);
  return {((c >> 16) & 255) / 255.0, ((c >> 8) & 255) / 255.0, (c & 255) / 255.0};
}

void save(const State& s) {
  write_file_atomic(s.out, centres::format(s.picks));
}

void redraw(State& s) {
  auto& v = *s.viewer;
  for (std::size_t k = 0; k < s.shapes; ++k) {
    v.removeShape("pick_" + std::to_string(k));
    v.removeText3D("label_" + std::to_string(k));
  }
  s.shapes = s.picks.size();
  for (std::size_t k = 0; k < s.picks.size(); ++k) {
    auto& p = s.picks[k];
    auto col = class_colour(s, p.cls);
    pcl::PointXYZ c(static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z));
    std::string id = "pick_" + std::to_string(k);
    v.addSphere(c, p.radius, col[0], col[1], col[2], id);
    v.setShapeRenderingProperties(pcl::visualization::PCL_VISUALIZER_OPACITY, 0.55, id);
    pcl::PointXYZ at(c.x, c.y, c.z);  // the label floats at the centre, facing the camera
    v.addText3D(p.cls, at, std::max(0.005, p.radius * 0.25), col[0], col[1], col[2], "label_" + std::to_string(k));
  }
  // Only the scan may be picked: vtkPointPicker would otherwise snap a click to a vertex of
  // an earlier sphere or label.
  for (auto& kv : *v.getShapeActorMap()) kv.second->SetPickable(false);
  char buf[256];
  std::snprintf(buf, sizeof buf, "class: %s (%zu/%zu)   radius: %.3f m   centres: %zu   -> %s",
                s.classes[s.current].c_str(), s.current + 1, s.classes.size(), s.radius, s.picks.size(),
                fs::path(s.out).filename().c_str());
  if (!v.updateText(buf, 10, 30, 14, 1, 1, 1, "status")) v.addText(buf, 10, 30, 14, 1, 1, 1, "status");
  const char* help = "shift+click: add   n/N: class   d: undo   [ ]: radius   j: screenshot   q: quit";
  if (!v.updateText(help, 10, 10, 12, 0.8, 0.8, 0.8, "help")) v.addText(help, 10, 10, 12, 0.8, 0.8, 0.8, "help");
}

void on_pick(const pcl::visualization::PointPickingEvent& e, void* data) {
  auto& s = *static_cast<State*>(data);
  if (e.getPointIndex() < 0) return;  // the click hit no point
  centres::Centre c;
  float x, y, z;
  e.getPoint(x, y, z);
  c.x = x; c.y = y; c.z = z;
  c.cls = s.classes[s.current];
  c.radius = s.radius;
  s.picks.push_back(c);
  save(s);
  std::cout << "centre " << s.picks.size() << ": " << x << " " << y << " " << z << " " << c.cls << " " << c.radius
            << std::endl;
  redraw(s);
}

void on_key(const pcl::visualization::KeyboardEvent& e, void* data) {
  if (!e.keyDown()) return;
  auto& s = *static_cast<State*>(data);
  const std::string k = e.getKeySym();
  if (k == "n") s.current = (s.current + 1) % s.classes.size();
  else if (k == "N") s.current = (s.current + s.classes.size() - 1) % s.classes.size();
  else if (k == "bracketleft") s.radius = std::max(0.002, s.radius / 1.25);
  else if (k == "bracketright") s.radius = std::min(10.0, s.radius * 1.25);
  else if ((k == "d" || k == "BackSpace") && !s.picks.empty()) {
    s.picks.pop_back();
    save(s);
  } else {
    return;
  }
  redraw(s);
}

}  // namespace

int main(int argc, char** argv) {
  State s;
  std::string scene;
  int point_size = 2;
  std::vector<std::string> errors;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 < argc) return argv[++i];
      errors.push_back(a + " needs a value");
      return "";
    };
    try {
      if (a == "--help" || a == "-h") {
        std::cout << kUsage;
        return 0;
      } else if (a == "--out" || a == "-o") {
        s.out = value();
      } else if (a == "--classes") {
        s.classes.clear();
        for (auto& c : split(value(), ',')) if (!trim(c).empty()) s.classes.push_back(trim(c));
        if (s.classes.empty()) errors.push_back("--classes needs at least one name");
      } else if (a == "--radius") {
        s.radius = std::stod(value());
        if (!(s.radius > 0)) errors.push_back("--radius must be positive");
      } else if (a == "--point-size") {
        point_size = std::stoi(value());
      } else if (a.size() > 1 && a[0] == '-') {
        errors.push_back("unknown option '" + a + "'" + did_you_mean(a, {"--out", "--classes", "--radius", "--point-size", "--help"}));
      } else if (scene.empty()) {
        scene = a;
      } else {
        errors.push_back("unexpected argument '" + a + "'");
      }
    } catch (const std::exception&) {
      errors.push_back(a + ": not a number");
    }
  }
  if (scene.empty()) errors.push_back("which scene? (a PCD or PLY file)");
  if (!errors.empty()) {
    for (auto& e : errors) std::cerr << "ctx3d annotate: " << e << "\n";
    std::cerr << kUsage;
    return 2;
  }
  if (s.out.empty()) s.out = fs::path(scene).stem().string() + ".centres.txt";
  if (s.classes.empty()) s.classes = {"object"};

  cloudio::ReadResult r;
  try {
    r = cloudio::read_cloud(scene);
    if (r.cloud->empty()) throw Error("'" + scene + "' has no finite points");
    if (fs::exists(s.out)) {
      std::ifstream in(s.out);
      s.picks = centres::parse(in, s.out);
      for (auto& p : s.picks)
        if (std::find(s.classes.begin(), s.classes.end(), p.cls) == s.classes.end()) s.classes.push_back(p.cls);
      std::cout << "loaded " << s.picks.size() << " centres from " << s.out << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "ctx3d annotate: " << e.what() << "\n";
    return 1;
  }

  vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_ERROR);  // VTK 9.1 warns of its own deprecations per shape
  pcl::visualization::PCLVisualizer viewer("ctx3d annotate: " + fs::path(scene).filename().string());
  s.viewer = &viewer;
  viewer.setBackgroundColor(0.12, 0.12, 0.14);
  if (r.has_rgb) {
    pcl::visualization::PointCloudColorHandlerRGBField<pcl::PointXYZRGBL> rgb(r.cloud);
    viewer.addPointCloud<pcl::PointXYZRGBL>(r.cloud, rgb, "scene");
  } else {
    pcl::visualization::PointCloudColorHandlerGenericField<pcl::PointXYZRGBL> z(r.cloud, "z");
    viewer.addPointCloud<pcl::PointXYZRGBL>(r.cloud, z, "scene");
  }
  viewer.setPointCloudRenderingProperties(pcl::visualization::PCL_VISUALIZER_POINT_SIZE, point_size, "scene");
  // A sensor-frame scan (points in front of the origin along +z, y down) is shown as the
  // sensor saw it; anything else is framed as a whole.
  Eigen::Vector4f centroid;
  pcl::compute3DCentroid(*r.cloud, centroid);
  if (centroid.z() > 0.3 && std::abs(centroid.z()) > 2 * std::hypot(centroid.x(), centroid.y()))
    viewer.setCameraPosition(0, 0, 0, centroid.x(), centroid.y(), centroid.z(), 0, -1, 0);
  else
    viewer.resetCamera();
  viewer.registerPointPickingCallback(on_pick, &s);
  viewer.registerKeyboardCallback(on_key, &s);
  redraw(s);
  std::cout << "annotating " << scene << " (" << r.cloud->size() << " points); centres go to " << s.out << std::endl;
  viewer.spin();
  save(s);
  std::cout << s.picks.size() << " centres in " << s.out << std::endl;
  return 0;
}
