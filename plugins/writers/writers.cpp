// Writers: clouds and candidate heat maps as PCD/PLY files that pcl_viewer and CloudCompare
// open. Colours carry the scalar through a colour map; the scalar itself is a field too.
#include <cmath>
#include <limits>

#include "../common/cloud_io.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

std::string expand(std::string pattern, const std::string& scene) {
  for (std::size_t p; (p = pattern.find("{scene}")) != std::string::npos;) pattern.replace(p, 7, scene);
  return pattern;
}
std::string format_of(const std::string& file) {
  auto dot = file.rfind('.');
  std::string ext = dot == std::string::npos ? "" : file.substr(dot + 1);
  if (ext != "ply" && ext != "pcd") throw Error("file '" + file + "' must end in .ply or .pcd");
  return ext;
}
uint32_t dim(uint32_t rgb, double f) {
  auto c = [&](int s) { return static_cast<uint32_t>(((rgb >> s) & 0xff) * f) << s; };
  return c(16) | c(8) | c(0);
}

class WriteCloud : public Stage {
 public:
  static constexpr In<Scene> kScene{"scene"};
  static constexpr Par<std::string> kFile{"file"};
  static constexpr Par<std::string> kColorBy{"color_by"};
  static constexpr Par<double> kHeightMax{"height_max"};

  static StageSpec spec() {
    return StageSpec("write.cloud", "Writes a scene as PLY or PCD, coloured by its RGB, its labels or its height.")
        .input(kScene, "the scene")
        .param(Param::String(kFile, "clouds/{scene}.ply").describe("path in the run folder; {scene} is replaced; .ply or .pcd"))
        .param(Param::Enum(kColorBy, "rgb", {"rgb", "label", "height"}).describe("what the colours show"))
        .param(Param::Float(kHeightMax, 2.5).with_unit("m").at_least(0.01).describe("top of the height colour scale"));
  }
  void run(Context& ctx) override {
    auto s = ctx.in(kScene);
    auto file = expand(ctx.get(kFile), s->id);
    auto by = ctx.get(kColorBy);
    cloudio::ColouredCloud c;
    c.scalar_name = by == "label" ? "label" : "height";
    double hmax = ctx.get(kHeightMax);
    for (auto& p : *s->cloud) {
      c.xyz.push_back({p.x, p.y, p.z});
      c.rgb.push_back(by == "rgb" ? (p.rgba & 0xffffffu) : by == "label" ? cloudio::label_colour(p.label) : cloudio::turbo(p.z / hmax));
      c.scalar.push_back(by == "label" ? static_cast<float>(p.label) : p.z);
    }
    cloudio::write_coloured(ctx.output_file(file), c, format_of(file));
  }
};

class WriteHeatmap : public Stage {
 public:
  static constexpr In<Candidates> kCandidates{"candidates"};
  static constexpr In<Probabilities> kProbabilities{"probabilities"};
  static constexpr In<Scene> kScene{"scene"};
  static constexpr Par<std::string> kFile{"file"};
  static constexpr Par<double> kMinProbability{"min_probability"};

  static StageSpec spec() {
    return StageSpec("write.heatmap",
                     "Writes candidates coloured by their context probability (or label), optionally over the scene's "
                     "points in grey, as PLY or PCD.")
        .input(kCandidates, "candidate positions")
        .optional_input(kProbabilities, "per-candidate probability (else the labels are shown)")
        .optional_input(kScene, "scene points to draw in grey beneath")
        .param(Param::String(kFile, "heatmaps/{scene}.ply").describe("path in the run folder; {scene} is replaced; .ply or .pcd"))
        .param(Param::Float(kMinProbability, 0).range(0, 1).describe("omit candidates below this probability"));
  }
  void run(Context& ctx) override {
    auto cand = ctx.in(kCandidates);
    auto prob = ctx.in(kProbabilities);
    auto scene = ctx.in(kScene);
    if (prob && prob->p.size() != cand->points.size())
      throw Error("scene '" + cand->scene_id + "': " + std::to_string(prob->p.size()) + " probabilities for " +
                  std::to_string(cand->points.size()) + " candidates");
    if (!prob && cand->label.empty()) throw Error("scene '" + cand->scene_id + "': no probabilities and no labels to show");
    auto file = expand(ctx.get(kFile), cand->scene_id);
    cloudio::ColouredCloud c;
    c.scalar_name = prob ? "probability" : "label";
    const float nan = std::numeric_limits<float>::quiet_NaN();
    if (scene)
      for (auto& p : *scene->cloud) {
        c.xyz.push_back({p.x, p.y, p.z});
        c.rgb.push_back(dim(p.rgba & 0xffffffu, 0.35) + 0x303030);
        c.scalar.push_back(nan);
      }
    double lo = ctx.get(kMinProbability);
    for (std::size_t k = 0; k < cand->points.size(); ++k) {
      double v = prob ? prob->p[k] : (cand->label[k] > 0 ? 1.0 : 0.0);
      if (prob && v < lo) continue;
      c.xyz.push_back(cand->points[k]);
      c.rgb.push_back(cloudio::turbo(v));
      c.scalar.push_back(static_cast<float>(v));
    }
    cloudio::write_coloured(ctx.output_file(file), c, format_of(file));
  }
};

}  // namespace

CTX3D_PLUGIN("writers", "1.0", WriteCloud, WriteHeatmap)
