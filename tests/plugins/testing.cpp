// Stages for the kernel's own tests: sources, maps, gathers, slow and failing stages.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <fstream>
#include <random>
#include <thread>
#include <vector>

#include <time.h>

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
    double emitted = 0;
    for (int k = 0; k < ctx.get<int>("count"); ++k)
      if (ctx.wanted("s" + std::to_string(k))) {  // a --shard run: only this shard's
        ctx.emit("out", "s" + std::to_string(k), std::make_shared<Scalar>(ctx.get<double>("base") + k));
        ctx.metric("s" + std::to_string(k) + ".value", ctx.get<double>("base") + k);
        ++emitted;
      }
    ctx.metric("emitted", emitted);
  }
};

// Emits its scalars for later (Context::emit_later) where the kernel allows it; each value
// made counts itself in a file (a value made twice for one reader would show).
class LaterSource : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.later", "Emits count scalars s0.. (value k) made when first read; on: the key whose making fails.")
        .many_output("out", "scalar", "one scalar per key")
        .param(Param::Int("count", 3).range(0, 100000).describe("number of items"))
        .param(Param::String("on", "").describe("key whose making throws ('': none)"))
        .param(Param::String("log", "").describe("file each made key is appended to ('': none)"));
  }
  void run(Context& ctx) override {
    ctx.metric("later", ctx.emits_later("out") ? 1 : 0);
    const std::string on = ctx.get<std::string>("on"), log = ctx.get<std::string>("log");
    for (int k = 0; k < ctx.get<int>("count"); ++k) {
      std::string key = "s" + std::to_string(k);
      ctx.emit_later("out", key, [k, key, on, log]() -> DataPtr {
        if (key == on) throw Error("cannot make " + key);
        if (!log.empty()) std::ofstream(log, std::ios::app) << key << "\n";
        return std::make_shared<Scalar>(k);
      }, "scalar " + key + ", made when read");
    }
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

// test.scale and test.sum are written with typed handles (stage.hpp); the others with
// string names, so the kernel tests exercise both.
class Scale : public Stage {
 public:
  static constexpr In<Scalar> kX{"x"}, kB{"b"};
  static constexpr Out<Scalar> kY{"y"};
  static constexpr Par<double> kFactor{"factor"};
  static constexpr Par<std::string> kMode{"mode"};
  static constexpr Par<bool> kVerbose{"verbose"};
  static constexpr Par<std::vector<std::string>> kTags{"tags"};
  static constexpr Par<std::vector<std::string>> kColours{"colours"};
  static StageSpec spec() {
    return StageSpec("test.scale", "y = factor * x (+ b when connected).")
        .input(kX, "input")
        .optional_input(kB, "optional addend (broadcast)")
        .output(kY, "output")
        .param(Param::Float(kFactor, 2).range(-100, 100).describe("multiplier"))
        .param(Param::Enum(kMode, "plain", {"plain", "negate"}).describe("negate flips the sign"))
        .param(Param::Bool(kVerbose, false).describe("log the value"))
        .param(Param::List(kTags, "", ParamType::String).describe("free tags"))
        .param(Param::List(kColours, "red").elements_from({"red", "green", "blue"}).describe("colours from a fixed set (unused)"));
  }
  void run(Context& ctx) override {
    double y = ctx.get(kFactor) * ctx.in(kX)->value;
    if (auto b = ctx.in(kB)) y += b->value;
    if (ctx.get(kMode) == "negate") y = -y;
    if (ctx.get(kVerbose)) ctx.log("y = " + std::to_string(y));
    ctx.metric("y", y);
    ctx.out(kY, std::make_shared<Scalar>(y));
  }
};

// Like a join of two sample sets: cheap to remake, so the cache never holds its outputs.
class Remade : public Stage {
 public:
  static constexpr In<Scalar> kX{"x"};
  static constexpr Out<Scalar> kY{"y"};
  static StageSpec spec() {
    return StageSpec("test.remade", "y = 3 x; its outputs are never stored in the cache (remade each run).")
        .input(kX, "input")
        .output(kY, "output")
        .not_stored();
  }
  void run(Context& ctx) override { ctx.out(kY, std::make_shared<Scalar>(3 * ctx.in(kX)->value)); }
};

class Sum : public Stage {
 public:
  static constexpr Gather<Scalar> kX{"x"};
  static constexpr Out<Scalar> kSum{"sum"};
  static StageSpec spec() {
    return StageSpec("test.sum", "Sum of every item (gather).")
        .gather_input(kX, "items")
        .output(kSum, "their sum");
  }
  void run(Context& ctx) override {
    double s = 0;
    for (auto& kv : ctx.all(kX)) s += kv.second->value;
    ctx.metric("sum", s);
    ctx.out(kSum, std::make_shared<Scalar>(s));
  }
};

// A gather read one scene at a time, twice (Context::each): the kernel may keep the scenes
// on disk meanwhile (RunOptions::spill).
class SumEach : public Stage {
 public:
  static constexpr Gather<Scalar> kX{"x"};
  static constexpr Out<Scalar> kSum{"sum"};
  static StageSpec spec() {
    return StageSpec("test.sum_each", "Sum of every item, reading them one at a time (twice: the passes must agree).")
        .gather_input(kX, "items")
        .gathered_one_by_one(kX)
        .output(kSum, "their sum")
        .param(Param::Bool("one_at_a_time", false).describe("fail unless each scene is let go before the next is made"))
        .param(Param::Float("offset", 0).describe("added to the sum"));
  }
  void run(Context& ctx) override {
    double first = 0, second = 0;
    std::size_t n = 0;
    std::weak_ptr<const Data> previous;
    const bool strict = ctx.get<bool>("one_at_a_time");
    ctx.each_gathered("x", [&](const std::string& key, DataPtr d) {
      if (strict && !previous.expired()) throw Error("the scene before '" + key + "' is still in memory");
      previous = d;
    });
    ctx.each(kX, [&](const std::string&, const Scalar& x) { first += x.value, ++n; });
    ctx.each(kX, [&](const std::string&, const Scalar& x) { second += x.value; });
    if (first != second) throw Error("the second pass read other values");
    first += ctx.get<double>("offset");
    ctx.metric("sum", first);
    ctx.metric("items", static_cast<double>(n));
    ctx.out(kSum, std::make_shared<Scalar>(first));
  }
};

// Reads a float parameter as an int: the kernel names the parameter.
class WrongType : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.wrong_type", "Reads its float parameter as an int (a bug the kernel names).")
        .output("y", "scalar", "never")
        .param(Param::Float("factor", 2).describe("a float"));
  }
  void run(Context& ctx) override { ctx.output("y", std::make_shared<Scalar>(ctx.get<int>("factor"))); }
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
    ctx.metric("threads", ctx.threads());  // what the kernel gave this item
    ctx.output("y", ctx.input_data("x"));
  }
};

// Burns CPU on ctx.threads() threads (the calling one and threads()-1 it starts), each until
// its own CPU clock has advanced by ms: the node's CPU time is threads() * ms whatever the
// machine's load (only its wall time grows when the cores are shared).
class Spin : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.spin", "Busy-loops on ctx.threads() threads for ms of CPU each, then passes x through.")
        .input("x", "scalar", "input")
        .output("y", "scalar", "x unchanged")
        .param(Param::Int("ms", 500).with_unit("ms").range(0, 600000).describe("CPU time per thread"));
  }
  void run(Context& ctx) override {
    const double s = ctx.get<int>("ms") / 1000.0;
    auto burn = [s] {
      auto cpu = [] {
        timespec ts{};
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
        return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
      };
      volatile double x = 0;
      for (double t0 = cpu(); cpu() - t0 < s;)
        for (int k = 0; k < 10000; ++k) x = x + 1e-9 * k;
    };
    std::vector<std::thread> helpers;
    for (int k = 1; k < ctx.threads(); ++k) helpers.emplace_back(burn);
    burn();
    for (auto& h : helpers) h.join();
    ctx.metric("threads", ctx.threads());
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
        .param(Param::String("message", "deliberate failure").describe("exception text"))
        .param(Param::Enum("throw", "error", {"error", "runtime", "alloc", "int", "nothing"})
                   .describe("what to throw: ctx3d::Error (a report of bad data), std::runtime_error, std::bad_alloc, "
                             "an int; nothing: return without an output (a broken contract)"));
  }
  void run(Context& ctx) override {
    auto on = ctx.get<std::string>("on");
    if (on.empty() || on == ctx.key()) {
      auto what = ctx.get<std::string>("throw");
      if (what == "runtime") throw std::runtime_error(ctx.get<std::string>("message"));
      if (what == "alloc") throw std::bad_alloc();
      if (what == "int") throw 42;
      if (what == "nothing") return;
      throw Error(ctx.get<std::string>("message"));
    }
    ctx.output("y", ctx.input_data("x"));
  }
};

class Random : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.random", "x plus a number drawn from the run's seed.").uses_seed()
        .input("x", "scalar", "input")
        .output("y", "scalar", "x + U(0,1)");
  }
  void run(Context& ctx) override {
    std::mt19937_64 rng(ctx.seed());
    std::uniform_real_distribution<double> u(0, 1);
    ctx.output("y", std::make_shared<Scalar>(ctx.input<Scalar>("x")->value + u(rng)));
  }
};

// A stage that draws from ctx.seed() without declaring it: the kernel refuses the call.
class UndeclaredSeed : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.undeclared_seed", "Reads ctx.seed() without .uses_seed() (a bug the kernel catches).")
        .input("x", "scalar", "input")
        .output("y", "scalar", "x + seed % 2");
  }
  void run(Context& ctx) override {
    ctx.output("y", std::make_shared<Scalar>(ctx.input<Scalar>("x")->value + static_cast<double>(ctx.seed() % 2)));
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

// Two noisy classes in a small feature space laid out like context features
// (height, orientation, an 8-bin non-negative histogram), one candidate per sample.
class SyntheticSamples : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.samples", "Random labelled samples of two overlapping classes, seeded.").uses_seed()
        .output("samples", "samples", "the samples")
        .output("candidates", "candidates", "one labelled candidate per sample")
        .param(Param::Int("n", 400).range(0, 10000000).describe("samples"))
        .param(Param::Float("positive_share", 0.3).range(0, 1).describe("share of positives"))
        .param(Param::Float("separation", 1.0).range(0, 100).describe("distance between the class means"))
        .param(Param::Bool("with_nan", false).describe("put a NaN into the first sample"))
        .param(Param::Bool("other_layout", false).describe("name the blocks differently"));
  }
  void run(Context& ctx) override {
    std::mt19937_64 rng(ctx.seed());
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(0, 1);
    auto s = std::make_shared<Samples>();
    auto c = std::make_shared<Candidates>();
    s->dim = 10;
    s->blocks = {{"height", 0, 1}, {"orientation", 1, 1}, {ctx.get<bool>("other_layout") ? "shape" : "vfh_viewpoint", 2, 8}};
    s->scene_ids = {"synthetic"};
    int n = ctx.get<int>("n");
    double sep = ctx.get<double>("separation");
    s->x.resize(static_cast<std::size_t>(n) * 10);
    for (int r = 0; r < n; ++r) {
      bool pos = u(rng) < ctx.get<double>("positive_share");
      double m = pos ? sep : 0;
      float* x = s->x.data() + static_cast<std::size_t>(r) * 10;
      x[0] = static_cast<float>(0.7 + 0.3 * g(rng) + 0.4 * m);
      x[1] = static_cast<float>(1.5 + 0.5 * g(rng) - 0.3 * m);
      for (int k = 0; k < 8; ++k) x[2 + k] = static_cast<float>(std::fabs(10 + 4 * g(rng) + (k < 4 ? 5 : -5) * m));
      s->y.push_back(pos ? 1 : -1);
      s->scene.push_back(0);
      s->qpoint.push_back(static_cast<uint32_t>(r));
      s->candidate.push_back(static_cast<uint32_t>(r));
      c->points.push_back({static_cast<float>(r), 0, x[0]});
      c->label.push_back(pos ? 1 : -1);
    }
    if (ctx.get<bool>("with_nan") && n > 0) s->x[0] = std::numeric_limits<float>::quiet_NaN();
    c->scene_id = "synthetic";
    ctx.output("samples", s);
    ctx.output("candidates", c);
  }
};

// Given scores and labels as one scene's candidate probabilities (hand-computed cases).
class GivenProbabilities : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.probabilities", "Probabilities and candidates from parameter lists.")
        .output("probabilities", "probabilities", "the scores")
        .output("candidates", "candidates", "candidates at height z = index / 10")
        .param(Param::List("scores", "", ParamType::Float).describe("one score per candidate"))
        .param(Param::List("labels", "", ParamType::Int).describe("+1 / -1 per candidate"))
        .param(Param::String("scene", "s").describe("scene id"))
        .param(Param::String("object_class", "").describe("the class the probabilities are the context of"));
  }
  void run(Context& ctx) override {
    auto p = std::make_shared<Probabilities>();
    p->object_class = ctx.get<std::string>("object_class");
    auto c = std::make_shared<Candidates>();
    auto scores = ctx.get<std::vector<double>>("scores");
    auto labels = ctx.get<std::vector<double>>("labels");
    if (scores.size() != labels.size()) throw Error("scores and labels differ in length");
    p->scene_id = c->scene_id = ctx.get<std::string>("scene");
    for (std::size_t k = 0; k < scores.size(); ++k) {
      p->p.push_back(static_cast<float>(scores[k]));
      p->label.push_back(labels[k] > 0 ? 1 : -1);
      c->label.push_back(labels[k] > 0 ? 1 : -1);
      c->points.push_back({0, 0, static_cast<float>(k) / 10});
    }
    ctx.output("probabilities", p);
    ctx.output("candidates", c);
  }
};

// Probabilities that know the answer: high on labelled positives, falling with height
// elsewhere (for pictures and plots without training a model).
class LabelProbabilities : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.label_probabilities", "Probabilities from the candidates' labels: 0.9 on positives, else 0.5 - z/5.")
        .input("candidates", "candidates", "labelled candidates")
        .output("probabilities", "probabilities", "per candidate")
        .param(Param::String("object_class", "").describe("class name recorded"));
  }
  void run(Context& ctx) override {
    auto c = ctx.input<Candidates>("candidates");
    auto p = std::make_shared<Probabilities>();
    p->scene_id = c->scene_id;
    p->object_class = ctx.get<std::string>("object_class");
    p->label = c->label;
    for (std::size_t k = 0; k < c->points.size(); ++k)
      p->p.push_back(!c->label.empty() && c->label[k] > 0 ? 0.9f : std::max(0.0f, 0.5f - c->points[k][2] / 5));
    ctx.output("probabilities", p);
  }
};

// A score that peaks at a target (sweep selection tests: the best variant is not at an
// end of the swept range, and a validation target and a test target can disagree).
class Closeness : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.closeness", "Metric closeness = -|x - target|; passes x through.")
        .input("x", "scalar", "input")
        .output("y", "scalar", "x unchanged")
        .param(Param::Float("target", 0).describe("where the score peaks"));
  }
  void run(Context& ctx) override {
    auto x = ctx.input<Scalar>("x");
    ctx.metric("closeness", 0.0 - std::fabs(x->value - ctx.get<double>("target")));
    ctx.output("y", x);
  }
};

// test.rows and test.rowsum: a chunkable samples wire (Context::chunk_rows / next_chunk).
// rows makes `rows` one-column rows x*1000 + r, whole or in chunks (fails at row fail_at
// when it is not negative); rowsum adds them up, chunk by chunk when they come so (fails
// after fail_after chunks when it is not negative). Each reports how many parts it saw.
class Rows : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.rows", "rows one-column samples x*1000 + r, whole or in chunks.")
        .input("x", "scalar", "input")
        .output("samples", "samples", "the rows")
        .chunkable_output("samples")
        .param(Param::Int("rows", 10).range(0, 10000000).describe("number of rows"))
        .param(Param::Int("fail_at", -1).range(-1, 10000000).describe("throw when making this row (-1: never)"));
  }
  void run(Context& ctx) override {
    const double x = ctx.input<Scalar>("x")->value;
    const std::size_t n = static_cast<std::size_t>(ctx.get<int>("rows")), per = ctx.chunk_rows("samples");
    const int fail_at = ctx.get<int>("fail_at");
    std::size_t parts = 0;
    for (std::size_t r0 = 0; r0 < n || (r0 == 0 && n == 0); r0 += per ? per : n) {
      const std::size_t m = per ? std::min(per, n - r0) : n;
      auto s = std::make_shared<Samples>();
      s->dim = 1;
      s->blocks = {{"v", 0, 1}};
      s->scene_ids = {ctx.key()};
      for (std::size_t r = r0; r < r0 + m; ++r) {
        if (static_cast<int>(r) == fail_at) throw std::runtime_error("row " + std::to_string(r) + " is bad");
        s->x.push_back(static_cast<float>(x * 1000 + static_cast<double>(r)));
        s->y.push_back(1);
        s->scene.push_back(0);
        s->qpoint.push_back(static_cast<uint32_t>(r));
        s->candidate.push_back(static_cast<uint32_t>(r));
      }
      ++parts;
      if (per) ctx.output_chunk("samples", s);
      else ctx.output("samples", s);
      if (n == 0) break;
    }
    ctx.metric("parts_written", static_cast<double>(parts));
  }
};

class RowSum : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.rowsum", "Sum of the rows' values, read whole or chunk by chunk.")
        .input("samples", "samples", "rows")
        .chunkable_input("samples")
        .output("y", "scalar", "their sum")
        .param(Param::Int("fail_after", -1).range(-1, 1000000).describe("throw after this many chunks (-1: never)"));
  }
  void run(Context& ctx) override {
    double sum = 0;
    std::size_t parts = 0, rows = 0;
    auto add = [&](const Samples& s) {
      for (float v : s.x) sum += v;
      rows += s.candidate.size();
      if (static_cast<int>(++parts) == ctx.get<int>("fail_after")) throw std::runtime_error("gave up after " + std::to_string(parts) + " chunks");
    };
    if (ctx.chunked("samples")) {
      if (ctx.input_data("samples")) throw std::runtime_error("a chunked input also has a whole value");
      while (auto d = ctx.next_chunk("samples")) add(*data_cast<Samples>(d));
    } else {
      add(*ctx.input<Samples>("samples"));
    }
    ctx.metric("parts_read", static_cast<double>(parts));
    ctx.metric("rows", static_cast<double>(rows));
    ctx.output("y", std::make_shared<Scalar>(sum));
  }
};

// test.rowcount: the rows of a samples input it takes only whole (not chunkable).
class RowCount : public Stage {
 public:
  static StageSpec spec() {
    return StageSpec("test.rowcount", "Number of rows of samples it reads whole.")
        .input("samples", "samples", "rows")
        .output("y", "scalar", "how many");
  }
  void run(Context& ctx) override {
    auto n = static_cast<double>(ctx.input<Samples>("samples")->candidate.size());
    ctx.metric("rows", n);
    ctx.output("y", std::make_shared<Scalar>(n));
  }
};

}  // namespace

CTX3D_PLUGIN("testing", "0.1", Source, LaterSource, Constant, Scale, Remade, Sum, SumEach, Slow, Spin, Fail, Random, UndeclaredSeed, WrongType, ReadNumber, Write, Metric, SyntheticSamples,
             GivenProbabilities, LabelProbabilities, Closeness, Rows, RowSum, RowCount)
