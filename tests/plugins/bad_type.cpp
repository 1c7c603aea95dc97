// Defines a port type whose name the types library (libctx3d_types) already defines: refused at load.
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

namespace {
struct FakeScalar : ctx3d::Data {
  static constexpr const char* kType = "scalar";
  const char* type_name() const override { return kType; }
  void save(std::ostream&) const override {}
  static std::shared_ptr<FakeScalar> load(std::istream&) { return std::make_shared<FakeScalar>(); }
};
class Noop : public ctx3d::Stage {
 public:
  static ctx3d::StageSpec spec() { return ctx3d::StageSpec("bad.type_user", "Nothing."); }
  void run(ctx3d::Context&) override {}
};
}  // namespace

CTX3D_PLUGIN_WITH_TYPES("bad_type", "0.1", (FakeScalar), Noop)
