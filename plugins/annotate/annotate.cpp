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
#include "../common/centres.hpp"

using namespace ctx3d;

namespace {

class Annotate : public Stage {
 public:
  static constexpr In<Scene> kSceneIn{"scene"};
  static constexpr Out<Scene> kSceneOut{"scene"};
  static constexpr Par<std::string> kCentres{"centres"};
  static constexpr Par<double> kRadius{"radius"};
  static constexpr Par<bool> kRequired{"required"};

  static StageSpec spec() {
    return StageSpec("scene.annotate",
                     "Labels the points within a radius of each object centre listed in a file (x y z class radius "
                     "per line); the file comes from the parameter or from the scene list's annotations=.")
        .input(kSceneIn, "the scene, in the frame the centres were picked in")
        .output(kSceneOut, "the scene with object labels added")
        .param(Param::Path(kCentres, "").describe("centres file (empty: the scene list's annotations= entry)"))
        .param(Param::Float(kRadius, 0).with_unit("m").range(0, 100).describe("overrides every line's radius when > 0"))
        .param(Param::Bool(kRequired, false).describe("fail when a scene has no centres file"));
  }

  void run(Context& ctx) override {
    auto in = ctx.in(kSceneIn);
    std::string file = ctx.get(kCentres);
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
      if (ctx.get(kRequired)) throw Error("scene '" + in->id + "' has no centres file");
      ctx.out(kSceneOut, in);
      return;
    }
    auto list = centres::parse(*src, file);
    auto out = std::make_shared<Scene>(*in);
    out->cloud.reset(new Cloud(*in->cloud));
    pcl::KdTreeFLANN<pcl::PointXYZRGBL> tree;
    tree.setInputCloud(out->cloud);
    uint32_t next = 1;
    for (auto& kv : out->classes) next = std::max(next, kv.first + 1);
    for (auto& p : *out->cloud) next = std::max(next, p.label + 1);
    int objects = 0;
    std::size_t labelled = 0;
    for (auto& c : list) {
      double r = ctx.get(kRadius) > 0 ? ctx.get(kRadius) : c.radius;
      auto ids = out->labels_of(c.cls);
      uint32_t id = ids.empty() ? next++ : ids[0];
      out->classes[id] = c.cls;
      std::vector<int> idx;
      std::vector<float> d2;
      pcl::PointXYZRGBL q;
      q.x = static_cast<float>(c.x); q.y = static_cast<float>(c.y); q.z = static_cast<float>(c.z);
      tree.radiusSearch(q, r, idx, d2);
      if (idx.empty()) ctx.warn(file + ":" + std::to_string(c.line) + ": no scene point within " + std::to_string(r) + " m of the centre");
      for (int i : idx) (*out->cloud)[i].label = id;
      labelled += idx.size();
      ++objects;
    }
    ctx.metric("objects", objects);
    ctx.metric("labelled_points", static_cast<double>(labelled));
    ctx.out(kSceneOut, out);
  }
};

}  // namespace

CTX3D_PLUGIN("annotate", "1.0", Annotate)
