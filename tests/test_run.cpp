// Running graphs: mapping, concurrency, failures, caching, determinism, the run folder.
#include <chrono>
#include <fstream>
#include <thread>

#include <catch2/catch.hpp>

#include "helpers.hpp"
#include "ctx3d/artifacts.hpp"
#include "ctx3d/kernel/report.hpp"
#include "../kernel/src/cache.hpp"

using namespace ctx3d;

namespace {
struct Ran {
  RunResult res;
  nlohmann::json manifest;
  std::string log;
  double seconds = 0;
};

Ran run(const std::string& graph, const TempDir& t, int jobs = 2, bool cache = true, const Overrides& ov = {},
        const std::string& out = "out", uint64_t cache_max_bytes = 0, int shard_index = 0, int shard_count = 0,
        bool stream = true, std::size_t chunk_rows = 0, int window = -1, bool spill = true, uint64_t cache_min_free = 1) {
  auto p = plan_file(graph, ov);
  INFO(p.all());
  REQUIRE(p.ok);
  RunOptions opt;
  opt.out_dir = t / out;
  opt.jobs = jobs;
  opt.cache_dir = t / "cache";
  opt.use_cache = cache;
  opt.cache_max_bytes = cache_max_bytes;
  opt.cache_min_free_bytes = cache_min_free;  // 1 byte: these tests do not depend on the disk's free space
  opt.shard_index = shard_index;
  opt.shard_count = shard_count;
  opt.stream = stream;
  opt.chunk_rows = chunk_rows;
  opt.window = window;
  opt.spill = spill;
  std::ostringstream log;
  opt.log = &log;
  opt.progress = 0;
  Ran r;
  auto t0 = std::chrono::steady_clock::now();
  r.res = run_plan(p.plan, opt);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.log = log.str();
  auto mf = r.res.out_dir + "/manifest.json";
  if (fs::exists(mf)) r.manifest = read_json(mf);
  return r;
}

bool contains(const std::vector<std::string>& v, const std::string& x) { return std::find(v.begin(), v.end(), x) != v.end(); }

const char* kChain = R"(<graph name="chain" seed="3">
  <node id="src" stage="test.source"><param name="count" value="4"/><param name="base" value="1"/></node>
  <node id="a" stage="test.scale"><param name="factor" value="2"/><input port="x" from="src.out"/></node>
  <node id="b" stage="test.scale"><param name="factor" value="10"/><input port="x" from="a.y"/></node>
  <node id="c" stage="test.scale"><param name="factor" value="-1"/><input port="x" from="src.out"/></node>
  <node id="sum_b" stage="test.sum"><input port="x" from="b.y"/></node>
  <node id="sum_c" stage="test.sum"><input port="x" from="c.y"/></node>
</graph>)";
}  // namespace

TEST_CASE("a per-scene stage is mapped over every scene and gathered", "[run]") {
  TempDir t;
  auto r = run(t.file("chain.xml", kChain), t);
  INFO(r.log);
  REQUIRE(r.res.ok);
  // scenes 1..4: b = 20 * x, sum = 20 * 10 = 200; c = -x, sum = -10
  auto sb = node_of(r.manifest, "sum_b");
  CHECK(sb["metrics"]["_"]["sum"] == Approx(200));
  CHECK(node_of(r.manifest, "sum_c")["metrics"]["_"]["sum"] == Approx(-10));
  auto b = node_of(r.manifest, "b");
  CHECK(b["items"] == 4);
  CHECK(b["metrics"]["s3"]["y"] == Approx(80));
  CHECK(b["outputs"]["y"].size() == 4);
}

TEST_CASE("a port read scene by scene is dropped scene by scene, gathered or kept outputs are not", "[run]") {
  TempDir t;
  auto f = t.file("chain.xml", kChain);
  auto r = run(f, t);
  INFO(r.log);
  REQUIRE(r.res.ok);
  // src.out is read per scene by a and c, a.y by b: dropped once those items ran. b.y and
  // c.y are gathered by the sums: kept whole until the sums finish.
  CHECK(node_of(r.manifest, "src")["items_dropped_early"] == 4);
  CHECK(node_of(r.manifest, "a")["items_dropped_early"] == 4);
  CHECK(node_of(r.manifest, "b")["items_dropped_early"] == 0);
  CHECK(node_of(r.manifest, "c")["items_dropped_early"] == 0);
  // The manifest still describes every dropped item, and the results are the same.
  auto a = node_of(r.manifest, "a");
  REQUIRE(a["outputs"]["y"].size() == 4);
  for (auto& it : a["outputs"]["y"]) {
    CHECK(it["type"] == "scalar");
    CHECK(it["summary"] != "dropped");
  }
  CHECK(node_of(r.manifest, "sum_b")["metrics"]["_"]["sum"] == Approx(200));
  CHECK(node_of(r.manifest, "sum_c")["metrics"]["_"]["sum"] == Approx(-10));
  // A broadcast single value is never dropped per item: every item reads it.
  auto bc = run(t.file("bc.xml", R"(<graph>
  <node id="src" stage="test.source"><param name="count" value="3"/></node>
  <node id="k" stage="test.constant"><param name="value" value="100"/></node>
  <node id="s" stage="test.scale"><param name="factor" value="1"/>
    <input port="x" from="src.out"/><input port="b" from="k.out"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="s.y"/></node>
</graph>)"), t, 2, false, {}, "bc");
  REQUIRE(bc.res.ok);
  CHECK(node_of(bc.manifest, "k")["items_dropped_early"] == 0);
  CHECK(node_of(bc.manifest, "src")["items_dropped_early"] == 3);
  CHECK(node_of(bc.manifest, "sum")["metrics"]["_"]["sum"] == Approx(303));
}

namespace {
const char* kStream = R"(<graph name="stream" seed="3">
  <var name="n" value="12"/>
  <var name="fail_on" value="none"/>
  <node id="src" stage="test.source"><param name="count" value="${n}"/></node>
  <node id="a" stage="test.slow"><param name="ms" value="30"/><input port="x" from="src.out"/></node>
  <node id="f" stage="test.fail"><param name="on" value="${fail_on}"/><input port="x" from="a.y"/></node>
  <node id="b" stage="test.scale"><param name="factor" value="3"/><input port="x" from="f.y"/></node>
  <node id="k" stage="test.constant"><param name="value" value="1"/></node>
  <node id="c" stage="test.scale"><param name="factor" value="1"/>
    <input port="x" from="b.y"/><input port="b" from="k.out"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="c.y"/></node>
</graph>)";
}  // namespace

TEST_CASE("scenes stream through a chain of per-scene nodes: a few are held at once, the results are the same", "[run]") {
  TempDir t;
  auto f = t.file("stream.xml", kStream);
  auto s = run(f, t, 2, false, {}, "streamed");
  INFO(s.log);
  REQUIRE(s.res.ok);
  auto w = run(f, t, 2, false, {}, "whole", 0, 0, 0, false);
  INFO(w.log);
  REQUIRE(w.res.ok);
  // sum over k < 12 of 3k + 1
  CHECK(node_of(s.manifest, "sum")["metrics"]["_"]["sum"] == Approx(210));
  CHECK(node_of(w.manifest, "sum")["metrics"]["_"]["sum"] == Approx(210));
  for (auto id : {"f", "b", "c"}) {
    CHECK(node_of(s.manifest, id)["streamed"] == true);
    CHECK_FALSE(node_of(w.manifest, id).contains("streamed"));
    CHECK(node_of(s.manifest, id)["metrics"] == node_of(w.manifest, id)["metrics"]);
  }
  // a's scene i is read by f right after it is made and dropped: with two workers a few are
  // alive at once. Node after node, all twelve are (f starts when a has finished).
  CHECK(node_of(s.manifest, "a")["items_held_peak"].get<int>() <= 4);
  CHECK(node_of(s.manifest, "f")["items_held_peak"].get<int>() <= 4);
  CHECK(node_of(w.manifest, "a")["items_held_peak"] == 12);
  // c's outputs are gathered by sum: held whole either way.
  CHECK(node_of(s.manifest, "c")["items_held_peak"] == 12);
}

// a.y is gathered one by one only (spilled); c.y by a one-by-one gather and a whole one (held).
const char* kSpill = R"(<graph name="spill" seed="3">
  <node id="src" stage="test.source"><param name="count" value="12"/></node>
  <node id="a" stage="test.scale"><param name="factor" value="2"/><input port="x" from="src.out"/></node>
  <var name="strict" value="true"/>
  <node id="each" stage="test.sum_each"><param name="one_at_a_time" value="${strict}"/><input port="x" from="a.y"/></node>
  <node id="c" stage="test.scale"><param name="factor" value="-1"/><input port="x" from="src.out"/></node>
  <node id="each_c" stage="test.sum_each"><input port="x" from="c.y"/></node>
  <node id="all_c" stage="test.sum"><input port="x" from="c.y"/></node>
</graph>)";

TEST_CASE("scenes only gathered one by one wait on disk, not in memory, with the same results", "[run]") {
  TempDir t;
  auto f = t.file("spill.xml", kSpill);
  auto s = run(f, t, 2, true, {}, "spilled");
  INFO(s.log);
  REQUIRE(s.res.ok);
  Overrides lax;
  lax.vars["strict"] = "false";
  auto h = run(f, t, 2, false, lax, "held", 0, 0, 0, true, 0, -1, false);
  INFO(h.log);
  REQUIRE(h.res.ok);
  // sum over k < 12 of 2k = 132; of -k = -66
  for (auto* r : {&s, &h}) {
    CHECK(node_of(r->manifest, "each")["metrics"]["_"]["sum"] == Approx(132));
    CHECK(node_of(r->manifest, "each")["metrics"]["_"]["items"] == 12);
    CHECK(node_of(r->manifest, "each_c")["metrics"]["_"]["sum"] == Approx(-66));
    CHECK(node_of(r->manifest, "all_c")["metrics"]["_"]["sum"] == Approx(-66));
  }
  // a's scenes went to files as they were made, so a never held more than it was making;
  // held, all 12 waited for the gather. c is also read whole, so it is held either way.
  CHECK(node_of(s.manifest, "a")["items_spilled"] == 12);
  CHECK(node_of(s.manifest, "a")["spilled_mb"].get<double>() > 0);
  CHECK(node_of(s.manifest, "a")["items_held_peak"] == 0);
  CHECK_FALSE(node_of(h.manifest, "a").contains("items_spilled"));
  CHECK(node_of(h.manifest, "a")["items_held_peak"] == 12);
  CHECK_FALSE(node_of(s.manifest, "c").contains("items_spilled"));
  CHECK(node_of(s.manifest, "c")["items_held_peak"] == 12);
  // The manifest still describes the spilled scenes, and their folder is gone.
  REQUIRE(node_of(s.manifest, "a")["outputs"]["y"].size() == 12);
  CHECK(node_of(s.manifest, "a")["outputs"]["y"][0]["type"] == "scalar");
  CHECK_FALSE(fs::exists(t / "spilled.spill"));
  // Held in memory, each scene outlives its turn: the strict reader says so.
  auto strict_held = run(f, t, 2, false, {}, "strict_held", 0, 0, 0, true, 0, -1, false);
  CHECK_FALSE(strict_held.res.ok);
  CHECK(strict_held.res.error.find("is still in memory") != std::string::npos);
  // Reused from the cache the next time, with the same sum.
  auto again = run(f, t, 2, true, {}, "again");
  REQUIRE(again.res.ok);
  CHECK(node_of(again.manifest, "each")["status"] == "reused");
  CHECK(node_of(again.manifest, "each")["metrics"]["_"]["sum"] == Approx(132));
  // a reused, each run again (another parameter): a's scenes are read from their cache
  // entries one at a time, as each() gets to them, not all at once (strict still holds).
  Overrides offset;
  offset.params.emplace_back("each.offset", "1");
  auto reread = run(f, t, 2, true, offset, "reread");
  INFO(reread.log);
  REQUIRE(reread.res.ok);
  CHECK(node_of(reread.manifest, "a")["status"] == "reused");
  CHECK(node_of(reread.manifest, "a")["cache_items_read_when_needed"] == 36);  // 12 scenes, each's three passes
  CHECK(node_of(reread.manifest, "each")["metrics"]["_"]["sum"] == Approx(133));
}

// c needs a slow whole value (m, a model's stand-in) besides a's scenes: without a window a
// makes every scene while m is made, and they all wait in memory for c.
const char* kAhead = R"(<graph name="ahead" seed="3">
  <node id="src" stage="test.source"><param name="count" value="24"/></node>
  <node id="a" stage="test.scale"><param name="factor" value="2"/><input port="x" from="src.out"/></node>
  <node id="k" stage="test.constant"><param name="value" value="1"/></node>
  <node id="m" stage="test.slow"><param name="ms" value="400"/><input port="x" from="k.out"/></node>
  <node id="c" stage="test.scale"><param name="factor" value="1"/>
    <input port="x" from="a.y"/><input port="b" from="m.y"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="c.y"/></node>
</graph>)";

TEST_CASE("a chain runs at most a window of scenes ahead of a reader that waits for a whole value", "[run]") {
  TempDir t;
  auto f = t.file("ahead.xml", kAhead);
  auto w = run(f, t, 2, false, {}, "window", 0, 0, 0, true, 0, 3);
  INFO(w.log);
  REQUIRE(w.res.ok);
  auto u = run(f, t, 2, false, {}, "unlimited", 0, 0, 0, true, 0, 0);
  INFO(u.log);
  REQUIRE(u.res.ok);
  // sum over k < 24 of (2k + 1)
  CHECK(node_of(w.manifest, "sum")["metrics"]["_"]["sum"] == Approx(576));
  CHECK(node_of(u.manifest, "sum")["metrics"]["_"]["sum"] == Approx(576));
  CHECK(w.manifest["window"] == 3);
  CHECK(u.manifest["window"] == 0);
  // While m sleeps, a makes 3 scenes and holds the other 21 back; then c takes them as a
  // makes them. Without the window a makes all 24 while m sleeps.
  CHECK(node_of(w.manifest, "a")["items_held_peak"].get<int>() <= 5);
  CHECK(node_of(w.manifest, "a")["items_held_back_peak"].get<int>() >= 18);
  CHECK(node_of(u.manifest, "a")["items_held_peak"] == 24);
  CHECK_FALSE(w.manifest.contains("window_released"));
  CHECK_FALSE(node_of(u.manifest, "a").contains("items_held_back_peak"));
}

// c waits for g, which gathers b, which reads a scene by scene: holding a back for c would
// wait for ever (g needs every scene of a), so c does not hold it back.
const char* kAheadLoop = R"(<graph name="ahead_loop" seed="3">
  <node id="src" stage="test.source"><param name="count" value="12"/></node>
  <node id="a" stage="test.scale"><param name="factor" value="2"/><input port="x" from="src.out"/></node>
  <node id="b" stage="test.scale"><param name="factor" value="1"/><input port="x" from="a.y"/></node>
  <node id="g" stage="test.sum"><input port="x" from="b.y"/></node>
  <node id="c" stage="test.scale"><param name="factor" value="1"/>
    <input port="x" from="a.y"/><input port="b" from="g.sum"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="c.y"/></node>
</graph>)";

TEST_CASE("a reader waiting for a value made from the chain itself does not hold the chain back", "[run]") {
  TempDir t;
  auto f = t.file("loop.xml", kAheadLoop);
  auto w = run(f, t, 2, false, {}, "window", 0, 0, 0, true, 0, 1);
  INFO(w.log);
  REQUIRE(w.res.ok);
  // g: sum over k < 12 of 2k; sum: that of (2k + 132)
  CHECK(node_of(w.manifest, "g")["metrics"]["_"]["sum"] == Approx(132));
  CHECK(node_of(w.manifest, "sum")["metrics"]["_"]["sum"] == Approx(132 + 12 * 132));
  CHECK_FALSE(w.manifest.contains("window_released"));  // never held back, so never let go for want of work
}

TEST_CASE("scenes emitted for later are made when a per-scene reader first needs them, once each", "[run][cache]") {
  TempDir t;
  const std::string log = t / "made.txt";
  auto graph = [&](const std::string& on, bool gathered) {
    return std::string(R"(<graph name="later" seed="3">
  <node id="src" stage="test.later"><param name="count" value="6"/><param name="on" value=")") + on +
           R"("/><param name="log" value=")" + log + R"("/></node>
  <node id="a" stage="test.scale"><param name="factor" value="2"/><input port="x" from="src.out"/></node>
  <node id="sum" stage="test.sum"><input port="x" from=")" + (gathered ? "src.out" : "a.y") + R"("/></node>
</graph>)";
  };
  auto made = [&] {
    std::vector<std::string> keys;
    std::ifstream in(log);
    for (std::string k; std::getline(in, k);) keys.push_back(k);
    std::sort(keys.begin(), keys.end());
    return keys;
  };
  const std::vector<std::string> all{"s0", "s1", "s2", "s3", "s4", "s5"};
  auto f = t.file("later.xml", graph("", false));
  auto r = run(f, t, 2, true, {}, "first");
  INFO(r.log);
  REQUIRE(r.res.ok);
  CHECK(node_of(r.manifest, "src")["metrics"]["_"]["later"] == 1);
  CHECK(node_of(r.manifest, "src")["items_made_later"] == 6);
  CHECK(node_of(r.manifest, "sum")["metrics"]["_"]["sum"] == Approx(30));
  CHECK(made() == all);  // each once, by a's task for it
  CHECK(node_of(r.manifest, "src")["outputs"]["out"][0]["summary"].get<std::string>().find("made when read") != std::string::npos);
  // Not stored (storing would make them all); run again, src lists them with the same
  // digest and a's scenes come from the cache: nothing is made.
  auto again = run(f, t, 2, true, {}, "again");
  INFO(again.log);
  REQUIRE(again.res.ok);
  CHECK(node_of(again.manifest, "a")["status"] == "reused");
  CHECK(made() == all);
  // Gathered whole, they are made at once, as emit() would give them.
  fs::remove(log);
  auto g = run(t.file("gathered.xml", graph("", true)), t, 2, false, {}, "gathered");
  REQUIRE(g.res.ok);
  CHECK(node_of(g.manifest, "src")["metrics"]["_"]["later"] == 0);
  CHECK(node_of(g.manifest, "sum")["metrics"]["_"]["sum"] == Approx(15));
  CHECK(made() == all);
  // Failing to make one fails its reader, naming the source, the scene and the reason.
  auto bad = run(t.file("bad.xml", graph("s3", false)), t, 2, false, {}, "bad");
  CHECK_FALSE(bad.res.ok);
  INFO(bad.res.error);
  CHECK(bad.res.error.find("node 'a'") != std::string::npos);
  CHECK(bad.res.error.find("node 'src' (stage test.later), scene 's3'") != std::string::npos);
  CHECK(bad.res.error.find("cannot make s3") != std::string::npos);
}

TEST_CASE("a streamed node's scenes have the keys they would have node after node", "[run][cache]") {
  TempDir t;
  auto f = t.file("stream.xml", kStream);
  REQUIRE(run(f, t, 2, true, {}, "one", 0, 0, 0, false).res.ok);  // cached node after node
  Overrides more;
  more.vars["n"] = "14";
  auto r = run(f, t, 2, true, more, "two");  // streamed: 12 of 14 scenes are hits
  INFO(r.log);
  REQUIRE(r.res.ok);
  CHECK(node_of(r.manifest, "b")["streamed"] == true);
  for (auto id : {"a", "f", "b", "c"}) {
    INFO(id);
    CHECK(r.log.find(std::string(id) + ": 12 of 14 scenes from the cache") != std::string::npos);
  }
  CHECK(node_of(r.manifest, "sum")["metrics"]["_"]["sum"] == Approx(3 * 91 + 14));
  auto again = run(f, t, 2, true, more, "three");
  REQUIRE(again.res.ok);
  CHECK(node_of(again.manifest, "c")["status"] == "reused");
}

TEST_CASE("a failure inside a streamed chain ends the run and names the scene", "[run]") {
  TempDir t;
  Overrides ov;
  ov.vars["fail_on"] = "s5";
  auto r = run(t.file("stream.xml", kStream), t, 2, false, ov);
  INFO(r.log);
  CHECK_FALSE(r.res.ok);
  CHECK(r.res.error.find("node 'f'") != std::string::npos);
  CHECK(r.res.error.find("scene 's5'") != std::string::npos);
  CHECK(node_of(r.manifest, "f")["status"] == "failed");
  CHECK(node_of(r.manifest, "sum")["status"] == "not run");
}

namespace {
const char* kChunks = R"(<graph name="chunks" seed="3">
  <var name="fail_at" value="-1"/>
  <var name="fail_after" value="-1"/>
  <var name="count" value="3"/>
  <node id="src" stage="test.source"><param name="count" value="${count}"/></node>
  <node id="a" stage="test.scale"><param name="factor" value="1"/><input port="x" from="src.out"/></node>
  <node id="r" stage="test.rows"><param name="rows" value="10"/><param name="fail_at" value="${fail_at}"/>
    <input port="x" from="a.y"/></node>
  <node id="s" stage="test.rowsum"><param name="fail_after" value="${fail_after}"/><input port="samples" from="r.samples"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="s.y"/></node>
</graph>)";
Ran run_chunks(const std::string& graph, const TempDir& t, std::size_t chunk_rows, const std::string& out,
               bool cache = false, const Overrides& ov = {}) {
  return run(graph, t, 2, cache, ov, out, 0, 0, 0, true, chunk_rows);
}
}  // namespace

TEST_CASE("chunks (run --chunks): a chunkable output and its reader pass each scene in parts, with the same results", "[run]") {
  TempDir t;
  auto f = t.file("chunks.xml", kChunks);
  auto whole = run_chunks(f, t, 0, "whole");
  INFO(whole.log);
  REQUIRE(whole.res.ok);
  auto parts = run_chunks(f, t, 3, "parts");
  INFO(parts.log);
  REQUIRE(parts.res.ok);
  // scenes 0, 1, 2: rows x*1000 + r, r < 10: 10 * 1000 * (0 + 1 + 2) + 3 * 45
  CHECK(node_of(whole.manifest, "sum")["metrics"]["_"]["sum"] == Approx(30135));
  CHECK(node_of(parts.manifest, "sum")["metrics"]["_"]["sum"] == Approx(30135));
  for (auto scene : {"s0", "s1", "s2"}) {
    CHECK(node_of(whole.manifest, "s")["metrics"][scene]["parts_read"] == 1);
    CHECK(node_of(parts.manifest, "s")["metrics"][scene]["parts_read"] == 4);  // 3 + 3 + 3 + 1
    CHECK(node_of(parts.manifest, "r")["metrics"][scene]["parts_written"] == 4);
    CHECK(node_of(parts.manifest, "s")["metrics"][scene]["rows"] == 10);
  }
  CHECK(node_of(parts.manifest, "r")["items_chunked"] == 3);
  CHECK(node_of(parts.manifest, "s")["items_chunked"] == 3);
  CHECK(node_of(parts.manifest, "r")["items_held_peak"] == 0);  // never whole
  CHECK_FALSE(node_of(whole.manifest, "r").contains("items_chunked"));
}

TEST_CASE("chunks (run --chunks): the writer's scene is stored as its chunks, and a reader that runs again reads them from the cache part by part", "[run][cache]") {
  TempDir t;
  auto f = t.file("chunks.xml", kChunks);
  auto first = run_chunks(f, t, 4, "first", true);
  INFO(first.log);
  REQUIRE(first.res.ok);
  CHECK(first.log.find("not cached") == std::string::npos);
  // Each of r's three scenes is an entry of three part files (10 rows in fours), none whole.
  std::size_t parts = 0, wholes = 0;
  for (auto& e : fs::recursive_directory_iterator(t / "cache/objects")) {
    auto name = e.path().filename().string();
    parts += name.rfind("out.samples.0.part.", 0) == 0;
    wholes += name == "out.samples.0.bin";
  }
  CHECK(parts == 9);
  CHECK(wholes == 0);
  CHECK_FALSE((fs::exists(t / "cache/tmp") && !fs::is_empty(t / "cache/tmp")));  // no staging left behind
  // Same graph, no --chunks: everything reused, nothing read.
  auto again = run_chunks(f, t, 0, "again", true);
  INFO(again.log);
  REQUIRE(again.res.ok);
  CHECK(node_of(again.manifest, "r")["status"] == "reused");
  CHECK(node_of(again.manifest, "sum")["metrics"]["_"]["sum"] == Approx(30135));
  // The reader changes (a parameter that changes nothing it computes): r is reused, and s
  // reads each scene from r's entries in its three parts, with or without --chunks.
  Overrides ov;
  ov.vars["fail_after"] = "1000";
  for (std::size_t chunks : {std::size_t(0), std::size_t(2)}) {
    auto reader = run_chunks(f, t, chunks, "reader" + std::to_string(chunks), true, ov);
    INFO(reader.log);
    REQUIRE(reader.res.ok);
    CHECK(node_of(reader.manifest, "r")["status"] == "reused");
    CHECK(node_of(reader.manifest, "s")["status"] == "ran");
    CHECK(node_of(reader.manifest, "s")["items_chunked"] == 3);
    for (auto scene : {"s0", "s1", "s2"}) {
      CHECK(node_of(reader.manifest, "s")["metrics"][scene]["parts_read"] == 3);
      CHECK(node_of(reader.manifest, "s")["metrics"][scene]["rows"] == 10);
    }
    CHECK(node_of(reader.manifest, "sum")["metrics"]["_"]["sum"] == Approx(30135));
    ov.vars["fail_after"] = "1001";  // (the second pass runs s again too)
  }
  // A reader that takes the scene only whole: the chunked entries are no use to it, so r runs.
  std::string g = kChunks;
  g.insert(g.rfind("</graph>"), R"(<node id="c" stage="test.rowcount"><input port="samples" from="r.samples"/></node>)");
  {  // --explain says why
    auto p = plan_file(t.file("whole.xml", g));
    REQUIRE(p.ok);
    RunOptions opt;
    opt.cache_dir = t / "cache";
    opt.chunk_rows = 4;
    auto lines = explain_plan(p.plan, opt);
    bool said = false;
    for (auto& l : lines) said = said || l.find("r (test.rows): run: 3 of its 3 scenes are stored in chunks and a reader takes them whole") == 0;
    INFO(join(lines, "\n"));
    CHECK(said);
  }
  auto whole = run_chunks(t.file("whole.xml", g), t, 4, "whole", true);
  INFO(whole.log);
  REQUIRE(whole.res.ok);
  CHECK(node_of(whole.manifest, "r")["status"] == "ran");
  CHECK(node_of(whole.manifest, "c")["metrics"]["s1"]["rows"] == 10);
  CHECK(node_of(whole.manifest, "sum")["metrics"]["_"]["sum"] == Approx(30135));
  // ... and its whole scenes replace the chunked entries, so it runs only once.
  auto twice = run_chunks(t.file("whole.xml", g), t, 4, "twice", true);
  INFO(twice.log);
  REQUIRE(twice.res.ok);
  CHECK(node_of(twice.manifest, "r")["status"] == "reused");
  CHECK(node_of(twice.manifest, "c")["status"] == "reused");
  // The first graph's reader, run again, now gets r's scenes whole from the cache.
  ov.vars["fail_after"] = "1002";
  auto back = run_chunks(f, t, 4, "back", true, ov);
  INFO(back.log);
  REQUIRE(back.res.ok);
  CHECK(node_of(back.manifest, "r")["status"] == "reused");
  CHECK(node_of(back.manifest, "s")["metrics"]["s2"]["parts_read"] == 1);
  CHECK(node_of(back.manifest, "sum")["metrics"]["_"]["sum"] == Approx(30135));
}

TEST_CASE("chunks (run --chunks): scenes stored as chunks beside scenes to compute: each read part by part", "[run][cache]") {
  TempDir t;
  auto f = t.file("chunks.xml", kChunks);
  Overrides two;
  two.vars["count"] = "2";
  auto first = run_chunks(f, t, 4, "first", true, two);
  INFO(first.log);
  REQUIRE(first.res.ok);
  Overrides three;
  three.vars["fail_after"] = "1000";
  auto next = run_chunks(f, t, 4, "next", true, three);
  INFO(next.log);
  REQUIRE(next.res.ok);
  CHECK(next.log.find("r: 2 of 3 scenes from the cache") != std::string::npos);
  for (auto scene : {"s0", "s1", "s2"}) CHECK(node_of(next.manifest, "s")["metrics"][scene]["parts_read"] == 3);
  CHECK(node_of(next.manifest, "sum")["metrics"]["_"]["sum"] == Approx(30135));
}

TEST_CASE("chunks (run --chunks): a scene whose chunks outgrow the cache's share is not stored, and the run goes on", "[run][cache]") {
  TempDir t;
  auto f = t.file("chunks.xml", kChunks);
  // Each part holds 4 rows; a quarter of a 400-byte cache is less than one scene's parts.
  auto r = run(f, t, 2, true, {}, "small", 400, 0, 0, true, 4);
  INFO(r.log);
  REQUIRE(r.res.ok);
  CHECK(r.log.find("r [s0]: not cached (its chunks pass a quarter of") != std::string::npos);
  CHECK(node_of(r.manifest, "sum")["metrics"]["_"]["sum"] == Approx(30135));
  CHECK_FALSE((fs::exists(t / "cache/tmp") && !fs::is_empty(t / "cache/tmp")));
}

TEST_CASE("chunks (run --chunks): a writer or a reader failing mid-scene ends the run with its own message", "[run]") {
  TempDir t;
  auto f = t.file("chunks.xml", kChunks);
  Overrides w;
  w.vars["fail_at"] = "5";
  auto writer = run_chunks(f, t, 2, "writer", true, w);  // (cached: its parts must not stay behind)
  INFO(writer.log);
  CHECK_FALSE(writer.res.ok);
  CHECK_FALSE((fs::exists(t / "cache/tmp") && !fs::is_empty(t / "cache/tmp")));
  CHECK(writer.res.error.find("node 'r'") != std::string::npos);
  CHECK(writer.res.error.find("row 5 is bad") != std::string::npos);
  CHECK(node_of(writer.manifest, "r")["status"] == "failed");
  CHECK(node_of(writer.manifest, "s")["status"] != "ran");
  Overrides r;
  r.vars["fail_after"] = "2";
  auto reader = run_chunks(f, t, 2, "reader", false, r);
  INFO(reader.log);
  CHECK_FALSE(reader.res.ok);
  CHECK(reader.res.error.find("node 's'") != std::string::npos);
  CHECK(reader.res.error.find("gave up after 2 chunks") != std::string::npos);
}

TEST_CASE("a single value is broadcast to every scene of a mapped stage", "[run]") {
  TempDir t;
  auto f = t.file("bc.xml", R"(<graph>
  <node id="src" stage="test.source"><param name="count" value="3"/></node>
  <node id="k" stage="test.constant"><param name="value" value="100"/></node>
  <node id="s" stage="test.scale"><param name="factor" value="1"/>
    <input port="x" from="src.out"/><input port="b" from="k.out"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="s.y"/></node>
</graph>)");
  auto r = run(f, t);
  REQUIRE(r.res.ok);
  CHECK(node_of(r.manifest, "sum")["metrics"]["_"]["sum"] == Approx(303));
}

TEST_CASE("the manifest records graph, parameters, plugins, seeds, times and memory", "[run]") {
  TempDir t;
  auto r = run(t.file("chain.xml", kChain), t);
  REQUIRE(r.res.ok);
  auto& m = r.manifest;
  CHECK(m["status"] == "complete");
  CHECK(m["graph"]["name"] == "chain");
  CHECK(m["graph"]["sha1"].get<std::string>().size() == 40);
  CHECK(m["graph"]["sources"][0]["text"].get<std::string>().find("test.source") != std::string::npos);
  CHECK(m["seed"] == 3);
  CHECK(m["jobs"] == 2);
  REQUIRE(m["plugins"].size() == 1);
  CHECK(m["plugins"][0]["fingerprint"] == kernel_fingerprint());
  auto a = node_of(m, "a");
  CHECK(a["params"]["factor"] == "2");
  CHECK(a["params"]["mode"] == "plain");  // default recorded too
  CHECK(a["inputs"]["x"][0] == "src.out");
  CHECK(a["wall_s"].get<double>() >= 0);
  CHECK(a["peak_rss_mb"].get<double>() >= 0);
  CHECK(a["cache_key"].get<std::string>().size() == 40);
  CHECK(a.contains("seed_base"));
  CHECK(fs::exists(r.res.out_dir + "/run.log"));
}

TEST_CASE("two independent slow branches run concurrently with --jobs 2", "[run][timing]") {
  TempDir t;
  auto f = t.file("par.xml", R"(<graph>
  <node id="k" stage="test.constant"/>
  <node id="left" stage="test.slow"><param name="ms" value="800"/><input port="x" from="k.out"/></node>
  <node id="right" stage="test.slow"><param name="ms" value="800"/><input port="x" from="k.out"/></node>
</graph>)");
  auto one = run(f, t, 1, false, {}, "one");
  auto two = run(f, t, 2, false, {}, "two");
  REQUIRE(one.res.ok);
  REQUIRE(two.res.ok);
  INFO("jobs 1: " << one.seconds << " s, jobs 2: " << two.seconds << " s");
  CHECK(one.seconds >= 1.6);
  CHECK(two.seconds < 1.3);  // about one branch's time, never two
  // Not a terminal: progress comes as plain lines.
  CHECK(two.log.find("ctx3d: left: ") != std::string::npos);
  CHECK(two.log.find("%") != std::string::npos);
}

TEST_CASE("the manifest records each node's CPU time: two busy threads use more than one core", "[run][timing]") {
  TempDir t;
  // spin burns 0.6 s of CPU on each of its 2 threads (by their CPU clocks, so the CPU is the
  // same on a busy machine; only the wall time grows); slow sleeps (almost no CPU).
  auto f = t.file("cpu.xml", R"(<graph>
  <node id="k" stage="test.constant"/>
  <node id="spin" stage="test.spin"><param name="ms" value="600"/><input port="x" from="k.out"/></node>
  <node id="slow" stage="test.slow"><param name="ms" value="400"/><input port="x" from="spin.y"/></node>
</graph>)");
  auto load = [] {
    double l = 0;
    std::ifstream("/proc/loadavg") >> l;
    return l;
  };
  // cpu_s > 1.3 wall_s needs two free cores: on a shared machine a run may not get them, so
  // up to three tries; if none did and the machine was busy, that one check is skipped.
  bool parallel = false;
  double last_ratio = 0, load_before = 0;
  for (int attempt = 0; attempt < 3 && !parallel; ++attempt) {
    load_before = load();
    auto r = run(f, t, 2, false, {}, "out" + std::to_string(attempt));
    INFO(r.log);
    REQUIRE(r.res.ok);
    auto& m = r.manifest;
    for (auto& n : m["nodes"]) {
      INFO(n["id"]);
      REQUIRE(n.contains("cpu_s"));
      REQUIRE(n.contains("cores_used"));
      CHECK(n["cpu_s"].get<double>() >= 0);
      CHECK(n["cores_used"].get<double>() >= 0);
    }
    auto spin = node_of(m, "spin"), slow = node_of(m, "slow");
    REQUIRE(spin["metrics"]["_"]["threads"].get<double>() == 2);
    double cpu = spin["cpu_s"], wall = spin["wall_s"];
    INFO("spin: cpu " << cpu << " s, wall " << wall << " s; slow: cpu " << slow["cpu_s"].get<double>() << " s, wall "
                      << slow["wall_s"].get<double>() << " s");
    CHECK(cpu >= 2 * 0.6 * 0.95);  // both threads' CPU: the helper's too, not only the pool thread's
    CHECK(cpu <= 2 * 0.6 + 0.3);   // and not the sleeping node's or the kernel's
    CHECK(spin["cores_used"].get<double>() == Approx(cpu / wall));
    CHECK(slow["cpu_s"].get<double>() < 0.5 * slow["wall_s"].get<double>());  // sleeping is not CPU
    // The run's CPU (the process's, read at the schedule's ends) covers the node's, within
    // the tracker's 20 ms sampling of helper threads (a CI run once gave 1.2067 vs 1.2094).
    CHECK(m["cpu_s"].get<double>() >= cpu - 0.02);
    last_ratio = cpu / wall;
    parallel = cpu > 1.3 * wall;
  }
  unsigned cores = std::thread::hardware_concurrency();
  bool busy = cores < 2 || load_before > cores - 0.5;
  INFO("spin's cpu_s / wall_s: " << last_ratio << "; load average before the run " << load_before << " on " << cores << " cores");
  if (!parallel && busy) WARN("the machine is busy: cpu_s > 1.3 wall_s not checked (" << last_ratio << ")");
  else CHECK(parallel);
}

TEST_CASE("mapped items share the cores, the last items of a node get the cores the others freed", "[run]") {
  TempDir t;
  auto f = t.file("threads.xml", R"(<graph>
  <node id="src" stage="test.source"><param name="count" value="5"/></node>
  <node id="slow" stage="test.slow"><param name="ms" value="100"/><input port="x" from="src.out"/></node>
</graph>)");
  for (int jobs : {1, 2}) {
    auto r = run(f, t, jobs, false, {}, "out" + std::to_string(jobs));
    REQUIRE(r.res.ok);
    auto m = node_of(r.manifest, "slow")["metrics"];
    // Items start in order: s0..s3 find another item still to start and get one core each
    // (two workers); s4, the last, gets both.
    for (int k = 0; k < 5; ++k)
      CHECK(m["s" + std::to_string(k)]["threads"].get<double>() == (jobs == 2 && k == 4 ? 2 : 1));
  }
}

TEST_CASE("an exception in a stage stops the run, naming node, stage and scene", "[run]") {
  TempDir t;
  auto f = t.file("fail.xml", R"(<graph>
  <node id="src" stage="test.source"><param name="count" value="4"/></node>
  <node id="bad" stage="test.fail"><param name="on" value="s2"/><param name="message" value="bad scan: all points NaN"/>
    <input port="x" from="src.out"/></node>
  <node id="after" stage="test.sum"><input port="x" from="bad.y"/></node>
  <node id="slow" stage="test.slow"><param name="ms" value="300"/><input port="x" from="src.out"/></node>
</graph>)");
  auto r = run(f, t, 2, false);
  CHECK_FALSE(r.res.ok);
  CHECK(r.res.error == "node 'bad' (stage test.fail) failed on scene 's2': bad scan: all points NaN");
  CHECK(node_of(r.manifest, "after")["status"] == "not run");
  CHECK(node_of(r.manifest, "bad")["status"] == "failed");
}

TEST_CASE("a failure is a typed value: its kind tells bad data from a crash, a broken contract and refused options", "[run]") {
  TempDir t;
  auto graph = [&](const std::string& what) {
    return t.file("k_" + what + ".xml", R"(<graph>
  <node id="src" stage="test.source"><param name="count" value="3"/></node>
  <node id="bad" stage="test.fail"><param name="on" value="s1"/><param name="throw" value=")" + what +
                                           R"("/><param name="message" value="no floor found"/>
    <input port="x" from="src.out"/></node>
</graph>)");
  };
  struct Case {
    std::string what;
    RunError::Kind kind;
    std::string message;
  };
  for (const auto& c : std::vector<Case>{
           {"error", RunError::Kind::Stage, "no floor found"},
           {"runtime", RunError::Kind::Crash, "the stage threw std::runtime_error: no floor found"},
           {"alloc", RunError::Kind::Crash, "the stage threw std::bad_alloc: std::bad_alloc"},
           {"int", RunError::Kind::Crash, "the stage threw an exception that is not a std::exception"},
           {"nothing", RunError::Kind::Contract, "the stage finished without producing its output 'y'"}}) {
    auto r = run(graph(c.what), t, 2, false, {}, "out_" + c.what);
    INFO(c.what << ": " << r.res.error);
    CHECK_FALSE(r.res.ok);
    REQUIRE(r.res.failure);
    CHECK(r.res.failure->kind == c.kind);
    CHECK(r.res.failure->node == "bad");
    CHECK(r.res.failure->stage == "test.fail");
    CHECK(r.res.failure->scene == "s1");
    CHECK(r.res.failure->message == c.message);
    CHECK(r.res.error == r.res.failure->str());
    // The manifest carries the same value, field by field.
    auto f = r.manifest["failure"];
    CHECK(f["kind"] == to_string(c.kind));
    CHECK(f["node"] == "bad");
    CHECK(f["scene"] == "s1");
    CHECK(f["message"] == c.message);
    CHECK(r.manifest["error"] == r.res.error);
  }
  // The Context refusing a use against the declaration is a contract failure too.
  auto w = t.file("wrong.xml", R"(<graph><node id="w" stage="test.wrong_type"/></graph>)");
  auto wr = run(w, t, 2, false, {}, "out_wrong");
  REQUIRE(wr.res.failure);
  CHECK(wr.res.failure->kind == RunError::Kind::Contract);
  CHECK(wr.res.failure->scene.empty());
  CHECK(wr.res.error == "node 'w' (stage test.wrong_type) failed: " + wr.res.failure->message);
  // Options the kernel cannot honour: refused before anything runs, with no node named.
  auto p = plan_file(graph("error"));
  RunOptions opt;
  opt.out_dir = t / "refused";
  opt.use_cache = false;
  opt.shard_count = 2;
  auto refused = run_plan(p.plan, opt);
  REQUIRE(refused.failure);
  CHECK(refused.failure->kind == RunError::Kind::Options);
  CHECK(refused.failure->node.empty());
  CHECK(refused.error == refused.failure->message);
  CHECK_FALSE(fs::exists(t / "refused.failed"));
}

TEST_CASE("a failed run leaves no complete-looking output", "[run]") {
  TempDir t;
  auto f = t.file("fw.xml", R"(<graph>
  <node id="src" stage="test.source"><param name="count" value="3"/></node>
  <node id="w" stage="test.write"><input port="x" from="src.out"/></node>
  <node id="bad" stage="test.fail"><input port="x" from="w.y"/></node>
</graph>)");
  auto r = run(f, t, 2, false);
  CHECK_FALSE(r.res.ok);
  CHECK_FALSE(fs::exists(t / "out"));
  CHECK_FALSE(fs::exists(t / "out.incomplete"));
  REQUIRE(fs::exists(t / "out.failed/manifest.json"));
  CHECK(read_json(t / "out.failed/manifest.json")["status"] == "failed");
  CHECK(read_json(t / "out.failed/manifest.json")["error"].get<std::string>().find("node 'bad'") != std::string::npos);
  // A good run that follows replaces nothing half-made and looks complete.
  auto g = t.file("ok.xml", R"(<graph>
  <node id="src" stage="test.source"><param name="count" value="3"/></node>
  <node id="w" stage="test.write"><input port="x" from="src.out"/></node>
</graph>)");
  auto ok = run(g, t, 2, false);
  REQUIRE(ok.res.ok);
  CHECK(fs::exists(t / "out/values/s2.txt"));
  CHECK(read_json(t / "out/manifest.json")["status"] == "complete");
  for (auto& e : fs::recursive_directory_iterator(t / "out"))
    CHECK(e.path().string().find(".partial") == std::string::npos);
}

TEST_CASE("after a parameter edit only that node and its dependents re-run", "[run][cache]") {
  TempDir t;
  auto f = t.file("chain.xml", kChain);
  auto first = run(f, t);
  REQUIRE(first.res.ok);
  CHECK(first.res.ran.size() == 6);
  auto again = run(f, t);
  REQUIRE(again.res.ok);
  CHECK(again.res.ran.empty());
  CHECK(again.res.reused.size() == 6);
  CHECK(node_of(again.manifest, "sum_b")["metrics"]["_"]["sum"] == Approx(200));

  Overrides ov;
  ov.params.emplace_back("b.factor", "5");
  // --explain says what will happen and why, before anything runs.
  auto p = plan_file(f, ov);
  RunOptions opt;
  opt.cache_dir = t / "cache";
  auto lines = explain_plan(p.plan, opt);
  REQUIRE(lines.size() == 6);
  std::string all = join(lines, "\n");
  INFO(all);
  CHECK(all.find("b (test.scale): run: parameter 'factor' changed (10 -> 5)") != std::string::npos);
  CHECK(all.find("sum_b (test.sum): run: upstream b will run") != std::string::npos);
  CHECK(all.find("a (test.scale): reuse: the cache entries of its 4 scenes") != std::string::npos);

  auto edited = run(f, t, 2, true, ov);
  REQUIRE(edited.res.ok);
  std::sort(edited.res.ran.begin(), edited.res.ran.end());
  CHECK(edited.res.ran == std::vector<std::string>{"b", "sum_b"});
  CHECK(contains(edited.res.reused, "src"));
  CHECK(contains(edited.res.reused, "a"));
  CHECK(contains(edited.res.reused, "c"));
  CHECK(node_of(edited.manifest, "sum_b")["metrics"]["_"]["sum"] == Approx(100));
  // Lazy restore: a hit's values are read only for a node that runs. a feeds b (which
  // runs); src, c and sum_c feed only hits, so nothing of theirs was read.
  CHECK(node_of(edited.manifest, "a")["cache_loaded"] == true);
  for (const char* id : {"src", "c", "sum_c"}) {
    INFO(id);
    CHECK(node_of(edited.manifest, id)["cache_loaded"] == false);
    CHECK(node_of(edited.manifest, id)["outputs"].size() == 1);  // still described
  }
  for (const char* id : {"src", "a", "b", "c", "sum_b", "sum_c"}) CHECK(node_of(again.manifest, id)["cache_loaded"] == false);
}

// StageSpec::not_stored: a stage whose outputs are as big as its inputs and quicker to remake
// than to read back (features.join_geometry) is never stored; it runs again from its cached
// inputs, and the nodes after it are reused as if it had been stored.
TEST_CASE("a stage that is not stored is remade from its cached inputs, and the nodes after it are reused", "[run][cache]") {
  TempDir t;
  auto f = t.file("remade.xml", R"(<graph name="remade" seed="3">
  <node id="src" stage="test.source"><param name="count" value="4"/><param name="base" value="1"/></node>
  <node id="a" stage="test.scale"><param name="factor" value="2"/><input port="x" from="src.out"/></node>
  <node id="r" stage="test.remade"><input port="x" from="a.y"/></node>
  <node id="b" stage="test.scale"><param name="factor" value="10"/><input port="x" from="r.y"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="b.y"/></node>
</graph>)");
  auto first = run(f, t);
  REQUIRE(first.res.ok);
  CHECK(first.res.ran.size() == 5);
  const double want = 60.0 * (1 + 2 + 3 + 4);  // 10 * 3 * 2 * (base + k)
  CHECK(node_of(first.manifest, "sum")["metrics"]["_"]["sum"] == Approx(want));
  std::size_t entries = 0;
  for (auto& e : fs::recursive_directory_iterator(t / "cache/objects"))
    entries += e.path().filename() == "meta.json";
  CHECK(entries == 1 + 4 + 4 + 1);  // src, a's and b's scenes, sum: none of r's

  // --explain: r is remade, b (after it) is reused, as the run then finds.
  auto p = plan_file(f, {});
  RunOptions opt;
  opt.cache_dir = t / "cache";
  auto lines = explain_plan(p.plan, opt);
  std::string all = join(lines, "\n");
  INFO(all);
  CHECK(all.find("r (test.remade): remake: from its inputs, which are reused (stage test.remade is not stored)") != std::string::npos);
  CHECK(all.find("b (test.scale): reuse: the cache entries of its 4 scenes") != std::string::npos);
  CHECK(all.find("sum (test.sum): reuse") != std::string::npos);

  auto again = run(f, t);
  REQUIRE(again.res.ok);
  INFO(again.log);
  // b streams from r, so it is listed as run, each of its scenes restored from the cache.
  std::sort(again.res.ran.begin(), again.res.ran.end());
  CHECK(again.res.ran == std::vector<std::string>{"b", "r"});
  CHECK(again.log.find("b: 4 of 4 scenes from the cache") != std::string::npos);
  for (const char* id : {"src", "a", "sum"}) CHECK(contains(again.res.reused, id));
  CHECK(node_of(again.manifest, "sum")["metrics"]["_"]["sum"] == Approx(want));
  CHECK(node_of(again.manifest, "a")["cache_loaded"] == true);  // r read it
  CHECK(node_of(again.manifest, "src")["cache_loaded"] == false);

  // An edit before it: r runs on the new values, and so does everything after it.
  Overrides ov;
  ov.params.emplace_back("a.factor", "1");
  auto p2 = plan_file(f, ov);
  auto lines2 = join(explain_plan(p2.plan, opt), "\n");
  INFO(lines2);
  CHECK(lines2.find("r (test.remade): run: stage test.remade is remade from its inputs (its outputs are not stored)") != std::string::npos);
  CHECK(lines2.find("b (test.scale): run: upstream r will run") != std::string::npos);
  auto edited = run(f, t, 2, true, ov);
  REQUIRE(edited.res.ok);
  std::sort(edited.res.ran.begin(), edited.res.ran.end());
  CHECK(edited.res.ran == std::vector<std::string>{"a", "b", "r", "sum"});
  CHECK(node_of(edited.manifest, "sum")["metrics"]["_"]["sum"] == Approx(want / 2));

  // Unmapped (one value, not scenes): remade, and the node after it reused; --explain agrees.
  auto g = t.file("remade_one.xml", R"(<graph name="remade_one">
  <node id="c" stage="test.constant"><param name="value" value="2"/></node>
  <node id="r" stage="test.remade"><input port="x" from="c.out"/></node>
  <node id="b" stage="test.scale"><param name="factor" value="10"/><input port="x" from="r.y"/></node>
</graph>)");
  auto one = run(g, t);
  REQUIRE(one.res.ok);
  auto p3 = plan_file(g, {});
  auto lines3 = join(explain_plan(p3.plan, opt), "\n");
  INFO(lines3);
  CHECK(lines3.find("r (test.remade): remake: from its inputs, which are reused") != std::string::npos);
  CHECK(lines3.find("b (test.scale): reuse: cache entry") != std::string::npos);
  auto one_again = run(g, t);
  REQUIRE(one_again.res.ok);
  CHECK(one_again.res.ran == std::vector<std::string>{"r"});
  CHECK(contains(one_again.res.reused, "b"));
  CHECK(node_of(one_again.manifest, "b")["metrics"]["_"]["y"] == Approx(60));
}

// Issue #17: keys by content. A stage that draws no random numbers is keyed by its stage,
// plugin, parameters and inputs only, so renaming a node, re-prefixing an included part or
// another graph seed reuses its entry; a seeded stage (test.random) is keyed by both.
TEST_CASE("cache keys are by content: renamed nodes, other prefixes and seeds reuse unseeded work", "[run][cache]") {
  TempDir t;
  auto f = t.file("chain.xml", kChain);
  auto first = run(f, t);
  REQUIRE(first.res.ok);
  REQUIRE(first.res.ran.size() == 6);
  auto renamed = t.file("renamed.xml", R"(<graph name="renamed" seed="4">
  <node id="scenes" stage="test.source"><param name="count" value="4"/><param name="base" value="1"/></node>
  <node id="twice" stage="test.scale"><param name="factor" value="2"/><input port="x" from="scenes.out"/></node>
  <node id="tenfold" stage="test.scale"><param name="factor" value="10"/><input port="x" from="twice.y"/></node>
  <node id="total" stage="test.sum"><input port="x" from="tenfold.y"/></node>
  <node id="noise" stage="test.random"><input port="x" from="scenes.out"/></node>
</graph>)");
  // --explain probes the cache only: it says "reuse" without copying or marking anything.
  {
    auto p = plan_file(renamed);
    RunOptions opt;
    opt.cache_dir = t / "cache";
    std::string all = join(explain_plan(p.plan, opt), "\n");
    INFO(all);
    CHECK(all.find("tenfold (test.scale): reuse: the cache entries of its 4 scenes") != std::string::npos);
    CHECK(all.find("noise (test.random): run: no earlier run of this node in the cache") != std::string::npos);
  }
  auto second = run(renamed, t, 2, true, {}, "out2");
  REQUIRE(second.res.ok);
  std::sort(second.res.reused.begin(), second.res.reused.end());
  CHECK(second.res.reused == std::vector<std::string>{"scenes", "tenfold", "total", "twice"});
  CHECK(second.res.ran == std::vector<std::string>{"noise"});
  CHECK(node_of(second.manifest, "total")["metrics"]["_"]["sum"] == Approx(200));
  // The seeded stage: the same node and seed reuse; another seed runs again.
  auto third = run(renamed, t, 2, true, {}, "out3");
  CHECK(third.res.ran.empty());
  auto reseeded = plan_file(renamed);
  reseeded.plan.doc.seed = 5;
  RunOptions opt;
  opt.out_dir = t / "out4";
  opt.cache_dir = t / "cache";
  opt.progress = 0;
  std::ostringstream log;
  opt.log = &log;
  auto fourth = run_plan(reseeded.plan, opt);
  REQUIRE(fourth.ok);
  CHECK(fourth.ran == std::vector<std::string>{"noise"});
}

TEST_CASE("a stage that reads ctx.seed() without declaring uses_seed() fails, naming it", "[run][cache]") {
  TempDir t;
  auto f = t.file("seed.xml", R"(<graph><node id="k" stage="test.constant"/>
  <node id="r" stage="test.undeclared_seed"><input port="x" from="k.out"/></node></graph>)");
  auto res = run(f, t, 2, false).res;
  CHECK_FALSE(res.ok);
  CHECK(res.error.find("stage test.undeclared_seed calls ctx.seed() but its spec does not declare .uses_seed()") != std::string::npos);
}

TEST_CASE("a parameter read as the wrong C++ type is an error naming it, not a bad_variant_access", "[run]") {
  TempDir t;
  auto f = t.file("wrong.xml", R"(<graph><node id="w" stage="test.wrong_type"/></graph>)");
  auto res = run(f, t, 2, false).res;
  CHECK_FALSE(res.ok);
  INFO(res.error);
  CHECK(res.error.find("parameter 'factor' (value '2') is read as another C++ type than its declared one") != std::string::npos);
}

TEST_CASE("the cache keeps to its size limit: big entries are not stored, old ones are evicted", "[run][cache]") {
  TempDir t;
  auto f = t.file("chain.xml", kChain);
  // Every entry here is a few hundred bytes: a 1 KiB limit stores none of them (each is
  // more than a quarter of it) and says so.
  auto tiny = run(f, t, 2, true, {}, "out", 1024);
  REQUIRE(tiny.res.ok);
  CHECK(tiny.log.find("not cached") != std::string::npos);
  auto again = run(f, t, 2, true, {}, "out", 1024);
  CHECK(again.res.reused.empty());
  // A roomy limit stores them; then a limit of a few entries evicts the oldest first.
  auto roomy = run(f, t, 2, true, {}, "out", 1ull << 30);
  REQUIRE(roomy.res.ok);
  auto reused = run(f, t, 2, true, {}, "out", 1ull << 30);
  CHECK(reused.res.reused.size() == 6);
  uint64_t total = 0;
  for (auto& e : fs::recursive_directory_iterator(t / "cache/objects"))
    if (e.is_regular_file()) total += e.file_size();
  auto small = run(f, t, 2, true, {}, "out", total / 2);
  REQUIRE(small.res.ok);
  CHECK(small.log.find("evicted") != std::string::npos);
  uint64_t after = 0;
  for (auto& e : fs::recursive_directory_iterator(t / "cache/objects"))
    if (e.is_regular_file()) after += e.file_size();
  CHECK(after <= total / 2);
}

TEST_CASE("the cache keeps to its limit during a run, skipping what the run reuses, with the same results", "[run][cache]") {
  auto bytes_in = [](const fs::path& objects) {
    uint64_t n = 0;
    for (auto& e : fs::recursive_directory_iterator(objects))
      if (e.is_regular_file()) n += e.file_size();
    return n;
  };
  auto sums = [](const nlohmann::json& m) {
    return std::make_pair(node_of(m, "sum_b")["metrics"]["_"]["sum"].get<double>(), node_of(m, "sum_c")["metrics"]["_"]["sum"].get<double>());
  };
  TempDir roomy_dir;
  auto f = roomy_dir.file("chain.xml", kChain);
  auto roomy = run(f, roomy_dir, 2, true, {}, "out", 1ull << 30);
  REQUIRE(roomy.res.ok);
  const uint64_t total = bytes_in(roomy_dir / "cache/objects");
  CHECK(roomy.log.find("during the run") == std::string::npos);  // under the limit: no walk, no eviction
  // A fresh cache whose limit is a third of what the run stores: entries go while it runs
  // (an entry is far below a quarter of the limit, so each is stored first).
  TempDir tight_dir;
  auto tight = run(tight_dir.file("chain.xml", kChain), tight_dir, 2, true, {}, "out", total / 3);
  INFO(tight.log);
  REQUIRE(tight.res.ok);
  CHECK(tight.log.find("during the run: evicted") != std::string::npos);
  CHECK(bytes_in(tight_dir / "cache/objects") <= total / 3);
  CHECK(sums(tight.manifest) == sums(roomy.manifest));
  // Reusing: with b's factor changed, src, a, c and sum_c come from the full cache (leased
  // for the run) while b and sum_b are stored anew past a limit the reused entries alone
  // exceed. Eviction during the run must skip the leased entries, and the results are
  // those of a run without the cache.
  Overrides ov;
  ov.params.emplace_back("b.factor", "5");
  auto reuse = run(f, roomy_dir, 2, true, ov, "reuse", total / 4);
  INFO(reuse.log);
  REQUIRE(reuse.res.ok);
  CHECK(contains(reuse.res.reused, "a"));
  CHECK(reuse.log.find("during the run: evicted") != std::string::npos);
  auto fresh = run(f, roomy_dir, 2, false, ov, "fresh");
  REQUIRE(fresh.res.ok);
  CHECK(sums(reuse.manifest) == sums(fresh.manifest));
  CHECK(sums(reuse.manifest).first == Approx(100));  // 5 * 2 * (1 + 2 + 3 + 4)
}

TEST_CASE("the cache leaves room on its disk: short of it, it evicts what no run holds and stores nothing, with the same results",
          "[run][cache]") {
  auto entries = [](const fs::path& objects) {
    std::size_t n = 0;
    for (auto& shard : fs::directory_iterator(objects))
      for (auto& e : fs::directory_iterator(shard.path())) n += e.is_directory();
    return n;
  };
  auto count = [](const std::string& s, const std::string& x) {
    std::size_t n = 0;
    for (auto at = s.find(x); at != std::string::npos; at = s.find(x, at + 1)) ++n;
    return n;
  };
  TempDir t;
  auto f = t.file("chain.xml", kChain);
  auto full = run(f, t);
  REQUIRE(full.res.ok);
  const std::size_t stored = entries(t / "cache/objects");
  REQUIRE(stored >= 6);
  // A reserve no disk has. With b's factor changed, src, a, c and sum_c are reused; the new
  // b and sum_b find the disk short and are not stored, which the log says once. Nothing
  // is evicted while the run goes (a later node might reuse it).
  Overrides ov;
  ov.params.emplace_back("b.factor", "5");
  auto shortr = run(f, t, 2, true, ov, "short", 0, 0, 0, true, 0, -1, true, 1ull << 62);
  INFO(shortr.log);
  REQUIRE(shortr.res.ok);
  CHECK(contains(shortr.res.reused, "a"));
  CHECK(contains(shortr.res.reused, "sum_c"));
  CHECK(count(shortr.log, "results are not stored until there is room") == 1);
  CHECK(shortr.log.find("evicted") > shortr.log.find("results are not stored"));
  // After the run its leases are gone, and the disk is still short: every entry goes.
  CHECK(shortr.log.find("MiB it leaves free: evicted " + std::to_string(stored) + " least recently used entries, 0 MiB left") !=
        std::string::npos);
  CHECK(entries(t / "cache/objects") == 0);
  auto fresh = run(f, t, 2, false, ov, "fresh");
  REQUIRE(fresh.res.ok);
  for (std::string n : {"sum_b", "sum_c"})
    CHECK(node_of(shortr.manifest, n)["metrics"]["_"]["sum"].get<double>() ==
          node_of(fresh.manifest, n)["metrics"]["_"]["sum"].get<double>());
  CHECK(node_of(shortr.manifest, "sum_b")["metrics"]["_"]["sum"].get<double>() == Approx(100));
}

// Issue #17: a shared cache folder. A run holds a lease (a shared flock) on every entry it
// restored until it ends; eviction, by this process or another, skips leased entries.
TEST_CASE("a cache that cannot be written leaves results unstored, with a warning, and the run succeeds", "[run][cache]") {
  TempDir t;
  auto f = t.file("c.xml", kChain);
  fs::create_directories(t / "cache");
  std::ofstream(t / "cache/tmp") << "not a folder";  // every entry is written under cache/tmp/ first
  auto r = run(f, t, 2, true, {}, "unstored");
  INFO(r.log);
  REQUIRE(r.res.ok);
  CHECK(r.log.find("ctx3d: warning: sum_b: not cached (") != std::string::npos);
  CHECK(r.log.find("ctx3d: warning: a [s2]: not cached (") != std::string::npos);
  auto fresh = run(f, t, 2, false, {}, "fresh");
  REQUIRE(fresh.res.ok);
  CHECK(node_of(r.manifest, "sum_b")["metrics"] == node_of(fresh.manifest, "sum_b")["metrics"]);
  CHECK(node_of(r.manifest, "sum_c")["metrics"] == node_of(fresh.manifest, "sum_c")["metrics"]);
  // Nothing was stored, so a second run computes everything again.
  fs::remove(t / "cache/tmp");
  auto again = run(f, t, 2, true, {}, "again");
  REQUIRE(again.res.ok);
  CHECK(again.res.reused.empty());
}

TEST_CASE("eviction never removes an entry a run holds", "[run][cache]") {
  TempDir t;
  const std::string dir = t / "cache";
  CacheStore roomy(dir, 1ull << 30);
  for (const char* key : {"aa11", "bb22"}) {
    uint64_t bytes = 0;
    auto fill = [](const std::string& tmp) {
      std::ofstream(tmp + "/payload") << "some bytes";
      return nlohmann::json{{"outputs", nlohmann::json::object()}, {"files", nlohmann::json::array()},
                            {"reads", nlohmann::json::array()}};
    };
    REQUIRE(roomy.publish(key, fill, bytes) == CacheStore::Published::Stored);
  }
  CacheStore tight(dir, 1);  // a limit nothing fits under
  {
    auto held = tight.lease("aa11");
    REQUIRE(held);
    CHECK(tight.evict() == 1);
    CHECK(fs::exists(tight.entry_dir("aa11")));
    CHECK_FALSE(fs::exists(tight.entry_dir("bb22")));
  }
  CHECK(tight.evict() == 1);  // released: now it may go
  CHECK_FALSE(fs::exists(tight.entry_dir("aa11")));
  CHECK_FALSE(tight.lease("aa11"));  // nothing left to hold
}

TEST_CASE("a changed input file re-runs its reader and what depends on it", "[run][cache]") {
  TempDir t;
  auto num = t.file("n.txt", "5\n");
  auto f = t.file("rf.xml", R"(<graph>
  <var name="file" value="x"/>
  <node id="r" stage="test.read"><param name="file" value="${file}"/></node>
  <node id="s" stage="test.scale"><input port="x" from="r.out"/></node>
</graph>)");
  Overrides ov;
  ov.vars["file"] = num;
  auto a = run(f, t, 2, true, ov);
  REQUIRE(a.res.ok);
  CHECK(node_of(a.manifest, "s")["metrics"]["_"]["y"] == Approx(10));
  CHECK(a.manifest["input_files"][0]["sha1"] == file_sha1(num));
  auto b = run(f, t, 2, true, ov);
  CHECK(b.res.ran.empty());
  std::ofstream(num) << "7\n";
  auto c = run(f, t, 2, true, ov);
  REQUIRE(c.res.ok);
  CHECK(c.res.ran.size() == 2);
  CHECK(node_of(c.manifest, "s")["metrics"]["_"]["y"] == Approx(14));
}

TEST_CASE("files written by a reused node are restored into the new run folder", "[run][cache]") {
  TempDir t;
  auto f = t.file("w.xml", R"(<graph>
  <node id="src" stage="test.source"><param name="count" value="2"/></node>
  <node id="w" stage="test.write"><input port="x" from="src.out"/></node>
</graph>)");
  REQUIRE(run(f, t, 2, true, {}, "one").res.ok);
  auto two = run(f, t, 2, true, {}, "two");
  REQUIRE(two.res.ok);
  CHECK(two.res.ran.empty());
  CHECK(read_text_file(t / "two/values/s1.txt") == "1\n");
}

TEST_CASE("outputs are identical for --jobs 1 and --jobs 2", "[run]") {
  TempDir t;
  auto f = t.file("rnd.xml", R"(<graph seed="11">
  <node id="src" stage="test.source"><param name="count" value="16"/></node>
  <node id="rnd" stage="test.random"><input port="x" from="src.out"/></node>
  <node id="w" stage="test.write"><input port="x" from="rnd.y"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="w.y"/></node>
</graph>)");
  auto one = run(f, t, 1, false, {}, "one");
  auto two = run(f, t, 2, false, {}, "two");
  REQUIRE(one.res.ok);
  REQUIRE(two.res.ok);
  double s1 = node_of(one.manifest, "sum")["metrics"]["_"]["sum"], s2 = node_of(two.manifest, "sum")["metrics"]["_"]["sum"];
  CHECK(s1 == s2);
  CHECK(s1 != Approx(120));  // the random part is really there
  for (int k = 0; k < 16; ++k) {
    auto name = "values/s" + std::to_string(k) + ".txt";
    CHECK(read_text_file(t / ("one/" + name)) == read_text_file(t / ("two/" + name)));
  }
  // Another graph seed gives other numbers (the same graph with seed 12 instead of 11).
  auto text = read_text_file(f);
  text.replace(text.find("seed=\"11\""), 9, "seed=\"12\"");
  auto g = t.file("rnd12.xml", text);
  auto other = run(g, t, 2, false, {}, "three");
  REQUIRE(other.res.ok);
  double s3 = node_of(other.manifest, "sum")["metrics"]["_"]["sum"];
  CHECK(s3 != s1);
  CHECK(read_text_file(t / "three/values/s0.txt") != read_text_file(t / "one/values/s0.txt"));
}

TEST_CASE("a sweep shares upstream nodes, runs its variants and writes one table with the best", "[run][sweep]") {
  TempDir t;
  auto f = t.file("sweep.xml", R"(<graph seed="2">
  <node id="src" stage="test.source"><param name="count" value="3"/></node>
  <node id="a" stage="test.scale"><input port="x" from="src.out"/></node>
  <node id="sum" stage="test.sum"><input port="x" from="a.y"/></node>
  <sweep objective="sum.sum" goal="max">
    <axis param="a.factor" values="1,2,3"/>
    <axis param="a.mode" values="plain,negate"/>
  </sweep>
</graph>)");
  auto p = plan_file(f);
  INFO(p.all());
  REQUIRE(p.ok);
  auto variants = expand_sweep(p.plan);
  REQUIRE(variants.size() == 6);
  CHECK(p.plan.nodes.size() == 1 + 6 * 2);  // src once; a and sum per variant
  CHECK(p.plan.index_of("src") != std::string::npos);
  CHECK(p.plan.index_of("a@v6") != std::string::npos);
  RunOptions opt;
  opt.out_dir = t / "out";
  opt.cache_dir = t / "cache";
  opt.variants = variants;
  std::ostringstream log;
  opt.log = &log;
  auto res = run_plan(p.plan, opt);
  INFO(res.error << log.str());
  REQUIRE(res.ok);
  CHECK(std::count(res.ran.begin(), res.ran.end(), "src") == 1);
  auto csv = read_text_file(t / "out/sweep.csv");
  INFO(csv);
  auto lines = split(trim(csv), '\n');
  REQUIRE(lines.size() == 7);
  CHECK(lines[0] == "variant,a.factor,a.mode,sum.sum,best");
  // src emits 0, 1, 2: the sum is 3 * factor, negated by mode=negate.
  CHECK(lines[1] == "v1,1,plain,3,");
  CHECK(lines[2] == "v2,1,negate,-3,");
  CHECK(lines[5] == "v5,3,plain,9,best");
  auto m = read_json(t / "out/manifest.json");
  CHECK(m["sweep"]["variants"].size() == 6);
  CHECK(m["sweep"]["variants"][4]["settings"]["a.factor"] == "3");
  // The run report compares the variants: the sweep table first, the best row marked.
  auto html = read_text_file(write_report(t / "out"));
  auto sweep = html.find("<h2>Sweep</h2>");
  REQUIRE(sweep != std::string::npos);
  CHECK(sweep < html.find("<h2>Metrics</h2>"));
  auto best = html.find("<tr class=\"best\"><td>v5</td><td>3</td><td>plain</td><td>9</td>");
  CHECK(best != std::string::npos);
  CHECK(html.find("<tr class=\"best\">", best + 1) == std::string::npos);  // only one
}

TEST_CASE("sweep variants write their files into their own folders", "[run][sweep]") {
  TempDir t;
  auto f = t.file("sweep_files.xml", R"(<graph seed="2">
  <node id="n" stage="example.numbers"><param name="count" value="3"/></node>
  <node id="a" stage="example.scale"><input port="x" from="n.numbers"/></node>
  <node id="sum" stage="example.sum"><input port="x" from="a.y"/></node>
  <sweep objective="sum.sum" goal="max"><axis param="a.factor" values="1,2"/></sweep>
</graph>)");
  auto p = plan_file(f, {}, full_registry());
  INFO(p.all());
  REQUIRE(p.ok);
  RunOptions opt;
  opt.out_dir = t / "out";
  opt.use_cache = false;
  opt.progress = 0;
  std::ostringstream log;
  opt.log = &log;
  opt.variants = expand_sweep(p.plan);
  auto res = run_plan(p.plan, opt);
  INFO(res.error << log.str());
  REQUIRE(res.ok);
  // 1 + 2 + 3 = 6, times the factor.
  CHECK(trim(read_text_file(t / "out/v1/sum.txt")) == "6");
  CHECK(trim(read_text_file(t / "out/v2/sum.txt")) == "12");
  CHECK_FALSE(fs::exists(t / "out/sum.txt"));
}

// ---- selection on validation, test once ------------------------------------------------
namespace {
// A "training pool" 0, 1, 2; fit scales it (swept); train sums it into one "model" value
// m = +-3 * factor; val scores m against 6.5 (the validation objective); after the choice,
// test scores the selected m against 9 (a test set that would have chosen another variant)
// and test_scale adds it to two test scenes.
const char* kSelect = R"(<graph name="select" seed="5">
  <node id="src" stage="test.source"><param name="count" value="3"/></node>
  <node id="fit" stage="test.scale"><input port="x" from="src.out"/></node>
  <node id="train" stage="test.sum"><input port="x" from="fit.y"/></node>
  <node id="val" stage="test.closeness"><param name="target" value="6.5"/><input port="x" from="train.sum"/></node>
  <node id="test_src" stage="test.source"><param name="count" value="2"/><param name="base" value="10"/></node>
  <node id="test" stage="test.closeness"><param name="target" value="9"/><input port="x" from="sweep.model"/></node>
  <node id="test_scale" stage="test.scale"><param name="factor" value="1"/>
    <input port="x" from="test_src.out"/><input port="b" from="sweep.model"/></node>
  <sweep objective="val.closeness" goal="GOAL">
    <axis param="fit.factor" values="1,2,3"/>
    <axis param="fit.mode" values="plain,negate"/>
    <select name="model" from="train.sum"/>
  </sweep>
</graph>)";

std::string select_graph(const std::string& goal) {
  std::string g = kSelect;
  g.replace(g.find("GOAL"), 4, goal);
  return g;
}

struct SweepRan {
  RunResult res;
  nlohmann::json manifest;
  std::string log, csv;
  std::vector<Variant> variants;
  std::size_t nodes = 0;
};

SweepRan run_sweep(const std::string& graph, const TempDir& t, int jobs, const std::string& out, bool cache = false,
                   int shard = 0, int shards = 0, bool by_variant = false) {
  auto p = plan_file(graph);
  INFO(p.all());
  REQUIRE(p.ok);
  SweepRan r;
  r.variants = expand_sweep(p.plan);
  r.nodes = p.plan.nodes.size();
  RunOptions opt;
  opt.out_dir = t / out;
  opt.jobs = jobs;
  opt.cache_dir = t / "cache";
  opt.use_cache = cache;
  opt.variants = r.variants;
  opt.shard_index = shard;
  opt.shard_count = shards;
  opt.shard_by_variant = by_variant;
  opt.progress = 0;
  opt.keep_outputs = true;
  std::ostringstream log;
  opt.log = &log;
  r.res = run_plan(p.plan, opt);
  r.log = log.str();
  if (fs::exists(r.res.out_dir + "/manifest.json")) r.manifest = read_json(r.res.out_dir + "/manifest.json");
  if (fs::exists(r.res.out_dir + "/sweep.csv")) r.csv = read_text_file(r.res.out_dir + "/sweep.csv");
  return r;
}

std::size_t nodes_named(const nlohmann::json& manifest, const std::string& base) {
  std::size_t n = 0;
  for (auto& node : manifest["nodes"]) {
    auto id = node["id"].get<std::string>();
    n += id.substr(0, id.find('@')) == base;
  }
  return n;
}
}  // namespace

TEST_CASE("a sweep selects its variant on the validation objective, the test side runs once on it", "[run][sweep]") {
  TempDir t;
  auto r = run_sweep(t.file("select.xml", select_graph("max")), t, 2, "out");
  INFO(r.res.error << "\n" << r.log);
  REQUIRE(r.res.ok);
  // m per variant: v1 3, v2 -3, v3 6, v4 -6, v5 9, v6 -9; closeness to 6.5: -3.5 -9.5 -0.5
  // -12.5 -2.5 -15.5.
  REQUIRE(r.variants.size() == 6);
  // Shared: src, test_src, the selection and the test side; per variant: fit, train, val.
  CHECK(r.nodes == 5 + 6 * 3);
  auto lines = split(trim(r.csv), '\n');
  INFO(r.csv);
  REQUIRE(lines.size() == 7);
  CHECK(lines[0] == "variant,fit.factor,fit.mode,val.closeness,train.sum,best");  // the objective first
  CHECK(lines[3] == "v3,2,plain,-0.5,6,best");
  CHECK(std::count(r.csv.begin(), r.csv.end(), 'b') == 2);  // the header's and one row's "best"
  CHECK(r.csv.find("test.") == std::string::npos);           // no test number in the table that chose
  auto& sw = r.manifest["sweep"];
  CHECK(sw["objective"] == "val.closeness");
  CHECK(sw["goal"] == "max");
  CHECK(sw["best"] == "v3");
  CHECK(sw["selected"]["variant"] == "v3");
  CHECK(sw["selected"]["objective"].get<double>() == -0.5);
  CHECK(sw["selected"]["settings"]["fit.factor"] == "2");
  CHECK(sw["selected"]["outputs"]["model"] == "train@v3.sum");
  CHECK(sw["variants"][4]["objective"].get<double>() == -2.5);
  auto sel = node_of(r.manifest, "sweep");
  CHECK(sel["stage"] == "sweep.select");
  CHECK(sel["metrics"]["_"]["variant"].get<double>() == 3);
  CHECK(sel["info"]["_"]["variant"] == "v3");
  CHECK(sel["info"]["_"]["model.from"] == "train@v3.sum");
  CHECK(sel["info"]["_"]["fit.mode"] == "plain");
  CHECK(sel["inputs"]["objective"].size() == 6);
  // The test side ran once, on the selected model (6), though its own target (9) would
  // have picked v5.
  CHECK(nodes_named(r.manifest, "test") == 1);
  CHECK(nodes_named(r.manifest, "test_scale") == 1);
  CHECK(std::count(r.res.ran.begin(), r.res.ran.end(), "test") == 1);
  CHECK(node_of(r.manifest, "test")["metrics"]["_"]["closeness"].get<double>() == -3);
  auto ts = node_of(r.manifest, "test_scale");
  CHECK(ts["items"] == 2);
  CHECK(ts["metrics"]["s0"]["y"].get<double>() == 16);
  CHECK(ts["metrics"]["s1"]["y"].get<double>() == 17);
  REQUIRE(r.res.outputs.count("sweep"));
  CHECK(data_cast<Scalar>(r.res.outputs["sweep"]["model"].at(0).second)->value == 6);
  CHECK(r.log.find("ctx3d: sweep: selected v3 of 6 (val.closeness = -0.5, max)") != std::string::npos);
}

TEST_CASE("goal=min selects the least objective", "[run][sweep]") {
  TempDir t;
  auto r = run_sweep(t.file("select.xml", select_graph("min")), t, 2, "out");
  INFO(r.res.error << "\n" << r.log);
  REQUIRE(r.res.ok);
  CHECK(r.manifest["sweep"]["selected"]["variant"] == "v6");
  CHECK(node_of(r.manifest, "test")["metrics"]["_"]["closeness"].get<double>() == -18);  // |-9 - 9|
  CHECK(split(trim(r.csv), '\n')[6] == "v6,3,negate,-15.5,-9,best");
}

TEST_CASE("a selecting sweep gives the same results for --jobs 1 and 2, and is reused from the cache", "[run][sweep]") {
  TempDir t;
  auto f = t.file("select.xml", select_graph("max"));
  auto one = run_sweep(f, t, 1, "one", true);
  auto two = run_sweep(f, t, 2, "two");
  REQUIRE(one.res.ok);
  REQUIRE(two.res.ok);
  CHECK(one.csv == two.csv);
  CHECK(one.manifest["sweep"] == two.manifest["sweep"]);
  for (auto id : {"sweep", "test", "test_scale"})
    CHECK(node_of(one.manifest, id)["metrics"] == node_of(two.manifest, id)["metrics"]);
  // Again with the cache: every variant is reused, the same one is chosen, and what comes
  // after the selection is reused because it was given the same model.
  auto again = run_sweep(f, t, 2, "again", true);
  INFO(again.log);
  REQUIRE(again.res.ok);
  CHECK(again.res.ran == std::vector<std::string>{"sweep"});
  CHECK(contains(again.res.reused, "test"));
  CHECK(again.csv == one.csv);
  auto p = plan_file(f);
  expand_sweep(p.plan);
  RunOptions opt;
  opt.cache_dir = t / "cache";
  auto all = join(explain_plan(p.plan, opt), "\n");
  INFO(all);
  CHECK(all.find("sweep (sweep.select): select: v3 by val.closeness (every variant reused)") != std::string::npos);
  CHECK(all.find("test (test.closeness): reuse: cache entry") != std::string::npos);
}

TEST_CASE("a misspelt objective metric stops a selecting sweep with the sweep's line and a suggestion", "[run][sweep]") {
  TempDir t;
  auto g = select_graph("max");
  g.replace(g.find("val.closeness"), 13, "val.closenes");
  auto f = t.file("select.xml", g);
  auto r = run_sweep(f, t, 2, "out");
  CHECK_FALSE(r.res.ok);
  INFO(r.res.error);
  CHECK(r.res.error.find(f + ":10: sweep objective 'val.closenes': node 'val@v") == 0);
  CHECK(r.res.error.find("reported no metric 'closenes' (did you mean 'closeness'?)") != std::string::npos);
  REQUIRE(r.res.failure);
  CHECK(r.res.failure->kind == RunError::Kind::Sweep);
  CHECK(node_of(r.manifest, "test")["status"] == "not run");
}

TEST_CASE("report: a clear error for a folder that is not a finished run", "[run][report]") {
  TempDir t;
  fs::create_directories(t / "empty");
  CHECK_THROWS_WITH(write_report(t / "empty"), Catch::Contains("no manifest.json"));
  t.file("bad/manifest.json", "{ not json");
  CHECK_THROWS_WITH(write_report(t / "bad"), Catch::Contains("not valid JSON"));
}

// ---- item-by-item caching and --shard ---------------------------------------------------
namespace {
const char* kShardGraph = R"(<graph name="shards" seed="3">
  <node id="src" stage="test.source"><param name="count" value="${n}"/><param name="base" value="1"/></node>
  <var name="n" value="8"/>
  <node id="a" stage="test.scale"><param name="factor" value="2"/><input port="x" from="src.out"/></node>
  <node id="b" stage="test.scale"><param name="factor" value="10"/><input port="x" from="a.y"/></node>
  <node id="w" stage="test.write"><input port="x" from="b.y"/></node>
  <node id="sum_b" stage="test.sum"><input port="x" from="w.y"/></node>
  <node id="twice" stage="test.scale"><param name="factor" value="2"/><input port="x" from="sum_b.sum"/></node>
  <node id="slow" stage="test.slow"><param name="ms" value="100"/><input port="x" from="b.y"/></node>
  <node id="late" stage="test.scale"><input port="x" from="slow.y"/><input port="b" from="sum_b.sum"/></node>
</graph>)";

Ran run_shard(const std::string& graph, const TempDir& t, int index, int count, const std::string& out,
              const Overrides& ov = {}) {
  return run(graph, t, 2, true, ov, out, 0, index, count);
}
}  // namespace

TEST_CASE("a mapped node is cached scene by scene: more scenes compute only the new ones", "[run][cache]") {
  TempDir t;
  auto f = t.file("s.xml", kShardGraph);
  Overrides four;
  four.vars["n"] = "4";
  REQUIRE(run(f, t, 2, true, four, "four").res.ok);
  auto six = run(f, t, 2, true, {}, "eight");
  INFO(six.log);
  REQUIRE(six.res.ok);
  CHECK(six.log.find("a: 4 of 8 scenes from the cache") != std::string::npos);
  CHECK(node_of(six.manifest, "a")["items_reused"] == 4);
  CHECK(node_of(six.manifest, "a")["item_origin"]["s5"] == "this run");
  CHECK(node_of(six.manifest, "a")["item_origin"]["s0"].contains("host"));
  // The same numbers as a run that computes everything, and every scene's file is there.
  auto fresh = run(f, t, 2, false, {}, "fresh");
  REQUIRE(fresh.res.ok);
  CHECK(node_of(six.manifest, "sum_b")["metrics"] == node_of(fresh.manifest, "sum_b")["metrics"]);
  for (int i = 0; i < 8; ++i) CHECK(fs::exists(t / ("eight/values/s" + std::to_string(i) + ".txt")));
  // Run again: every mapped node is reused whole, nothing is loaded.
  auto again = run(f, t, 2, true, {}, "again");
  REQUIRE(again.res.ok);
  CHECK(again.res.ran.empty());
  CHECK(node_of(again.manifest, "b")["cache_loaded"] == false);
}

TEST_CASE("a reused node read scene by scene is read from the cache scene by scene, gathered it is read whole", "[run][cache]") {
  TempDir t;
  // `a` is reused in the second run, where `b` (per scene) runs again with a new factor.
  auto g = [&](const std::string& name, bool gather_a) {
    return t.file(name, std::string(R"(<graph name="lazy" seed="3">
  <var name="f" value="10"/>
  <node id="src" stage="test.source"><param name="count" value="6"/><param name="base" value="1"/></node>
  <node id="a" stage="test.scale"><param name="factor" value="2"/><input port="x" from="src.out"/></node>
  <node id="b" stage="test.scale"><param name="factor" value="${f}"/><input port="x" from="a.y"/></node>
  <node id="sum_b" stage="test.sum"><input port="x" from="b.y"/></node>
  <node id="c" stage="test.scale"><param name="factor" value="${f}"/><param name="mode" value="negate"/><input port="x" from="a.y"/></node>
  <node id="sum_c" stage="test.sum"><input port="x" from="c.y"/></node>)") +
                               (gather_a ? R"(<node id="sum_a" stage="test.sum"><input port="x" from="a.y"/></node>)" : "") +
                               "</graph>");
  };
  auto f = g("lazy.xml", false);
  REQUIRE(run(f, t, 2, true, {}, "first").res.ok);
  Overrides three;
  three.vars["f"] = "3";
  auto second = run(f, t, 2, true, three, "second");
  INFO(second.log);
  REQUIRE(second.res.ok);
  CHECK(contains(second.res.reused, "a"));
  CHECK(contains(second.res.ran, "b"));
  // Two per-scene readers (b, c): each scene is read once by each, when its task runs, and
  // dropped once both have run it; not 6 scenes read by each of 12 tasks.
  CHECK(node_of(second.manifest, "a")["cache_items_read_when_needed"] == 12);
  CHECK(node_of(second.manifest, "a")["items_dropped_early"] == 6);
  CHECK(node_of(second.manifest, "a")["items_held_peak"] == 0);  // recipes only; each scene lives in a reader's task
  CHECK(node_of(second.manifest, "a")["cache_loaded"] == true);
  auto fresh = run(f, t, 2, false, three, "fresh");
  REQUIRE(fresh.res.ok);
  CHECK(node_of(second.manifest, "sum_b")["metrics"] == node_of(fresh.manifest, "sum_b")["metrics"]);
  CHECK(node_of(second.manifest, "b")["metrics"] == node_of(fresh.manifest, "b")["metrics"]);
  CHECK(node_of(second.manifest, "sum_c")["metrics"] == node_of(fresh.manifest, "sum_c")["metrics"]);
  // A gathering reader of `a` takes every scene at once: read whole, once, as before.
  auto both = g("both.xml", true);
  Overrides five;
  five.vars["f"] = "5";
  auto gathered = run(both, t, 2, true, five, "gathered");
  REQUIRE(gathered.res.ok);
  CHECK(contains(gathered.res.reused, "a"));
  CHECK_FALSE(node_of(gathered.manifest, "a").contains("cache_items_read_when_needed"));
  CHECK(node_of(gathered.manifest, "a")["cache_loaded"] == true);
  auto fresh5 = run(both, t, 2, false, five, "fresh5");
  REQUIRE(fresh5.res.ok);
  CHECK(node_of(gathered.manifest, "sum_b")["metrics"] == node_of(fresh5.manifest, "sum_b")["metrics"]);
  CHECK(node_of(gathered.manifest, "sum_a")["metrics"] == node_of(fresh5.manifest, "sum_a")["metrics"]);
}

TEST_CASE("shards (--shard I/N) fill a shared cache, the gather run reuses every scene and gives the same numbers",
          "[run][cache][shard]") {
  TempDir t;
  auto f = t.file("s.xml", kShardGraph);
  const int n = 3;
  std::map<std::string, std::string> shard_of_scene;
  for (int i = 0; i < n; ++i) {
    auto s = run_shard(f, t, i, n, "shard" + std::to_string(i));
    INFO(s.log);
    REQUIRE(s.res.ok);
    // What needs every scene is left to the gather run, and says so; also a per-scene node
    // whose other input (slow) finishes after the left one (sum_b).
    CHECK(s.res.deferred == std::vector<std::string>{"sum_b", "late", "twice"});  // plan order
    CHECK(s.manifest["shard"] == std::to_string(i) + "/" + std::to_string(n));
    CHECK(node_of(s.manifest, "sum_b")["status"] == "deferred");
    const auto origin = node_of(s.manifest, "b")["item_origin"];
    for (auto& [scene, o] : origin.items()) {
      CHECK(o == "this run");
      CHECK(!shard_of_scene.count(scene));  // each scene in one shard only
      shard_of_scene[scene] = std::to_string(i) + "/" + std::to_string(n);
    }
  }
  CHECK(shard_of_scene.size() == 8);
  {  // --explain --shard says what a shard leaves to the gather
    auto p = plan_file(f);
    RunOptions opt;
    opt.cache_dir = t / "cache";
    opt.shard_count = n;
    auto all = join(explain_plan(p.plan, opt), "\n");
    INFO(all);
    CHECK(all.find("sum_b (test.sum): deferred: it needs other shards' scenes") != std::string::npos);
    CHECK(all.find("late (test.scale): deferred") != std::string::npos);
    CHECK(all.find("b (test.scale): reuse") != std::string::npos);
  }
  // The source made only each shard's own scenes (Context::wanted): 8 in all.
  std::size_t emitted = 0;
  for (int i = 0; i < n; ++i)
    emitted += node_of(read_json(t / ("shard" + std::to_string(i) + "/manifest.json")), "src")["outputs"]["out"].size();
  CHECK(emitted == 8);
  auto gather = run(f, t, 2, true, {}, "gather");
  INFO(gather.log);
  REQUIRE(gather.res.ok);
  std::sort(gather.res.ran.begin(), gather.res.ran.end());
  // Only what needs every scene runs; the source is put together from the shards' shares,
  // in its own order.
  CHECK(gather.res.ran == std::vector<std::string>{"late", "sum_b", "twice"});
  CHECK(node_of(gather.manifest, "src")["cache_shares"] == n);
  const auto whole = run(f, t, 2, false, {}, "whole");
  CHECK(node_of(gather.manifest, "src")["outputs"] == node_of(whole.manifest, "src")["outputs"]);
  CHECK(node_of(gather.manifest, "src")["metrics"] == node_of(whole.manifest, "src")["metrics"]);  // counts summed
  // The gather's manifest names the shard that computed each scene.
  for (auto id : {"a", "b", "w"}) {
    const auto node = node_of(gather.manifest, id);
    CHECK(node["status"] == "reused");
    CHECK(node["items_reused"] == 8);
    for (auto& [scene, o] : node["item_origin"].items()) CHECK(o["shard"] == shard_of_scene[scene]);
  }
  for (int i = 0; i < 8; ++i) CHECK(fs::exists(t / ("gather/values/s" + std::to_string(i) + ".txt")));
  auto local = run(f, t, 2, false, {}, "local");
  REQUIRE(local.res.ok);
  for (auto id : {"sum_b", "twice"}) CHECK(node_of(gather.manifest, id)["metrics"] == node_of(local.manifest, id)["metrics"]);
  CHECK(node_of(gather.manifest, "late")["outputs"] == node_of(local.manifest, "late")["outputs"]);
}

TEST_CASE("shards by variant (--shard-by variant) share a sweep's variants out, and the gather reuses them all and chooses as one run does",
          "[run][sweep][shard]") {
  TempDir t;
  auto f = t.file("select.xml", select_graph("max"));
  auto sorted = [](std::vector<std::string> v) {
    std::sort(v.begin(), v.end());
    return v;
  };
  std::map<std::string, std::string> shard_of_node;
  for (int i = 0; i < 2; ++i) {
    auto s = run_sweep(f, t, 2, "variants" + std::to_string(i), true, i, 2, true);
    INFO(s.res.error << "\n" << s.log);
    REQUIRE(s.res.ok);
    // Shard i computes variants i+1, i+3, i+5 whole; the others, the choice and the test
    // side are left to the gather.
    std::vector<std::string> mine, left{"sweep", "test", "test_scale"};
    for (int v = 1; v <= 6; ++v)
      for (auto base : {"fit", "train", "val"})
        ((v - 1) % 2 == i ? mine : left).push_back(std::string(base) + "@v" + std::to_string(v));
    CHECK(sorted(s.res.deferred) == sorted(left));
    for (auto& id : mine) {
      CHECK(contains(s.res.ran, id));
      shard_of_node[id] = std::to_string(i) + "/2 by variant";
    }
    CHECK(s.manifest["shard"] == std::to_string(i) + "/2 by variant");
    CHECK(!s.csv.size());  // no table from a shard: it has not seen every variant
    CHECK(s.log.find(i == 0 ? "variants v1, v3, v5 are in the cache" : "variants v2, v4, v6 are in the cache") !=
          std::string::npos);
    // Shared nodes are computed by the first shard and reused by the second.
    CHECK(contains(i == 0 ? s.res.ran : s.res.reused, "src"));
  }
  {  // --explain --shard-by variant says which nodes are another shard's
    auto p = plan_file(f);
    RunOptions opt;
    opt.cache_dir = t / "cache";
    opt.variants = expand_sweep(p.plan);
    opt.shard_count = 2;
    opt.shard_by_variant = true;
    auto all = join(explain_plan(p.plan, opt), "\n");
    INFO(all);
    CHECK(all.find("train@v2 (test.sum): deferred: another shard's variant") != std::string::npos);
    CHECK(all.find("train@v1 (test.sum): reuse") != std::string::npos);
    CHECK(all.find("sweep (sweep.select): deferred") != std::string::npos);
  }
  auto gather = run_sweep(f, t, 2, "gather", true);
  INFO(gather.res.error << "\n" << gather.log);
  REQUIRE(gather.res.ok);
  CHECK(sorted(gather.res.ran) == std::vector<std::string>{"sweep", "test", "test_scale"});
  auto whole = run_sweep(f, t, 2, "whole");  // no cache: everything computed here
  REQUIRE(whole.res.ok);
  CHECK(gather.csv == whole.csv);
  CHECK(gather.manifest["sweep"] == whole.manifest["sweep"]);
  for (auto id : {"test", "test_scale"}) CHECK(node_of(gather.manifest, id)["metrics"] == node_of(whole.manifest, id)["metrics"]);
  // The gather names the shard that computed each variant's nodes, whole or scene by scene.
  for (auto& [id, shard] : shard_of_node) {
    auto node = node_of(gather.manifest, id);
    CHECK(node["status"] == "reused");
    if (node.contains("item_origin")) {
      for (auto& [scene, o] : node["item_origin"].items()) CHECK(o["shard"] == shard);
    } else {
      CHECK(node["computed_by"]["shard"] == shard);
    }
  }
  // A graph without a sweep has no variants to share out.
  auto plain = plan_file(t.file("plain.xml", kShardGraph));
  RunOptions opt;
  opt.out_dir = t / "plain";
  opt.cache_dir = t / "cache";
  opt.shard_count = 2;
  opt.shard_by_variant = true;
  auto r = run_plan(plain.plan, opt);
  CHECK(!r.ok);
  CHECK(r.error.find("--shard-by variant: the graph") != std::string::npos);
  CHECK(r.error.find("has no <sweep> with two or more variants") != std::string::npos);
}

// A shared per-scene chain read scene by scene by every variant: a variant shard must not
// hold the chain back for the other shards' variants, which never read it.
const char* kVariantChain = R"(<graph name="variant_chain" seed="4">
  <node id="src" stage="test.source"><param name="count" value="12"/></node>
  <node id="a" stage="test.scale"><param name="factor" value="2"/><input port="x" from="src.out"/></node>
  <node id="fit" stage="test.scale"><input port="x" from="a.y"/></node>
  <node id="train" stage="test.sum"><input port="x" from="fit.y"/></node>
  <node id="val" stage="test.closeness"><param name="target" value="200"/><input port="x" from="train.sum"/></node>
  <sweep objective="val.closeness"><axis param="fit.factor" values="1,2,3,4"/></sweep>
</graph>)";

TEST_CASE("a variant shard streams the shared chain without waiting for the other shards' variants", "[run][sweep][shard]") {
  TempDir t;
  auto p = plan_file(t.file("vc.xml", kVariantChain));
  REQUIRE(p.ok);
  RunOptions opt;
  opt.variants = expand_sweep(p.plan);
  opt.out_dir = t / "v0";
  opt.cache_dir = t / "cache";
  opt.jobs = 2;
  opt.window = 1;
  opt.progress = 0;
  opt.shard_count = 2;
  opt.shard_by_variant = true;
  std::ostringstream log;
  opt.log = &log;
  auto r = run_plan(p.plan, opt);
  INFO(r.error << "\n" << log.str());
  REQUIRE(r.ok);
  auto m = read_json(t / "v0/manifest.json");
  CHECK(!m.contains("window_released"));  // nothing waited for a reader that never comes
  CHECK(!m["sweep"].contains("best"));     // two of four variants seen: no best named
  CHECK(node_of(m, "fit@v1")["status"] == "ran");
  CHECK(node_of(m, "fit@v2")["status"] == "deferred");
  // a's scenes were dropped as its readers here took them, not held for fit@v2 and fit@v4.
  CHECK(node_of(m, "a")["items_held_peak"].get<int>() < 12);
}

TEST_CASE("a --shard index out of range, or a --shard run without the cache, is refused", "[run][shard]") {
  TempDir t;
  auto f = t.file("s.xml", kShardGraph);
  auto bad = run_shard(f, t, 3, 3, "bad");
  CHECK(!bad.res.ok);
  CHECK(bad.res.error.find("the shard index runs from 0 to 2") != std::string::npos);
  auto p = plan_file(f);
  RunOptions opt;
  opt.out_dir = t / "nocache";
  opt.use_cache = false;
  opt.shard_count = 2;
  auto r = run_plan(p.plan, opt);
  CHECK(!r.ok);
  CHECK(r.error.find("--shard needs the cache") != std::string::npos);
}

TEST_CASE("a reader re-run on a changed file gives its users the new value, though its old entry is still stored",
          "[run][cache]") {
  TempDir t;
  auto num = t.file("n.txt", "1\n");
  auto f = t.file("r.xml", R"(<graph>
  <node id="src" stage="test.source"><param name="count" value="3"/></node>
  <node id="n" stage="test.read"><param name="file" value=")" + num + R"("/></node>
  <node id="a" stage="test.scale"><input port="x" from="src.out"/><input port="b" from="n.out"/></node>
  <node id="total" stage="test.sum"><input port="x" from="a.y"/></node>
</graph>)");
  auto one = run(f, t, 2, true, {}, "one");
  REQUIRE(one.res.ok);
  CHECK(node_of(one.manifest, "total")["metrics"]["_"]["sum"] == Approx(2 * (0 + 1 + 2) + 3 * 1));
  t.file("n.txt", "5\n");  // the same key (no parameter changed); the entry's read file did
  auto two = run(f, t, 2, true, {}, "two");
  INFO(two.log);
  REQUIRE(two.res.ok);
  CHECK(contains(two.res.ran, "n"));
  CHECK(contains(two.res.ran, "a"));  // not its scenes from the first run
  CHECK(node_of(two.manifest, "total")["metrics"]["_"]["sum"] == Approx(2 * (0 + 1 + 2) + 3 * 5));
  // The stale entry was replaced: a third run reuses everything.
  auto three = run(f, t, 2, true, {}, "three");
  REQUIRE(three.res.ok);
  CHECK(three.res.ran.empty());
}
