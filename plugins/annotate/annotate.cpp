// scene.annotate — thesis Algorithm 2 without the mouse: object centres and radii from a file
// (one "x y z class radius" per line, in the scene's current frame) label the scene points
// within each radius. Points outside every radius keep their labels. A scene may carry its
// centres itself (info "annotations_text", e.g. the objects scene.synthesize left out).
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <pcl/kdtree/kdtree_flann.h>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class Annotate : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("scene.annotate",
                     "Labels the points within a radius of each object centre listed in a file (x y z class radius "
                     "per line); the file comes from the parameter or from the scene list's annotations=.")
        .input("scene", "scene", "the scene, in the frame the centres were picked in")
        .output("scene", "scene", "the scene with object labels added")
        .param(Param::Path("centres", "").describe("centres file (empty: the scene list's annotations= entry)"))
        .param(Param::Float("radius", 0).with_unit("m").range(0, 100).describe("overrides every line's radius when > 0"))
        .param(Param::Bool("required", false).describe("fail when a scene has no centres file"));
  }

  void run(Context& ctx) override {
    auto in = ctx.input<Scene>("scene");
    std::string file = ctx.get<std::string>("centres");
    if (file.empty() && in->info.count("annotations")) file = in->info.at("annotations");
    std::istringstream inline_text;
    std::ifstream file_in;
    std::istream* src = nullptr;
    if (file.empty() && in->info.count("annotations_text")) {
      file = "scene '" + in->id + "' annotations";
      inline_text.str(in->info.at("annotations_text"));
      src = &inline_text;
    } else if (!file.empty()) {
      ctx.read_file(file);
      file_in.open(file);
      if (!file_in) throw Error("cannot read centres file '" + file + "'");
      src = &file_in;
    }
    if (!src) {
      if (ctx.get<bool>("required")) throw Error("scene '" + in->id + "' has no centres file");
      ctx.output("scene", in);
      return;
    }
    std::istream& f = *src;
    auto out = std::make_shared<Scene>(*in);
    out->cloud.reset(new Cloud(*in->cloud));
    pcl::KdTreeFLANN<pcl::PointXYZRGBL> tree;
    tree.setInputCloud(out->cloud);
    uint32_t next = 1;
    for (auto& kv : out->classes) next = std::max(next, kv.first + 1);
    for (auto& p : *out->cloud) next = std::max(next, p.label + 1);
    std::string line;
    int lineno = 0, objects = 0;
    std::size_t labelled = 0;
    while (std::getline(f, line)) {
      ++lineno;
      if (auto h = line.find('#'); h != std::string::npos) line = line.substr(0, h);
      std::istringstream ss(line);
      double x, y, z, r = -1;
      if (!(ss >> x)) continue;
      // The class is every word between z and the radius ("trash bin" has a space).
      std::vector<std::string> words;
      for (std::string w; ss >> w;) words.push_back(w);
      bool ok = static_cast<bool>(std::istringstream(line) >> x >> y >> z) && words.size() >= 4;
      std::string cls;
      if (ok) {
        try {
          std::size_t used = 0;
          r = std::stod(words.back(), &used);
          ok = used == words.back().size();
        } catch (...) {
          ok = false;
        }
        for (std::size_t k = 2; k + 1 < words.size(); ++k) cls += (cls.empty() ? "" : " ") + words[k];
      }
      if (!ok || r < 0 || cls.empty())
        throw Error(file + ":" + std::to_string(lineno) + ": expected 'x y z class radius'");
      if (ctx.get<double>("radius") > 0) r = ctx.get<double>("radius");
      auto ids = out->labels_of(cls);
      uint32_t id = ids.empty() ? next++ : ids[0];
      out->classes[id] = cls;
      std::vector<int> idx;
      std::vector<float> d2;
      pcl::PointXYZRGBL q;
      q.x = static_cast<float>(x); q.y = static_cast<float>(y); q.z = static_cast<float>(z);
      tree.radiusSearch(q, r, idx, d2);
      if (idx.empty()) ctx.warn(file + ":" + std::to_string(lineno) + ": no scene point within " + std::to_string(r) + " m of the centre");
      for (int i : idx) (*out->cloud)[i].label = id;
      labelled += idx.size();
      ++objects;
    }
    ctx.metric("objects", objects);
    ctx.metric("labelled_points", static_cast<double>(labelled));
    ctx.output("scene", out);
  }
};

}  // namespace

CTX3D_PLUGIN("annotate", "1.0", Annotate)
