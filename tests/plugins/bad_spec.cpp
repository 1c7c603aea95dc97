// Stage specs the kernel must refuse when the library loads: a misspelt port type, a port
// declared twice, a default outside its range and an enum default that is not a choice;
// and a stage that is not stored but emits many scenes and passes chunks.
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"
namespace {
class BadSpec : public ctx3d::Stage {
 public:
  static ctx3d::StageSpec spec() {
    using namespace ctx3d;
    return StageSpec("bad.spec", "a stage whose spec is wrong in four ways")
        .input("x", "scalr", "a misspelt type")
        .output("y", "scalar", "fine")
        .output("y", "scalar", "declared twice")
        .param(Param::Float("radius", 5).range(0, 1).describe("default outside its range"))
        .param(Param::Enum("mode", "fast", {"slow", "exact"}).describe("default not a choice"));
  }
  void run(ctx3d::Context&) override {}
};
class BadUnstored : public ctx3d::Stage {
 public:
  static ctx3d::StageSpec spec() {
    using namespace ctx3d;
    return StageSpec("bad.unstored", "a stage that is not stored, with outputs the cache must hold")
        .many_output("scenes", "scalar", "many scenes")
        .output("rows", "samples", "in chunks")
        .chunkable_output("rows")
        .not_stored();
  }
  void run(ctx3d::Context&) override {}
};
}  // namespace
CTX3D_PLUGIN("bad_spec", "0", BadSpec, BadUnstored)
