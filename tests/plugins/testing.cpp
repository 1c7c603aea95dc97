// Stages for the kernel's own tests: sources, maps, gathers, slow and failing stages.
#include <chrono>
#include <fstream>
#include <random>
#include <thread>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class Source : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.source", "Emits count scalars keyed s0..s{count-1} with values base+k.")
        .many_output("out", "scalar", "one scalar per key")
        .param(Param::Int("count", 3).range(0, 100000).describe("number of items"))
        .param(Param::Float("base", 0).describe("value of the first item"));
  }
  void run(Context& ctx) override {
    for (int k = 0; k < ctx.get<int>("count"); ++k)
      ctx.emit("out", "s" + std::to_string(k), std::make_shared<Scalar>(ctx.get<double>("base") + k));
  }
};

class Constant : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.constant", "One scalar.")
        .output("out", "scalar", "the value")
        .param(Param::Float("value", 1).describe("the value"));
  }
  void run(Context& ctx) override { ctx.output("out", std::make_shared<Scalar>(ctx.get<double>("value"))); }
};

class Scale : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.scale", "y = factor * x (+ b when connected).")
        .input("x", "scalar", "input")
        .optional_input("b", "scalar", "optional addend (broadcast)")
        .output("y", "scalar", "output")
        .param(Param::Float("factor", 2).range(-100, 100).describe("multiplier"))
        .param(Param::Enum("mode", "plain", {"plain", "negate"}).describe("negate flips the sign"))
        .param(Param::Bool("verbose", false).describe("log the value"))
        .param(Param::List("tags", "", ParamType::String).describe("free tags"));
  }
  void run(Context& ctx) override {
    double y = ctx.get<double>("factor") * ctx.input<Scalar>("x")->value;
    if (auto b = ctx.input<Scalar>("b")) y += b->value;
    if (ctx.get<std::string>("mode") == "negate") y = -y;
    if (ctx.get<bool>("verbose")) ctx.log("y = " + std::to_string(y));
    ctx.metric("y", y);
    ctx.output("y", std::make_shared<Scalar>(y));
  }
};

class Sum : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.sum", "Sum of every item (gather).")
        .gather_input("x", "scalar", "items")
        .output("sum", "scalar", "their sum");
  }
  void run(Context& ctx) override {
    double s = 0;
    for (auto& kv : ctx.gather<Scalar>("x")) s += kv.second->value;
    ctx.metric("sum", s);
    ctx.output("sum", std::make_shared<Scalar>(s));
  }
};

class Slow : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.slow", "Sleeps, reporting progress, then passes x through.")
        .input("x", "scalar", "input")
        .output("y", "scalar", "x unchanged")
        .param(Param::Int("ms", 500).with_unit("ms").range(0, 600000).describe("how long to sleep"));
  }
  void run(Context& ctx) override {
    int ms = ctx.get<int>("ms");
    for (int k = 0; k < 10; ++k) {
      std::this_thread::sleep_for(std::chrono::milliseconds(ms / 10));
      ctx.progress(k + 1, 10);
    }
    ctx.output("y", ctx.input_data("x"));
  }
};

class Fail : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.fail", "Throws on the item whose key is `on` (every item when on is empty).")
        .input("x", "scalar", "input")
        .output("y", "scalar", "x unchanged")
        .param(Param::String("on", "").describe("key to fail on"))
        .param(Param::String("message", "deliberate failure").describe("exception text"));
  }
  void run(Context& ctx) override {
    auto on = ctx.get<std::string>("on");
    if (on.empty() || on == ctx.key()) throw std::runtime_error(ctx.get<std::string>("message"));
    ctx.output("y", ctx.input_data("x"));
  }
};

class Random : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.random", "x plus a number drawn from the run's seed.")
        .input("x", "scalar", "input")
        .output("y", "scalar", "x + U(0,1)");
  }
  void run(Context& ctx) override {
    std::mt19937_64 rng(ctx.seed());
    std::uniform_real_distribution<double> u(0, 1);
    ctx.output("y", std::make_shared<Scalar>(ctx.input<Scalar>("x")->value + u(rng)));
  }
};

class ReadNumber : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.read", "Reads one number from a text file.")
        .output("out", "scalar", "the number")
        .param(Param::Path("file", "").required().describe("text file holding a number"));
  }
  void run(Context& ctx) override {
    auto f = ctx.get<std::string>("file");
    ctx.read_file(f);
    std::ifstream in(f);
    double v;
    if (!(in >> v)) throw Error("cannot read a number from '" + f + "'");
    ctx.output("out", std::make_shared<Scalar>(v));
  }
};

class Write : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.write", "Writes each item to <key>.txt in the run folder.")
        .input("x", "scalar", "input")
        .output("y", "scalar", "x unchanged");
  }
  void run(Context& ctx) override {
    auto x = ctx.input<Scalar>("x");
    std::ofstream(ctx.output_file("values/" + (ctx.key().empty() ? std::string("value") : ctx.key()) + ".txt"))
        << x->value << "\n";
    ctx.output("y", x);
  }
};

class Metric : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.metrics", "Turns a scalar into metrics {value}.")
        .input("x", "scalar", "input")
        .output("m", "metrics", "metrics");
  }
  void run(Context& ctx) override {
    auto m = std::make_shared<Metrics>();
    m->set("value", ctx.input<Scalar>("x")->value);
    ctx.output("m", m);
  }
};

}  // namespace

CTX3D_PLUGIN("testing", "0.1", Source, Constant, Scale, Sum, Slow, Fail, Random, ReadNumber, Write, Metric)
