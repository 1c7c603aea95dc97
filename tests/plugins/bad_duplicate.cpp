// Claims a stage name that the testing plugin already provides.
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"
namespace {
class Dup : public ctx3d::Stage {
 public:
  static ctx3d::StageSpec spec() { return ctx3d::StageSpec("test.scale", "a second test.scale"); }
  void run(ctx3d::Context&) override {}
};
}  // namespace
CTX3D_PLUGIN("bad_duplicate", "0", Dup)
