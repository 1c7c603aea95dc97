// An out-of-tree stage: the example stage's shape, with typed handles.
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

namespace {

class Offset : public ctx3d::Stage {
 public:
  static constexpr ctx3d::In<ctx3d::Scalar> kX{"x"};
  static constexpr ctx3d::Out<ctx3d::Scalar> kY{"y"};
  static constexpr ctx3d::Par<double> kBy{"by"};
  static ctx3d::StageSpec spec() {
    return ctx3d::StageSpec("hello.offset", "Adds a constant to a number (a plugin built out of tree).")
        .input(kX, "the number")
        .output(kY, "x + by")
        .param(ctx3d::Param::Float(kBy, 0.5).with_unit("1").describe("what to add"));
  }
  void run(ctx3d::Context& ctx) override {
    double y = ctx.in(kX)->value + ctx.get(kBy);
    ctx.metric("y", y);
    ctx.out(kY, std::make_shared<ctx3d::Scalar>(y));
  }
};

}  // namespace

CTX3D_PLUGIN("hello", "1.0", Offset)
