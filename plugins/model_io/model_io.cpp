// model.write / model.read — a trained model as a file, so training and prediction can be
// separate graphs (train_context.xml writes model.ctx3d, predict_context.xml reads it).
// The file is the kernel's own Model serialisation (payload and meta, including the
// preprocessing svm.train records as pre.*); svm.predict checks the layout and the
// preprocessing on use.
#include <fstream>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class WriteModel : public Stage {
 public:
  static constexpr In<Model> kModel{"model"};
  static constexpr Par<std::string> kFile{"file"};

  static StageSpec spec() {
    return StageSpec("model.write", "Writes a model to a file in the run folder (read it back with model.read).")
        .input(kModel, "the model")
        .param(Param::String(kFile, "model.ctx3d").describe("path in the run folder"));
  }
  void run(Context& ctx) override {
    auto m = ctx.in(kModel);
    std::ofstream out(ctx.output_file(ctx.get(kFile)), std::ios::binary);
    m->save(out);
    if (!out) throw Error("cannot write the model file");
  }
};

class ReadModel : public Stage {
 public:
  static constexpr Out<Model> kModel{"model"};
  static constexpr Par<std::string> kPath{"path"};

  static StageSpec spec() {
    return StageSpec("model.read", "Reads a model file written by model.write (e.g. runs/train_context/model.ctx3d).")
        .output(kModel, "the model")
        .param(Param::Path(kPath, "").required().describe("the model file"));
  }
  void run(Context& ctx) override {
    auto path = ctx.get(kPath);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error("cannot open model file '" + path + "'");
    ctx.read_file(path);
    std::shared_ptr<Model> m;
    try {
      m = Model::load(in);
    } catch (const std::exception& e) {
      throw Error("model file '" + path + "': " + e.what());
    }
    ctx.info("format", m->format);
    // The preprocessing the model was trained with (svm.train's meta pre.*), for the manifest.
    std::string pre;
    for (auto& kv : m->meta)
      if (kv.first.rfind("pre.", 0) == 0) pre += (pre.empty() ? "" : ", ") + kv.first.substr(4) + "=" + kv.second;
    ctx.info("preprocessing", pre.empty() ? "not recorded (a model from before ctx3d recorded it)" : pre);
    ctx.out(kModel, m);
  }
};

}  // namespace

CTX3D_PLUGIN("model_io", "1.0", WriteModel, ReadModel)
