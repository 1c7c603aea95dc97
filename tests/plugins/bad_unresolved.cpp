// Calls a function that exists nowhere: RTLD_NOW must refuse the library at load.
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"
extern "C" int ctx3d_symbol_that_does_not_exist(int);
namespace {
class Nop : public ctx3d::Stage {
 public:
  static ctx3d::StageSpec spec() { return ctx3d::StageSpec("bad.unresolved", "never loaded"); }
  void run(ctx3d::Context&) override { ctx3d_symbol_that_does_not_exist(1); }
};
}  // namespace
CTX3D_PLUGIN("bad_unresolved", "0", Nop)
