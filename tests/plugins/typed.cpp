// A plugin that defines its own port type ("test_pair") beside stages that use it: the
// kernel is not edited, the cache reads the type back with this library's loader.
#include <sstream>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

namespace {
using namespace ctx3d;

struct Pair : Data {
  static constexpr const char* kType = "test_pair";
  double a = 0, b = 0;
  Pair(double x, double y) : a(x), b(y) {}
  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override {
    out.write(kType, 9);
    out.write(reinterpret_cast<const char*>(&a), sizeof a).write(reinterpret_cast<const char*>(&b), sizeof b);
  }
  std::string summary() const override { return std::to_string(a) + ", " + std::to_string(b); }
  static std::shared_ptr<Pair> load(std::istream& in) {
    char tag[9];
    double x = 0, y = 0;
    in.read(tag, 9).read(reinterpret_cast<char*>(&x), sizeof x).read(reinterpret_cast<char*>(&y), sizeof y);
    if (!in || std::string(tag, 9) != kType) throw Error("not a test_pair");
    return std::make_shared<Pair>(x, y);
  }
};

class MakePair : public Stage {
 public:
  static constexpr In<Scalar> kX{"x"};
  static constexpr Out<Pair> kPair{"pair"};
  static StageSpec spec() {
    return StageSpec("test.make_pair", "(x, 2x).").input(kX, "a number").output(kPair, "the pair");
  }
  void run(Context& ctx) override {
    double x = ctx.in(kX)->value;
    ctx.out(kPair, std::make_shared<Pair>(x, 2 * x));
  }
};

class PairSum : public Stage {
 public:
  static constexpr In<Pair> kPair{"pair"};
  static constexpr Out<Scalar> kSum{"sum"};
  static constexpr Par<double> kScale{"scale"};
  static StageSpec spec() {
    return StageSpec("test.pair_sum", "scale * (a + b).")
        .input(kPair, "a pair")
        .output(kSum, "the sum")
        .param(Param::Float(kScale, 1).describe("multiplier"));
  }
  void run(Context& ctx) override {
    auto p = ctx.in(kPair);
    double s = ctx.get(kScale) * (p->a + p->b);
    ctx.metric("sum", s);
    ctx.out(kSum, std::make_shared<Scalar>(s));
  }
};

}  // namespace

CTX3D_PLUGIN_WITH_TYPES("typed", "0.1", (Pair), MakePair, PairSum)
