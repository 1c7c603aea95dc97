// Built with CTX3D_PLUGIN_ABI=999: the kernel must refuse it.
#define CTX3D_PLUGIN_ABI 999u
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"
namespace {
class Nop : public ctx3d::Stage {
 public:
  static ctx3d::StageSpec spec() { return ctx3d::StageSpec("bad.abi", "never loaded"); }
  void run(ctx3d::Context&) override {}
};
}  // namespace
CTX3D_PLUGIN("bad_abi", "0", Nop)
