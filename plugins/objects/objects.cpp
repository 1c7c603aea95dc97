// scene.objects — a scene cut down to the points of some classes (and the points of them
// scene.remove_objects took out). What an evaluation needs of a held-out scene is where its
// objects are; gathering this instead of the whole scene keeps an evaluation over many
// scenes to a few objects' points per scene, not a room's.
#include <algorithm>
#include <set>
#include <sstream>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

namespace {
using namespace ctx3d;

class Objects : public Stage {
 public:
  static constexpr In<Scene> kScene{"scene"};
  static constexpr Out<Scene> kObjects{"objects"};
  static constexpr Par<std::string> kClasses{"classes"};

  static StageSpec spec() {
    return StageSpec("scene.objects",
                     "Keeps only the points of the named classes, removed points included: a scene's objects, "
                     "for an evaluation that gathers every scene.")
        .input(kScene, "a labelled scene")
        .output(kObjects, "the same scene with only those classes' points (pose, classes, room type kept)")
        .param(Param::String(kClasses, "").describe("comma-separated class names (mOSD: 'object'; '': no points kept)"));
  }

  void run(Context& ctx) override {
    auto in = ctx.in(kScene);
    std::set<uint32_t> keep;
    std::istringstream names(ctx.get(kClasses));
    for (std::string name; std::getline(names, name, ',');) {
      name.erase(0, name.find_first_not_of(' '));
      name.erase(name.find_last_not_of(' ') + 1);
      if (name.empty()) continue;
      auto ids = in->labels_of(name);
      keep.insert(ids.begin(), ids.end());
    }
    auto out = std::make_shared<Scene>(*in);  // fields and info as they were; the clouds below are new
    out->cloud.reset(new Cloud);
    out->removed.reset(new Cloud);
    out->instance.clear();
    out->removed_instance.clear();
    cut(*in->cloud, in->instance, keep, *out->cloud, out->instance);
    cut(*in->removed, in->removed_instance, keep, *out->removed, out->removed_instance);
    out->info["objects_of"] = std::to_string(in->cloud->size()) + " points";
    ctx.metric("points", static_cast<double>(out->cloud->size() + out->removed->size()));
    ctx.out(kObjects, out);
  }

 private:
  // The points whose label is kept, with their instance ids when the cloud has them.
  static void cut(const Cloud& from, const std::vector<uint32_t>& ids, const std::set<uint32_t>& keep, Cloud& to,
                  std::vector<uint32_t>& to_ids) {
    const bool with_ids = ids.size() == from.size();
    for (std::size_t k = 0; k < from.size(); ++k) {
      if (!keep.count(from[k].label)) continue;
      to.push_back(from[k]);
      if (with_ids) to_ids.push_back(ids[k]);
    }
    to.width = static_cast<uint32_t>(to.size());
    to.height = 1;
    to.is_dense = from.is_dense;
  }
};

}  // namespace

CTX3D_PLUGIN("objects", "1.0", Objects)
