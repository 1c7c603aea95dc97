// The example stage of docs/writing-a-stage.md: a complete plugin in one file.
// It scales a number; copy this folder to start a new stage.
#include <cmath>
#include <fstream>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

namespace {

class Scale : public ctx3d::Stage {
 public:
  // Ports and parameters, declared once: spec() and run() both use these handles.
  static constexpr ctx3d::In<ctx3d::Scalar> kX{"x"};
  static constexpr ctx3d::Out<ctx3d::Scalar> kY{"y"};
  static constexpr ctx3d::Par<double> kFactor{"factor"}, kOffset{"offset"};

  static ctx3d::StageSpec spec() {
    return ctx3d::StageSpec("example.scale", "Multiplies a number by a factor, then adds an offset.")
        .input(kX, "the number to scale")
        .output(kY, "factor * x + offset")
        .param(ctx3d::Param::Float(kFactor, 2.0).with_unit("1").range(-1e6, 1e6).describe("multiplier"))
        .param(ctx3d::Param::Float(kOffset, 0.0).with_unit("1").describe("added after scaling"));
  }

  void run(ctx3d::Context& ctx) override {
    auto x = ctx.in(kX);
    double y = ctx.get(kFactor) * x->value + ctx.get(kOffset);
    if (!std::isfinite(y)) throw ctx3d::Error("the result is not finite");
    ctx.metric("y", y);
    ctx.out(kY, std::make_shared<ctx3d::Scalar>(y));
  }
};

// A source: one number per "scene", so the kernel maps downstream stages over them.
class Numbers : public ctx3d::Stage {
 public:
  static constexpr ctx3d::Out<ctx3d::Scalar> kNumbers{"numbers"};
  static constexpr ctx3d::Par<int> kCount{"count"};
  static constexpr ctx3d::Par<double> kStart{"start"};

  static ctx3d::StageSpec spec() {
    return ctx3d::StageSpec("example.numbers", "Emits the numbers start, start+1, ... as separate items.")
        .many_output(kNumbers, "one number per key n0, n1, ...")
        .param(ctx3d::Param::Int(kCount, 4).range(0, 1000000).describe("how many numbers"))
        .param(ctx3d::Param::Float(kStart, 1.0).describe("the first number"));
  }
  void run(ctx3d::Context& ctx) override {
    for (int k = 0; k < ctx.get(kCount); ++k)
      ctx.out(kNumbers, "n" + std::to_string(k), std::make_shared<ctx3d::Scalar>(ctx.get(kStart) + k));  // one per key
  }
};

// Gathers every item and writes their sum to the run folder.
class Sum : public ctx3d::Stage {
 public:
  static constexpr ctx3d::Gather<ctx3d::Scalar> kX{"x"};
  static constexpr ctx3d::Out<ctx3d::Scalar> kSum{"sum"};
  static constexpr ctx3d::Par<std::string> kFile{"file"};

  static ctx3d::StageSpec spec() {
    return ctx3d::StageSpec("example.sum", "Adds up every item of its input and writes sum.txt.")
        .gather_input(kX, "numbers to add (all items at once)")
        .output(kSum, "their sum")
        .param(ctx3d::Param::String(kFile, "sum.txt").describe("file in the run folder for the result"));
  }
  void run(ctx3d::Context& ctx) override {
    double s = 0;
    for (auto& kv : ctx.all(kX)) s += kv.second->value;  // (key, std::shared_ptr<const Scalar>) per item
    std::ofstream(ctx.output_file(ctx.get(kFile))) << s << "\n";
    ctx.metric("sum", s);
    ctx.out(kSum, std::make_shared<ctx3d::Scalar>(s));
  }
};

}  // namespace

CTX3D_PLUGIN("example", "1.0", Scale, Numbers, Sum)
