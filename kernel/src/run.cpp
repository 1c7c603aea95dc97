// Running a plan.
//
// Every node becomes a "prepare" task on the pool: it looks the node up in the cache and
// either restores its outputs or splits it into one task per scene (the map). The task
// that finishes a node's last item assembles its outputs, stores them in the cache and
// tells the scheduler, which releases the node's dependents. Outputs are assembled in
// upstream order, and seeds derive from (graph seed, node, scene), so results do not
// depend on --jobs. The first failure cancels what has not started and is reported
// with the node, the stage and the scene.
#include "ctx3d/kernel/run.hpp"

#include <pthread.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "ctx3d/kernel/util.hpp"
#include "cache.hpp"
#include "exec.hpp"
#include "node_run.hpp"
#include "recorder.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace ctx3d {

std::string RunError::str() const {
  if (node.empty()) return message;
  return "node '" + node + "' (stage " + stage + ")" + (scene.empty() ? " failed" : " failed on scene '" + scene + "'") + ": " +
         message;
}

const char* to_string(RunError::Kind k) {
  switch (k) {
    case RunError::Kind::Options: return "options";
    case RunError::Kind::Plan: return "plan";
    case RunError::Kind::Stage: return "stage";
    case RunError::Kind::Crash: return "crash";
    case RunError::Kind::Contract: return "contract";
    case RunError::Kind::Cache: return "cache";
    case RunError::Kind::Sweep: return "sweep";
    case RunError::Kind::Output: return "output";
    case RunError::Kind::Kernel: return "kernel";
  }
  return "?";
}

std::string default_cache_dir() {
  if (const char* c = std::getenv("CTX3D_CACHE")) return c;
  if (const char* x = std::getenv("XDG_CACHE_HOME")) return std::string(x) + "/ctx3d";
  if (const char* h = std::getenv("HOME")) return std::string(h) + "/.cache/ctx3d";
  return ".ctx3d-cache";
}

uint64_t default_cache_max_bytes() {
  if (const char* g = std::getenv("CTX3D_CACHE_MAX_GB")) {
    try {
      double v = std::stod(g);
      if (v > 0) return static_cast<uint64_t>(v * (1ull << 30));
    } catch (...) {
    }
  }
  return 20ull << 30;
}

uint64_t default_cache_min_free_bytes() {
  if (const char* g = std::getenv("CTX3D_CACHE_MIN_FREE_GB")) {
    try {
      double v = std::stod(g);
      if (v >= 0) return static_cast<uint64_t>(std::min(v, 1e9) * (1ull << 30));  // 1e9 GiB: no disk has it
    } catch (...) {
    }
  }
  return 5ull << 30;
}

int default_jobs() {
  unsigned n = std::thread::hardware_concurrency();
  return n ? static_cast<int>(n) : 1;
}

namespace {

using namespace ctx3d::detail;

// ---- the stage's view ----------------------------------------------------------------------
struct Runner;

// Whether a value is held here, not only a way to read it from disk (a spilled or
// cached scene, a scene stored as its chunks): the manifest's items_held counts.
bool in_memory(const DataPtr& d) {
  auto l = Later::of(d);
  return !(l && l->stored) && !StoredChunks::of(d);
}

// A value saved in a file of the kernel's (a cache entry's part, a spill file), read back.
// A missing or unreadable file is a Failure of `kind`, named by `who`; `hint` says what to do.
DataPtr read_value_file(const std::string& path, const std::string& type, const std::string& who, RunError::Kind kind,
                        const std::string& hint = "") {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Failure(kind, who + " lost its file " + path + hint);
  try {
    return load_data(type, in);
  } catch (const std::exception& e) {
    throw Failure(kind, who + ": " + path + " is unreadable (" + e.what() + ")" + hint);
  }
}

class RunContext final : public Context {
 public:
  RunContext(Runner& r, std::size_t node, std::size_t item, TaskResult& res);
  const std::string& node_id() const override;
  const std::string& key() const override { return key_; }
  uint64_t seed() const override;
  int threads() const override { return threads_; }
  DataPtr input_data(const std::string& port) const override;
  std::vector<std::pair<std::string, DataPtr>> gather_data(const std::string& port) const override;
  bool connected(const std::string& port) const override;
  const ParamValue& param(const std::string& name) const override;
  void output(const std::string& port, DataPtr value) override;
  void emit(const std::string& port, const std::string& key, DataPtr value) override;
  std::string output_file(const std::string& relative) override;
  void read_file(const std::string& path) override;
  void progress(double done, double total) override;
  void log(const std::string& message) override;
  void warn(const std::string& message) override;
  void metric(const std::string& name, double value) override;
  void info(const std::string& name, const std::string& value) override;
  bool wanted(const std::string& key) const override;
  bool emits_later(const std::string& port) const override;
  void emit_later(const std::string& port, const std::string& key, std::function<DataPtr()> make,
                  const std::string& summary, const std::vector<std::string>& files, const std::string& recipe) override;
  std::size_t chunk_rows(const std::string& port) const override;
  void output_chunk(const std::string& port, DataPtr value) override;
  bool chunked(const std::string& port) const override;
  DataPtr next_chunk(const std::string& port) override;
  void each_gathered(const std::string& port, const std::function<void(const std::string&, DataPtr)>& fn) const override;

  std::map<std::string, DataPtr> single;
  std::map<std::string, std::vector<std::pair<std::string, DataPtr>>> gathered;

 private:
  const PortSpec* out_port(const std::string& port, bool many) const;
  Runner& r_;
  std::size_t node_, item_;
  TaskResult& res_;
  std::string key_;
  uint64_t seed_;
  int threads_;
  mutable std::mutex wanted_m;
};

struct Runner {
  const Plan& plan;
  const RunOptions& opt;
  Logger& log;
  std::string tmp_dir;  // the run folder while the run is going
  CacheStore cache;     // the node-output cache (cache.hpp): files by key
  bool use_cache;
  int jobs;
  std::vector<std::unique_ptr<NodeRun>> runs;
  // Whether node k's outputs go into (and come from) the cache.
  bool stores(std::size_t k) const { return use_cache && pn(k).stage->spec.cacheable && pn(k).stage->spec.stored; }
  std::unique_ptr<CpuTracker> cpu;
  double cpu_total = 0;  // the process's CPU time while the nodes ran
  std::atomic<bool> cancel{false};
  std::mutex m;
  std::condition_variable cv;
  std::deque<std::size_t> finished;
  std::optional<RunError> first_error;  // guarded by m (the first failure)
  std::set<std::size_t> failed_nodes;  // guarded by m: nodes whose own run threw
  std::set<std::string> claimed_files;
  std::mutex files_m;
  std::mutex values_m;  // per-item drops against copies of a node's outputs (input_batches)
  // The cache's limit during the run (note_stored): bytes in its entries as last counted
  // plus what this run stored since, and the count at which to evict next.
  std::mutex cache_m;
  bool cache_counted = false;
  bool disk_short = false;  // the disk is below the cache's reserve: not storing (said once)
  uint64_t cache_bytes = 0, cache_evict_at = 0;
  Runner(const Plan& p, const RunOptions& o, Logger& l) : plan(p), opt(o), log(l) {}

  const PlanNode& pn(std::size_t k) const { return plan.nodes[k]; }
  std::string label(std::size_t k) const { return pn(k).decl.id; }

  // Node k failed (on scene `key` of a mapped node): the first failure is the run's error.
  void fail(std::size_t k, const std::string& key, RunError::Kind kind, const std::string& what) {
    RunError e{kind, pn(k).decl.id, pn(k).decl.stage, key, what};
    {
      std::lock_guard<std::mutex> lk(m);
      if (!first_error) first_error = std::move(e);
      failed_nodes.insert(k);
    }
    cancel = true;
  }
  void fail(std::size_t k, const std::string& key, const std::exception& e) {
    auto* f = dynamic_cast<const Failure*>(&e);
    fail(k, key, f ? f->kind : RunError::Kind::Kernel, e.what());
  }
  bool node_failed(std::size_t k) {
    std::lock_guard<std::mutex> lk(m);
    return failed_nodes.count(k) > 0;
  }

  // ---- sweep selection ------------------------------------------------------------------
  // The built-in sweep.select node (npos when the graph selects nothing) and, once it has
  // run, the variant it chose (index into its wires, which follow the variants' order).
  std::vector<std::size_t> depth;  // per node, its scheduling priority (see Pool::submit)
  std::size_t select_k = std::string::npos;
  std::set<std::size_t> objective_nodes;  // the variants' objective nodes (wired to select_k)
  std::size_t selected = std::string::npos;
  double selected_value = 0;
  std::string selected_name;

  std::string sweep_where() const {
    const auto& l = plan.doc.sweep_loc;
    return l.file + (l.line > 0 ? ":" + std::to_string(l.line) : "") + ": ";
  }
  static std::string objective_metric(const std::string& objective) {
    auto dot = objective.find('.');
    return dot == std::string::npos ? "" : objective.substr(dot + 1);
  }

  // Node j's value of the objective metric; "" when it has one, else what is wrong.
  std::string objective_value(std::size_t j, const std::string& metric, double& value) const {
    const auto& m = runs[j]->metrics;
    if (!m.contains("_"))
      return "node '" + label(j) + "' reported no metric of its own (a node mapped over scenes reports one per scene; "
             "the objective needs a node that runs once, such as an evaluation)";
    auto it = m["_"].find(metric);
    if (it == m["_"].end() || !(it->is_number() || it->is_null())) {
      std::vector<std::string> names;
      for (auto& kv : m["_"].items()) names.push_back(kv.key());
      return "node '" + label(j) + "' reported no metric '" + metric + "'" + did_you_mean(metric, names);
    }
    value = it->is_number() ? it->get<double>() : std::nan("");
    return "";
  }

  // The best variant by the objective: the greatest (goal max) or least finite value, the
  // first on ties, so the choice never depends on completion order.
  std::size_t choose(std::size_t k, double& best_value) const {
    const auto& node = pn(k);
    const std::string objective = node.params.at("objective").text();
    const std::string metric = objective_metric(objective);
    const bool maximize = node.params.at("goal").text() != "min";
    auto it = node.inputs.find("objective");
    if (it == node.inputs.end() || it->second.empty()) throw Error(sweep_where() + "the sweep has no objective node");
    std::size_t best = std::string::npos;
    for (std::size_t v = 0; v < it->second.size(); ++v) {
      double x = 0;
      auto problem = objective_value(it->second[v].node, metric, x);
      if (!problem.empty()) throw Error(sweep_where() + "sweep objective '" + objective + "': " + problem);
      if (!std::isfinite(x)) continue;
      if (best == std::string::npos || (maximize ? x > best_value : x < best_value)) {
        best = v;
        best_value = x;
      }
    }
    if (best == std::string::npos)
      throw Error(sweep_where() + "sweep objective '" + objective + "': no variant has a finite value");
    return best;
  }

  // Run the selection: its outputs are the chosen variant's outputs, its digest theirs, so
  // what comes after is cached by the model it was given, not by the variant's name.
  void run_select(std::size_t k) {
    auto& run = *runs[k];
    double value = 0;
    std::size_t best = choose(k, value);
    auto names = pn(k).params.at("variants").as<std::vector<std::string>>();
    std::string name = best < names.size() ? names[best] : "";
    Hasher h;
    h.add(std::string(kSweepSelectStage));
    run.outputs.clear();
    for (auto& [port, wires] : pn(k).inputs) {
      if (port == "objective") continue;
      const auto& w = wires.at(best);
      ensure_loaded(w.node);
      run.outputs[port] = runs[w.node]->outputs[w.port];
      if (auto ix = runs[w.node]->index.find(w.port); ix != runs[w.node]->index.end()) run.index[port] = ix->second;
      run.partial = run.partial || runs[w.node]->partial;
      h.add(port).add(runs[w.node]->digest).add(w.port);
      run.infos["_"][port + ".from"] = label(w.node) + "." + w.port;  // '.' never clashes with "variant"
    }
    run.keys = {""};
    run.digest = h.hex();
    run.metrics["_"]["variant"] = static_cast<double>(best + 1);
    run.metrics["_"]["objective"] = value;
    run.infos["_"]["variant"] = name;
    for (auto& v : opt.variants)
      if (v.name == name)
        for (auto& st : v.settings) run.infos["_"][st.first] = st.second;
    selected = best;
    selected_value = value;
    selected_name = name;
    std::ostringstream ss;
    ss.precision(10);
    ss << "ctx3d: sweep: selected " << (name.empty() ? "the only variant" : name) << " of "
       << pn(k).inputs.at("objective").size() << " (" << pn(k).params.at("objective").text() << " = " << value << ", "
       << pn(k).params.at("goal").text() << ")";
    log.line(ss.str());
  }

  void find_select() {
    for (std::size_t k = 0; k < plan.nodes.size(); ++k)
      if (is_sweep_select(pn(k))) {
        select_k = k;
        if (auto it = pn(k).inputs.find("objective"); it != pn(k).inputs.end())
          for (auto& w : it->second) objective_nodes.insert(w.node);
      }
  }

  // Per variant, its objective value (NaN when it has none) read from its clone of the
  // objective node; and the best variant: the selection's choice when the graph selects,
  // else the same rule (best finite value, first on ties). npos when there is none.
  std::size_t best_variant(const std::vector<Variant>& variants, std::vector<double>& values) const {
    const std::string& obj = plan.doc.sweep_objective;
    const std::string node = obj.substr(0, obj.find('.')), metric = objective_metric(obj);
    values.assign(variants.size(), std::nan(""));
    for (std::size_t v = 0; v < variants.size(); ++v)
      for (auto& id : variants[v].nodes)
        if (id.substr(0, id.find('@')) == node) {
          std::size_t j = plan.index_of(id);
          double x = 0;
          if (j != std::string::npos && objective_value(j, metric, x).empty()) values[v] = x;
        }
    if (select_k != std::string::npos) {
      for (std::size_t v = 0; v < variants.size(); ++v)
        if (!selected_name.empty() && variants[v].name == selected_name) return v;
      return std::string::npos;
    }
    std::size_t best = std::string::npos;
    for (std::size_t v = 0; v < variants.size(); ++v) {
      if (!std::isfinite(values[v])) continue;
      if (best == std::string::npos || (plan.doc.sweep_maximize ? values[v] > values[best] : values[v] < values[best]))
        best = v;
    }
    return best;
  }

  // The first failure wins: one of no node (a message that says where it comes from).
  void fail_with(RunError::Kind kind, const std::string& msg) {
    {
      std::lock_guard<std::mutex> lk(m);
      if (!first_error) first_error = RunError{kind, "", "", "", msg};
    }
    cancel = true;
  }
  bool failed() {
    std::lock_guard<std::mutex> lk(m);
    return first_error.has_value();
  }

  // Reads a lazily restored cache hit's values (once; callers may race).
  // A scene of a reused mapped node sits in an entry of its own: where every user of the
  // port reads it scene by scene, the scene is read from its entry by the task that needs
  // it (a Later), and dropped once those users have run it, so a per-scene reader of a
  // reused node holds a few of its scenes, not all. Otherwise (a gather, the kept outputs)
  // every value is read now.
  void ensure_loaded(std::size_t k) {
    auto& run = *runs[k];
    std::lock_guard<std::mutex> lk(run.load_m);
    if (!run.lazy) return;
    std::map<std::string, Batch> outputs;
    std::size_t eager = 0;
    bool deferred = false;
    const std::string who = "cache entry of node '" + label(k) + "'";
    for (auto& [port, items] : run.lazy_outputs.items()) {
      Batch b;
      // (Also a port only gathered one by one: each() reads its scenes one at a time.)
      const bool per_scene = !opt.keep_outputs && (run.item_users.count(port) > 0 || (k < spill_ports.size() && spill_ports[k].count(port)));
      for (auto& it : items) {
        if (it.contains("parts")) {  // stored as its chunks: read part by part by its reader
          b.push_back({it["key"], std::make_shared<StoredChunks>(it["type"], it["parts"].get<std::vector<std::string>>(), who, nullptr)});
          deferred = true;  // (the entry's lease stays with the node)
          continue;
        }
        // A mapped node's items live in entries of their own (an absolute "path").
        auto file = it.contains("path") ? it["path"].get<std::string>() : run.lazy_dir + "/" + it["file"].get<std::string>();
        std::string type = it["type"];
        auto read = [file, type, who]() -> DataPtr {
          return read_value_file(file, type, who, RunError::Kind::Cache, " (run again, or with --no-cache)");
        };
        if (per_scene && it.contains("path")) {
          auto* reads = &run.read_when_needed;
          auto when_needed = [read, reads]() -> DataPtr {
            ++*reads;
            return read();
          };
          b.push_back({it["key"], std::make_shared<Later>(type, when_needed, it.value("summary", ""), who, nullptr,
                                                          std::vector<std::string>{}, std::string(), true)});
          deferred = true;
        } else {
          b.push_back({it["key"], read()});
          ++eager;
        }
      }
      outputs[port] = std::move(b);
    }
    {
      std::lock_guard<std::mutex> vl(values_m);
      run.live += eager;
      run.live_peak = std::max(run.live_peak, run.live);
      run.outputs = std::move(outputs);
    }
    run.lazy = false;
    run.loaded = true;
    // Read: eviction may have the entries now (one open file per scene otherwise); scenes
    // still to be read keep theirs until the node is released.
    if (!deferred) run.item_leases.clear();
  }

  // Inputs of node k as batches: port -> items (gather inputs concatenated).
  std::map<std::string, Batch> input_batches(std::size_t k) {
    std::map<std::string, Batch> in;
    for (auto& kv : pn(k).inputs) {
      if (runs[k]->stream_ports.count(kv.first)) continue;  // stream_input, item by item
      Batch b;
      for (auto& w : kv.second) {
        ensure_loaded(w.node);
        std::lock_guard<std::mutex> lk(values_m);
        auto& src = runs[w.node]->outputs[w.port];
        b.insert(b.end(), src.begin(), src.end());
      }
      in[kv.first] = std::move(b);
    }
    return in;
  }

  // Scene i of a streamed port: in the source's task until the source finishes, then in
  // its outputs at the same place (finish_node moves it, under values_m).
  Item* streamed_item(std::size_t k, const std::string& port, std::size_t i, std::size_t* at = nullptr) {
    const auto& w = pn(k).inputs.at(port)[0];
    auto& src = *runs[w.node];
    const auto& key = runs[k]->keys[i];
    auto j = static_cast<std::size_t>(std::find(src.keys.begin(), src.keys.end(), key) - src.keys.begin());
    if (j >= src.keys.size() || j >= src.tasks.size()) return nullptr;
    if (at) *at = j;
    auto o = src.tasks[j].out.find(w.port);
    if (o != src.tasks[j].out.end() && o->second.size() == 1 && o->second[0].key == key) return &o->second[0];
    auto b = src.outputs.find(w.port);
    if (b == src.outputs.end()) return nullptr;
    if (j < b->second.size() && b->second[j].key == key) return &b->second[j];
    for (std::size_t x = 0; x < b->second.size(); ++x)
      if (b->second[x].key == key) {
        if (at) *at = x;
        return &b->second[x];
      }
    return nullptr;
  }
  DataPtr stream_input(std::size_t k, const std::string& port, std::size_t i) {
    std::lock_guard<std::mutex> lk(values_m);
    auto* it = streamed_item(k, port, i);
    if (!it || !it->data)
      throw Error("input '" + port + "' from '" + label(pn(k).inputs.at(port)[0].node) + "' holds no scene '" +
                  runs[k]->keys[i] + "'");
    return it->data;
  }

  // `share`: a --shard run's emitter holds only its shard's scenes, and its key says so.
  std::string compute_key(std::size_t k, bool share = true) {
    Hasher h;
    h.add(std::string("ctx3d-cache-4"));
    add_identity(h, k);
    if (share && shard_emit[k]) h.add("only shard " + shard_name());
    for (auto& kv : pn(k).inputs) {
      h.add(kv.first);
      for (auto& w : kv.second) h.add(runs[w.node]->digest).add(w.port);
    }
    return h.hex();
  }

  bool is_gather(std::size_t k, const std::string& port) const {
    for (auto& in : pn(k).stage->spec.inputs)
      if (in.name == port) return in.gather;
    return false;
  }
  static bool is_single(const std::vector<std::pair<std::string, std::string>>& ix) {
    return ix.size() == 1 && ix[0].first.empty();
  }

  // The key of scene `scene` of mapped node k: the stage and its parameters, and of its
  // inputs only what that scene reads - the same scene's item of a per-scene input, the
  // whole of a gathered or single one. So it does not change when other scenes are added,
  // removed or computed elsewhere (another shard).
  std::string item_key(std::size_t k, const std::string& scene) {
    Hasher h;
    h.add(std::string("ctx3d-item-1"));
    add_identity(h, k);
    for (auto& [port, wires] : pn(k).inputs) {
      h.add(port);
      bool gather = is_gather(k, port);
      for (auto& w : wires) {
        const auto& src = *runs[w.node];
        if (runs[k]->stream_ports.count(port)) {  // the source is still running: its task's digest
          auto j = std::find(src.keys.begin(), src.keys.end(), scene);
          if (j == src.keys.end())
            throw Error("input '" + port + "' from '" + label(w.node) + "' holds no scene '" + scene + "'");
          h.add(port_digest(src.tasks[j - src.keys.begin()].digest, w.port, scene));
          continue;
        }
        auto ix = src.index.find(w.port);
        if (gather || ix == src.index.end() || is_single(ix->second)) {
          h.add(src.digest).add(w.port);
          continue;
        }
        auto e = std::find_if(ix->second.begin(), ix->second.end(), [&](const auto& x) { return x.first == scene; });
        if (e == ix->second.end())
          throw Error("input '" + port + "' from '" + label(w.node) + "' holds no scene '" + scene + "'");
        h.add(e->second);
      }
    }
    h.add(scene);
    return h.hex();
  }

  // An item's digest as a user sees it through one port.
  static std::string port_digest(const std::string& digest, const std::string& port, const std::string& key) {
    Hasher h;
    h.add(digest).add(port).add(key);
    return h.hex();
  }

  // An unmapped node's index. An item's digest is its content (the sha1 of its bytes, as
  // stored in the cache), so a reader that lists more scenes leaves the old ones' digests,
  // and the keys of what is computed from them, unchanged; without an entry, the node's.
  void index_unmapped(std::size_t k, const json& outputs_meta) {
    auto& run = *runs[k];
    run.index.clear();
    for (auto& [port, items] : outputs_meta.items())
      for (auto& it : items) {
        std::string key = it["key"];
        if (!it.contains("sha1")) {
          run.index[port].emplace_back(key, port_digest(run.digest, port, key));
          continue;
        }
        Hasher h;
        h.add(std::string("content")).add(it["type"].get<std::string>()).add(key).add(it["sha1"].get<std::string>());
        run.index[port].emplace_back(key, h.hex());
      }
  }
  void index_unmapped(std::size_t k) {
    auto& run = *runs[k];
    run.index.clear();
    std::map<std::string, std::string> sha;
    for (auto& f : run.reads) sha[f.path] = f.sha1;
    for (auto& [port, b] : run.outputs)
      for (auto& it : b) {
        // A value made later: by what it is made from, not by everything the node read.
        if (auto l = Later::of(it.data)) {
          Hasher h;
          h.add(std::string("later")).add(run.key).add(port).add(it.key).add(l->recipe);
          for (auto& f : l->files) h.add(f).add(sha.at(f));
          run.index[port].emplace_back(it.key, h.hex());
          continue;
        }
        run.index[port].emplace_back(it.key, port_digest(run.digest, port, it.key));
      }
  }

  // A mapped node's key and digest follow from its items' (in scene order).
  void seal_mapped(std::size_t k) {
    auto& run = *runs[k];
    Hasher d;
    d.add(run.key);
    for (std::size_t i = 0; i < run.keys.size(); ++i) d.add(run.keys[i]).add(run.tasks[i].digest);
    run.digest = d.hex();
  }
  void key_mapped(std::size_t k) {
    auto& run = *runs[k];
    run.tasks.resize(run.keys.size());
    for (std::size_t i = 0; i < run.keys.size(); ++i) run.tasks[i].key = item_key(k, run.keys[i]);
    node_key_mapped(k);
  }
  // From the items' keys (a streaming node's are made item by item, this once they all are).
  void node_key_mapped(std::size_t k) {
    auto& run = *runs[k];
    Hasher h;
    h.add(std::string("ctx3d-mapped-1"));
    add_identity(h, k);  // so two nodes with no scenes still differ
    for (std::size_t i = 0; i < run.keys.size(); ++i) h.add(run.keys[i]).add(run.tasks[i].key);
    run.key = h.hex();
  }

  // Which shard a scene belongs to: a stable hash of its key, so the shards and the gather
  // run agree without talking to each other.
  static int shard_of(const std::string& key, int n) {
    return static_cast<int>(std::stoull(sha1_hex(key).substr(0, 15), nullptr, 16) % static_cast<uint64_t>(n));
  }
  // sharded(): --shard by scenes; variant_sharded(): --shard-by variant; any_shard(): either.
  bool sharded() const { return opt.shard_count > 0 && !opt.shard_by_variant; }
  bool variant_sharded() const { return opt.shard_count > 0 && opt.shard_by_variant; }
  bool any_shard() const { return opt.shard_count > 0; }
  // Per node, the sweep variant it was cloned for (its index in opt.variants), or -1 when it
  // is shared by every variant.
  std::vector<int> variant_of;
  void find_variants() {
    variant_of.assign(plan.nodes.size(), -1);
    std::map<std::string, int> of;
    for (std::size_t v = 0; v < opt.variants.size(); ++v)
      for (auto& id : opt.variants[v].nodes) of[id] = static_cast<int>(v);
    for (std::size_t k = 0; k < plan.nodes.size(); ++k) {
      auto it = of.find(pn(k).decl.id);
      if (it != of.end()) variant_of[k] = it->second;
    }
  }
  // A --shard-by variant run leaves the nodes of other shards' variants alone.
  bool other_variant(std::size_t k) const {
    return variant_sharded() && variant_of[k] >= 0 && variant_of[k] % opt.shard_count != opt.shard_index;
  }

  // In a --shard run, the unmapped nodes every user of which reads scene by scene: what
  // they emit for other shards' scenes would be dropped, so Context::wanted tells them to
  // skip it, and their output (and cache key) is this shard's only.
  std::vector<char> shard_emit;
  void find_shard_emitters() {
    const std::size_t n = plan.nodes.size();
    shard_emit.assign(n, 0);
    if (!sharded()) return;
    std::vector<int> users(n, 0), per_scene(n, 0);
    for (std::size_t u = 0; u < n; ++u)
      for (auto& [port, wires] : pn(u).inputs)
        for (auto& w : wires) {
          ++users[w.node];
          if (u != select_k && pn(u).stage && !is_gather(u, port)) ++per_scene[w.node];
        }
    for (std::size_t k = 0; k < n; ++k) {
      bool emits = false;
      if (k != select_k && pn(k).stage)
        for (auto& o : pn(k).stage->spec.outputs) emits = emits || o.many;
      shard_emit[k] = emits && users[k] > 0 && users[k] == per_scene[k];
      runs[k]->partial = shard_emit[k];
    }
  }
  std::string shard_name() const {
    return std::to_string(opt.shard_index) + "/" + std::to_string(opt.shard_count) + (opt.shard_by_variant ? " by variant" : "");
  }

  static std::string host_name() {
    char host[256] = {0};
    ::gethostname(host, sizeof host - 1);
    return host;
  }
  // Staging folders of chunks (push_chunk) that a killed process of this host left in the
  // cache's tmp/ (chunks.HOST.PID.N, PID no longer running). Another host's are its own.
  void sweep_chunk_stages() {
    std::error_code ec;
    const std::string mine = "chunks." + host_name() + ".";
    for (auto& e : fs::directory_iterator(cache.dir() + "/tmp", ec)) {
      auto name = e.path().filename().string();
      if (name.rfind(mine, 0) != 0) continue;
      long pid = std::atol(name.c_str() + mine.size());
      if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) fs::remove_all(e.path(), ec);
    }
  }

  // Who computed an item (the gather run's manifest names it for every reused item).
  json computed_here() const {
    json j;
    char host[256] = {0};
    ::gethostname(host, sizeof host - 1);
    j["host"] = host;
    j["pid"] = static_cast<long long>(::getpid());
    j["at"] = now_iso();
    if (any_shard()) j["shard"] = shard_name();
    const char* aj = std::getenv("SLURM_ARRAY_JOB_ID");
    const char* at = std::getenv("SLURM_ARRAY_TASK_ID");
    const char* jid = std::getenv("SLURM_JOB_ID");
    if (aj && at) j["slurm_job"] = std::string(aj) + "_" + at;
    else if (jid) j["slurm_job"] = jid;
    return j;
  }

  // Reuse item i's entry when it exists and every file it read is unchanged (probe: only check).
  bool try_restore_item(std::size_t k, std::size_t i, bool probe) {
    auto& t = runs[k]->tasks[i];
    CacheStore::Lease lease;
    if (!probe && !(lease = cache.lease(t.key))) return false;
    std::vector<FileRead> reads;
    auto meta = cache.find(t.key, reads);
    if (!meta) return false;
    // A scene stored as its chunks is of use only where every reader takes it in chunks.
    for (auto& [port, items] : (*meta)["outputs"].items())
      for (auto& it : items)
        if (it.contains("chunks") && !chunks_readable(k, port)) return !(t.chunks_refused = true);
    t.hit = true;
    t.meta = std::move(*meta);
    t.lease = std::move(lease);
    t.read_files = std::move(reads);
    t.digest = digest_of(t.key, t.read_files);
    return true;
  }

  // Whether every reader of node k's output `port` can take a scene in chunks (a
  // chunkable input of one wire, not a gather), so a scene stored as its chunks serves.
  bool chunks_readable(std::size_t k, const std::string& port) const {
    if (opt.keep_outputs) return false;  // the caller gets the values whole
    for (std::size_t u = 0; u < plan.nodes.size(); ++u)
      for (auto& [in, wires] : pn(u).inputs)
        for (auto& w : wires) {
          if (w.node != k || w.port != port) continue;
          if (u == select_k || !pn(u).stage || wires.size() != 1) return false;
          if (!chunks_readable_input(u, in)) return false;
        }
    return true;
  }

  bool chunks_readable_input(std::size_t u, const std::string& in) const {
    for (auto& p : pn(u).stage->spec.inputs)
      if (p.name == in) return p.chunks && !p.gather && !p.many;
    return false;
  }

  // Every item of mapped node k was a hit: restored lazily, like a node entry.
  void reuse_mapped(std::size_t k, bool probe) {
    auto& run = *runs[k];
    run.lazy_outputs = json::object();
    run.index.clear();
    std::set<std::string> read_paths;
    for (std::size_t i = 0; i < run.tasks.size(); ++i) {
      auto& t = run.tasks[i];
      const auto dir = cache.entry_dir(t.key);
      for (auto& [port, items] : t.meta["outputs"].items())
        for (auto it : items) {
          run.index[port].emplace_back(it["key"], port_digest(t.digest, port, it["key"]));
          if (it.contains("chunks")) {
            for (auto& f : it["chunks"]) it["parts"].push_back(dir + "/" + f.get<std::string>());
            run.lazy_outputs[port].push_back(it);
            continue;
          }
          it["path"] = dir + "/" + it["file"].get<std::string>();
          run.lazy_outputs[port].push_back(it);
        }
      const json metrics = t.meta.value("metrics", json::object()), infos = t.meta.value("info", json::object());
      for (auto& [scene, m] : metrics.items()) run.metrics[scene] = m;
      for (auto& [scene, m] : infos.items()) run.infos[scene] = m;
      for (auto& f : t.read_files)
        if (read_paths.insert(f.path).second) run.reads.push_back(f);
      run.origin[run.keys[i]] = t.meta.value("computed_by", json::object());
      if (probe) continue;
      for (auto& w : t.meta.value("warnings", std::vector<std::string>{})) run.warnings.push_back(w);
      auto files = cache.restore_files(t.key, t.meta, tmp_dir);
      run.files_written.insert(run.files_written.end(), files.begin(), files.end());
      cache.mark_used(t.key);
      run.item_leases.push_back(std::move(t.lease));
      t.meta = json();
    }
    run.lazy = !probe;
    seal_mapped(k);
  }

  // The stage, its version, its library and its parameters (the seed and node id only for
  // stages that draw random numbers): the part of a key that is not its inputs.
  void add_identity(Hasher& h, std::size_t k) const {
    const auto& node = pn(k);
    const auto& st = *node.stage;
    h.add(st.spec.name).add(st.spec.version);
    h.add(st.plugin->name).add(st.plugin->version).add(st.plugin->fingerprint).add(st.plugin->file_sha1);
    // By content: the node id and graph seed only where the stage draws random numbers
    // (its seed derives from them). A sweep clone's variant ("@v03") always, since its
    // files go to that variant's folder.
    if (st.spec.seeded) h.add(std::to_string(plan.doc.seed)).add(node.decl.id);
    auto at = node.decl.id.find('@');
    h.add(at == std::string::npos ? std::string() : node.decl.id.substr(at));
    for (auto& kv : node.params) h.add(kv.first).add(kv.second.text());
  }

  static std::string digest_of(const std::string& key, const std::vector<FileRead>& reads) {
    Hasher h;
    h.add(key);
    for (auto& f : reads) h.add(f.path).add(f.sha1);
    return h.hex();
  }

  std::string index_file(std::size_t k) const { return cache.index_file(plan.doc.file, pn(k).decl.id); }

  json key_components(std::size_t k) {
    const auto& node = pn(k);
    json j;
    j["stage"] = node.stage->spec.name + "@" + node.stage->spec.version;
    j["plugin"] = node.stage->plugin->file_sha1;
    if (node.stage->spec.seeded) j["seed"] = plan.doc.seed;
    for (auto& kv : node.params) j["params"][kv.first] = kv.second.text();
    for (auto& kv : node.inputs)
      for (auto& w : kv.second) j["inputs"][kv.first].push_back(runs[w.node]->digest);
    return j;
  }

  // Reuse a cache entry when it exists and every file it read is unchanged. `probe`
  // (--explain) only checks: no files copied, no recently-used mark, nothing loaded.
  bool try_restore(std::size_t k, bool probe = false) {
    auto& run = *runs[k];
    CacheStore::Lease lease;
    if (!probe && !(lease = cache.lease(run.key))) return false;  // taken before the checks, so it cannot go in between
    std::vector<FileRead> reads;
    auto meta = cache.find(run.key, reads);
    if (!meta) return false;
    if (!probe) {
      try {
        run.files_written = cache.restore_files(run.key, *meta, tmp_dir);
      } catch (const std::exception& e) {
        log.line("ctx3d: warning: cache entry " + run.key.substr(0, 12) + " of node '" + label(k) + "' is unreadable (" +
                 e.what() + "); recomputing");
        run.files_written.clear();
        return false;
      }
      run.outputs.clear();
      run.lazy = true;
      run.lazy_dir = cache.entry_dir(run.key);
      run.lazy_outputs = (*meta)["outputs"];
      run.lease = std::move(lease);
      cache.mark_used(run.key);
    }
    run.reads = std::move(reads);
    run.metrics = meta->value("metrics", json::object());  // a sweep's selection reads them
    run.infos = meta->value("info", json::object());
    run.keys = meta->value("keys", std::vector<std::string>{});
    run.computed_by = meta->value("computed_by", json());
    run.digest = digest_of(run.key, run.reads);
    index_unmapped(k, (*meta)["outputs"]);
    return true;
  }

  // Writes one cache entry: a node's outputs (or one scene's, for a mapped node), the
  // files it read and wrote, and what it reported.
  // Returns what it says of the outputs (with `content`, each item with the SHA-1 of its
  // bytes: an unmapped node's items are digested by content), or of the entry already there.
  json write_entry(std::size_t k, const std::string& key, const std::vector<FileRead>& reads,
                   const std::map<std::string, Batch>& outputs, const std::vector<std::string>& files, const json& metrics,
                   const json& infos, const std::vector<std::string>& keys, const json& extra, bool content,
                   const std::map<std::string, long long>* ordinals = nullptr,
                   const std::map<std::string, std::shared_ptr<ChunkStage>>* staged = nullptr) {
    uint64_t bytes = 0;
    json written;
    auto fill = [&](const std::string& tmp) {
      json meta = extra;
      meta["key"] = key;
      meta["node"] = label(k);
      meta["stage"] = pn(k).decl.stage;
      meta["reads"] = json::array();
      for (auto& f : reads) meta["reads"].push_back({{"path", f.path}, {"sha1", f.sha1}, {"size", f.size}, {"mtime", f.mtime}});
      meta["outputs"] = json::object();
      for (auto& [port, batch] : outputs) {
        json items = json::array();
        for (std::size_t i = 0; i < batch.size(); ++i) {
          std::string file = "out." + port + "." + std::to_string(i) + ".bin";
          std::ofstream o(tmp + "/" + file, std::ios::binary);
          batch[i].data->save(o);
          if (!o.flush()) throw Failure(RunError::Kind::Cache, "cannot write cache entry in " + tmp);
          o.close();
          items.push_back({{"key", batch[i].key}, {"type", batch[i].data->type_name()}, {"file", file},
                           {"summary", batch[i].data->summary()}});
          // Read back only where it is used: a mapped node's items are digested by their keys.
          if (content) items.back()["sha1"] = file_sha1(tmp + "/" + file);
          if (ordinals && ordinals->count(batch[i].key)) items.back()["ordinal"] = ordinals->at(batch[i].key);
        }
        meta["outputs"][port] = items;
      }
      // A chunked output: the parts saved as they went by move into the entry, in order.
      if (staged)
        for (auto& [port, st] : *staged) {
          json names = json::array();
          for (std::size_t j = 0; j < st->files.size(); ++j) {
            std::string file = "out." + port + ".0.part." + std::to_string(j) + ".bin";
            fs::rename(fs::path(st->dir) / st->files[j], fs::path(tmp) / file);
            names.push_back(file);
          }
          meta["outputs"][port] = json::array({{{"key", keys.at(0)}, {"type", st->type}, {"chunks", names},
                                                {"summary", "in " + std::to_string(names.size()) + " chunks"}}});
        }
      meta["files"] = files;
      for (auto& rel : files) {
        auto dst = fs::path(tmp) / "files" / rel;
        fs::create_directories(dst.parent_path());
        fs::copy_file(fs::path(tmp_dir) / rel, dst, fs::copy_options::overwrite_existing);
      }
      meta["metrics"] = metrics;
      meta["info"] = infos;
      meta["keys"] = keys;
      written = meta["outputs"];
      return meta;
    };
    // What this run made, by content, where the entry is not this run's: an unmapped node is
    // indexed by it, so the cached nodes after it keep their keys (content: whole batches).
    auto made_here = [&] {
      json w = json::object();
      for (auto& [port, batch] : outputs)
        for (auto& it : batch) {
          std::ostringstream bytes_of;
          it.data->save(bytes_of);
          w[port].push_back({{"key", it.key}, {"type", it.data->type_name()}, {"sha1", sha1_hex(bytes_of.str())}});
        }
      return w;
    };
    CacheStore::Published published;
    // A shard's results reach the gather run only through the cache: it stores them anyway.
    if (!room_on_disk_locked() && opt.shard_count == 0) return content ? made_here() : json();  // said once, in room_on_disk
    try {
      published = cache.publish(key, fill, bytes, !staged);
    } catch (const std::exception& e) {
      // The cache saves work; it never decides a result. A full disk or an unwritable cache
      // folder leaves this result unstored, and the run goes on.
      log.line("ctx3d: warning: " + label(k) + (keys.size() == 1 && !keys[0].empty() ? " [" + keys[0] + "]" : "") +
               ": not cached (" + e.what() + ")");
      return json();
    }
    if (published == CacheStore::Published::Stored) note_stored(bytes);
    if (published == CacheStore::Published::TooBig)
      log.line("ctx3d: " + label(k) + (keys.size() == 1 && !keys[0].empty() ? " [" + keys[0] + "]" : "") + ": not cached (" +
               std::to_string(bytes >> 20) + " MiB, more than a quarter of the " + std::to_string(cache.max_bytes() >> 20) +
               " MiB cache limit)");
    if (published == CacheStore::Published::Exists && content) written = made_here();  // another run stored this key first
    return written;
  }

  void store(std::size_t k) {
    auto& run = *runs[k];
    const bool share = sharded() && shard_emit[k] && run.tasks.size() == 1;
    json extra = json::object();
    extra["computed_by"] = computed_here();
    if (share) {  // every scene the stage would emit, in order: shares of other lists never merge
      std::vector<std::pair<long long, std::string>> seq;
      for (auto& [key, at] : run.tasks[0].wanted_order) seq.emplace_back(at, key);
      std::sort(seq.begin(), seq.end());
      Hasher h;
      for (auto& x : seq) h.add(x.second);
      extra["wanted"] = {{"count", seq.size()}, {"sha1", h.hex()}};
    }
    auto written = write_entry(k, run.key, run.reads, run.outputs, run.files_written, run.metrics, run.infos, run.keys,
                               extra, true, share ? &run.tasks[0].wanted_order : nullptr);
    if (written.is_object()) index_unmapped(k, written);
    // A later run without --shard can put the shards' shares together (try_restore_parts).
    if (share) cache.note_part(compute_key(k, false), opt.shard_index, opt.shard_count, run.key);
  }

  // A node whose --shard runs each stored their share of its scenes: when every share of
  // one shard count is in the cache, they are its output, merged in the order the stage
  // emits them (each share records its items' places), so a gather run reads no scene the
  // shards read already.
  bool try_restore_parts(std::size_t k, bool probe) {
    auto& run = *runs[k];
    for (auto& parts : cache.parts(run.key)) {
      std::vector<CacheStore::Lease> leases;
      std::vector<json> metas;
      std::vector<FileRead> reads;
      bool ok = true;
      for (auto& pk : parts) {
        CacheStore::Lease lease;
        if (!probe && !(lease = cache.lease(pk))) ok = false;
        std::vector<FileRead> r;
        auto meta = ok ? cache.find(pk, r) : std::nullopt;
        if (!meta) ok = false;
        if (!ok) break;
        metas.push_back(std::move(*meta));
        leases.push_back(std::move(lease));
        reads.insert(reads.end(), r.begin(), r.end());
      }
      // Shares of one scene list (the stage asked wanted() of the same keys in the same order).
      for (auto& m : metas) ok = ok && m.contains("wanted") && m["wanted"] == metas[0]["wanted"];
      // Files two shares both wrote (a scene list of its own scenes) cannot be put together.
      std::set<std::string> files;
      for (auto& m : metas)
        for (auto& f : m.value("files", std::vector<std::string>{})) ok = ok && files.insert(f).second;
      if (!ok) continue;
      // Merge the shares' items by their place in the stage's full sequence.
      std::map<std::string, std::vector<std::pair<long long, json>>> items;
      std::set<std::string> seen;
      for (std::size_t p = 0; p < parts.size() && ok; ++p)
        for (auto& [port, list] : metas[p]["outputs"].items())
          for (auto it : list) {
            if (!it.contains("ordinal") || !seen.insert(port + "\n" + it["key"].get<std::string>()).second) ok = false;
            if (!ok) break;
            it["path"] = cache.entry_dir(parts[p]) + "/" + it["file"].get<std::string>();
            items[port].emplace_back(it["ordinal"].get<long long>(), it);
          }
      if (!ok) continue;  // a stage that does not ask wanted(): each share holds every scene
      json outputs = json::object();
      for (auto& [port, list] : items) {
        std::stable_sort(list.begin(), list.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
        outputs[port] = json::array();
        for (auto& x : list) outputs[port].push_back(x.second);
      }
      std::sort(reads.begin(), reads.end(), [](const FileRead& a, const FileRead& b) { return a.path < b.path; });
      reads.erase(std::unique(reads.begin(), reads.end(), [](const FileRead& a, const FileRead& b) { return a.path == b.path; }),
                  reads.end());
      // What the shares report: per-scene metrics ("<scene>.points") come from one share
      // each. One that several report is summed when its values are whole numbers (a count
      // over their scenes: scenes, nan_dropped), else kept when they agree; anything else
      // (a mean, differing texts) cannot be put together, and the node runs instead.
      json metrics = json::object(), infos = json::object();
      auto whole = [](const json& x) { return x.is_number() && std::floor(x.get<double>()) == x.get<double>(); };
      for (auto& m : metas) {
        const json mm = m.value("metrics", json::object()), mi = m.value("info", json::object());
        for (auto& [scene, v] : mm.items())
          for (auto& [name, x] : v.items()) {
            auto& dst = metrics[scene][name];
            if (dst.is_null()) dst = x;
            else if (whole(dst) && whole(x)) dst = dst.get<double>() + x.get<double>();
            else if (dst != x) ok = false;
          }
        for (auto& [scene, v] : mi.items())
          for (auto& [name, x] : v.items()) {
            auto& dst = infos[scene][name];
            if (dst.is_null()) dst = x;
            else if (dst != x) ok = false;
          }
      }
      if (!ok) {
        log.line("ctx3d: " + label(k) + ": the " + std::to_string(parts.size()) + " shards' shares report values that "
                 "cannot be put together; running it instead");
        continue;
      }
      if (!probe) {
        run.files_written.clear();
        for (std::size_t p = 0; p < parts.size(); ++p) {
          auto files = cache.restore_files(parts[p], metas[p], tmp_dir);
          run.files_written.insert(run.files_written.end(), files.begin(), files.end());
          cache.mark_used(parts[p]);
        }
        run.outputs.clear();
        run.lazy = true;
        run.lazy_outputs = outputs;
        run.item_leases = std::move(leases);
      }
      run.reads = std::move(reads);
      run.metrics = metrics;
      run.infos = infos;
      run.keys = metas[0].value("keys", std::vector<std::string>{});
      run.digest = digest_of(run.key, run.reads);
      index_unmapped(k, outputs);
      run.shares = parts.size();
      return true;
    }
    return false;
  }

  // One scene of a mapped node, as soon as it is done: an interrupted run keeps its
  // finished scenes, and a shard's scenes are in the shared cache for the gather run.
  void store_item(std::size_t k, std::size_t i, const std::vector<std::string>& files) {
    auto& run = *runs[k];
    auto& t = run.tasks[i];
    const auto& scene = run.keys[i];
    json metrics = json::object(), infos = json::object();
    for (auto& m : t.metrics) metrics[scene][m.first] = m.second;
    for (auto& m : t.infos) infos[scene][m.first] = m.second;
    json extra;
    extra["item"] = scene;
    extra["warnings"] = t.warnings;
    extra["computed_by"] = computed_here();
    write_entry(k, t.key, t.read_files, t.out, files, metrics, infos, {scene}, extra, false, nullptr,
                t.out_stage.empty() ? nullptr : &t.out_stage);
  }

  // A chunked output's part, on its way to the reader: saved for the item's cache entry
  // first (where the node is cached), so the scene is stored as its chunks. Too big for
  // the cache (a quarter of its limit, as publish() would refuse) or unwritable: the
  // scene goes unstored, and the run goes on.
  void push_chunk(std::size_t k, const std::string& key, TaskResult& res, const std::string& port, const DataPtr& v) {
    auto st = res.out_stage.find(port);
    if (st != res.out_stage.end() && st->second->ok) {
      auto& s = *st->second;
      std::error_code ec;
      if (s.files.empty()) fs::create_directories(s.dir, ec);
      s.type = v->type_name();
      auto name = std::to_string(s.files.size()) + ".bin";
      std::string why;
      try {
        std::ofstream o(s.dir + "/" + name, std::ios::binary);
        if (o) v->save(o);
        o.close();
        if (!o) why = "cannot write " + s.dir + "/" + name;
      } catch (const std::exception& e) {  // (the value's own save: the reader still gets the value)
        why = "cannot save a part (" + std::string(e.what()) + ")";
      }
      s.files.push_back(name);
      s.bytes += why.empty() ? fs::file_size(s.dir + "/" + name, ec) : 0;
      if (why.empty() && s.bytes > cache.max_bytes() / 4)
        why = "its chunks pass a quarter of the " + std::to_string(cache.max_bytes() >> 20) + " MiB cache limit";
      if (!why.empty()) {
        s.ok = false;
        fs::remove_all(s.dir, ec);
        log.line("ctx3d: " + label(k) + " [" + key + "]: not cached (" + why + ")");
      }
    }
    res.out_ch.at(port)->push(v);
  }

  // The limit holds during a run, not only after it: a 60-room evaluation stores 35 GB, and
  // evicting only at its end let runs fill the disk. Once the entries pass the limit, the
  // least recently used go down to 90% of it. Safe mid-run: this run keeps what it computed
  // in memory (or its spill folder), and what it reuses from the cache is leased, so
  // eviction skips it; its own new entries are the most recently used, so they go last.
  // The count is taken once (a walk of the cache) and then kept up by what is stored, so a
  // walk happens only at each eviction; when leases keep the cache above the limit, the
  // next walk waits for another tenth of it.
  void note_stored(uint64_t bytes) {
    std::lock_guard<std::mutex> lk(cache_m);
    if (!cache_counted) {  // the walk counts the entry just stored
      cache_bytes = CacheStore::dir_bytes(cache.dir() + "/objects");
      cache_evict_at = cache.max_bytes();
      cache_counted = true;
    } else {
      cache_bytes += bytes;
    }
    if (cache_bytes <= cache_evict_at) return;
    uint64_t left = 0;
    std::size_t removed = 0;
    try {
      removed = cache.evict(cache.max_bytes() / 10 * 9, &left);
    } catch (const std::exception& e) {
      log.line(std::string("ctx3d: warning: cache eviction failed: ") + e.what());
      left = cache_bytes;
    }
    log.line("ctx3d: cache: past its " + std::to_string(cache.max_bytes() >> 20) + " MiB limit during the run: evicted " +
             std::to_string(removed) + " least recently used entries, " + std::to_string(left >> 20) + " MiB left");
    cache_bytes = left;
    cache_evict_at = std::max(cache.max_bytes(), left + cache.max_bytes() / 10);
  }

  // The cache also leaves room on its disk for everything else (a run's outputs and spill,
  // other caches, builds): several caches, each within its own limit, once filled a disk
  // and failed a run and a build. During a run, short of the reserve, it only stops storing
  // (said once; a statfs per store, no walk): evicting then could take entries a later node
  // of this run, or the gather of a sharded run, is about to reuse. A shard stores anyway,
  // since its results reach the gather only through the cache. After a run that is not a
  // shard, with its leases released, eviction goes on past the size limit until the
  // reserve is free again, plus a tenth of it so the next run does not start short.
  bool room_on_disk() {  // cache_m held
    if (opt.shard_count > 0) return true;
    uint64_t avail = cache.disk_available();
    bool room = avail >= cache.min_free();
    if (!room && !disk_short)
      log.line("ctx3d: cache: " + std::to_string(avail >> 20) + " MiB free on its disk, under the " + std::to_string(cache.min_free() >> 20) +
               " MiB it leaves free ($CTX3D_CACHE_MIN_FREE_GB): results are not stored until there is room");
    disk_short = !room;
    return room;
  }
  bool room_on_disk_locked() {
    std::lock_guard<std::mutex> lk(cache_m);
    return room_on_disk();
  }

  void evict() {
    if (auto removed = cache.evict())
      log.line("ctx3d: cache: evicted " + std::to_string(removed) + " least recently used entries to stay under " +
               std::to_string(cache.max_bytes() >> 20) + " MiB");
    if (opt.shard_count > 0) return;  // other shards' results wait there for the gather
    uint64_t avail = cache.disk_available(), reserve = cache.min_free();
    if (avail >= reserve) return;
    uint64_t left = 0;
    std::size_t removed = cache.free_up(reserve - avail + reserve / 10, &left);
    log.line("ctx3d: cache: " + std::to_string(avail >> 20) + " MiB free on its disk, under the " + std::to_string(reserve >> 20) +
             " MiB it leaves free: evicted " + std::to_string(removed) + " least recently used entries, " + std::to_string(left >> 20) +
             " MiB left" + (cache.disk_available() < reserve ? " (held by other runs, or the disk is full of other files)" : ""));
  }

  void write_index(std::size_t k) {
    auto f = index_file(k);
    fs::create_directories(fs::path(f).parent_path());
    json j = key_components(k);
    j["key"] = runs[k]->key;
    write_file_atomic(f, j.dump(1));
  }

  // User node u has run its item i: the per-scene items it read are one read closer to
  // being dropped (see NodeRun::item_users).
  void item_read(std::size_t u, std::size_t i) {
    if (opt.keep_outputs) return;
    const auto& spec = pn(u).stage->spec;
    std::lock_guard<std::mutex> lk(values_m);
    for (auto& [port, wires] : pn(u).inputs) {
      if (wires.size() != 1) continue;
      auto in = std::find_if(spec.inputs.begin(), spec.inputs.end(), [&](const auto& x) { return x.name == port; });
      if (in == spec.inputs.end() || in->gather) continue;
      auto& src = *runs[wires[0].node];
      auto users = src.item_users.find(wires[0].port);
      if (users == src.item_users.end() || src.released || src.lazy) continue;
      Item* it = nullptr;
      std::size_t at = i, n = 0;
      if (runs[u]->stream_ports.count(port)) {  // the source may still be running
        if (runs[u]->tasks[i].chunked_in.count(port)) continue;  // never held whole
        it = streamed_item(u, port, i, &at);
        n = src.keys.size();
      } else {
        auto& b = src.outputs[wires[0].port];
        if (b.size() != runs[u]->keys.size() || i >= b.size() || (b.size() == 1 && b[0].key.empty())) continue;
        it = &b[i];
        n = b.size();
      }
      if (!it) continue;
      auto& left = src.item_left[wires[0].port];
      if (left.empty()) left.assign(n, users->second);
      if (at >= left.size() || left[at] <= 0 || --left[at] > 0 || !it->data) continue;
      src.dropped[wires[0].port][at] = item_summary(src, wires[0].port, at, *it);
      const bool counted = in_memory(it->data);  // a scene still in its cache entry was never in memory here
      it->data.reset();
      if (counted && src.live > 0) --src.live;
    }
  }

  // The node's values leave memory: no user will read them again.
  void release(std::size_t k) {
    auto& run = *runs[k];
    if (run.released) return;
    if (run.lazy) {
      run.output_summary = lazy_summary(run);
      run.lazy = false;
      run.released = true;
      run.item_leases.clear();
      return;
    }
    std::lock_guard<std::mutex> lk(values_m);
    for (auto& [port, b] : run.outputs)
      for (std::size_t i = 0; i < b.size(); ++i) run.output_summary[port].push_back(item_summary(run, port, i, b[i]));
    run.outputs.clear();
    run.released = true;
    run.live = 0;
    run.item_leases.clear();
  }

  void node_done(std::size_t k) {
    {
      std::lock_guard<std::mutex> lk(m);
      finished.push_back(k);
    }
    cv.notify_all();
  }
  // For streaming (try_stream): a mapped node's scene list is final; its item i is made.
  std::deque<std::size_t> keyed_events;                          // guarded by m
  std::deque<std::pair<std::size_t, std::size_t>> item_events;  // guarded by m
  void node_keyed(std::size_t k) {
    {
      std::lock_guard<std::mutex> lk(m);
      keyed_events.push_back(k);
    }
    cv.notify_all();
  }
  void item_made(std::size_t k, std::size_t i) {
    {
      std::lock_guard<std::mutex> lk(m);
      item_events.emplace_back(k, i);
    }
    cv.notify_all();
  }

  // ---- the three kinds of task ---------------------------------------------------------
  void prepare(Pool& pool, std::size_t k) {
    CpuTracker::Scope cpu_scope(*cpu, k, 0);
    auto& run = *runs[k];
    if (cancel) {
      run.status = Status::NotRun;
      return node_done(k);
    }
    run.start = Clock::now();
    run.status = Status::Running;
    run.active = true;
    if (k == select_k && any_shard() && defer(k, false)) {  // it waits for variants run elsewhere
      run.status = Status::Deferred;
      run.active = false;
      return node_done(k);
    }
    if (k == select_k) {
      try {
        run_select(k);
        run.status = Status::Ran;
      } catch (const Failure& e) {  // a value it passes on cannot be read (a cache entry)
        fail(k, "", e);
        run.status = Status::Failed;
      } catch (const std::exception& e) {
        fail_with(RunError::Kind::Sweep, e.what());
        run.status = Status::Failed;
      }
      run.wall = seconds_since(run.start);
      run.active = false;
      return node_done(k);
    }
    try {
      bool cacheable = stores(k);
      // (A source left to the gather run has no items to plan from.)
      bool left = any_shard() && defer(k, false);
      if (!left) plan_items(k);
      if (left || (any_shard() && defer(k, true))) {
        run.keys.clear();
        run.status = Status::Deferred;
        run.active = false;
        return node_done(k);
      }
      if (run.mapped) {
        key_mapped(k);
        std::size_t hits = 0;
        if (cacheable)
          for (std::size_t i = 0; i < run.tasks.size(); ++i) hits += try_restore_item(k, i, false);
        if (hits > 0 && hits == run.tasks.size()) {
          reuse_mapped(k, false);
          run.status = Status::Reused;
          run.wall = seconds_since(run.start);
          run.active = false;
          write_index(k);
          log.line("ctx3d: " + label(k) + ": reused from cache (" + std::to_string(hits) + " scenes)");
          return node_done(k);
        }
        if (hits > 0)
          log.line("ctx3d: " + label(k) + ": " + std::to_string(hits) + " of " + std::to_string(run.tasks.size()) +
                   " scenes from the cache");
      } else {
        run.key = compute_key(k);
        if (cacheable && (try_restore(k) || (!sharded() && try_restore_parts(k, false)))) {
          run.status = Status::Reused;
          run.wall = seconds_since(run.start);
          run.active = false;
          write_index(k);
          log.line("ctx3d: " + label(k) + ": reused from cache (" +
                   (run.shares ? "the " + std::to_string(run.shares) + " shards' shares" : run.key.substr(0, 12)) + ")");
          return node_done(k);
        }
        run.tasks.resize(1);
      }
    } catch (const std::exception& e) {
      fail(k, "", e);
      run.status = Status::Failed;
      run.active = false;
      return node_done(k);
    }
    if (run.keys.empty()) return finish_node(k);
    run.item_progress.assign(run.keys.size(), 0.0);
    run.left = run.keys.size();
    // A mapped node's items are submitted by the scheduler once its users have had the
    // chance to start streaming from it (and to take its scenes in chunks).
    if (run.mapped) return node_keyed(k);
    for (std::size_t i = 0; i < run.keys.size(); ++i) pool.submit([this, k, i] { item(k, i); }, depth[k]);
  }

  // A --shard run leaves a node to the gather run when it would read scenes this shard
  // does not compute: it gathers (or reads whole) the output of a node that holds only this
  // shard's scenes, or follows a node that was itself left; a --shard-by variant run, the
  // nodes of other shards' variants. `planned`: the node's map is decided (plan_items), so
  // whether it is mapped is known.
  bool defer(std::size_t k, bool planned) {
    auto& run = *runs[k];
    if (other_variant(k)) return true;
    for (auto& [port, wires] : pn(k).inputs)
      for (auto& w : wires) {
        const auto& src = *runs[w.node];
        if (src.status == Status::Deferred) return true;
        if (planned && src.partial && (!run.mapped || is_gather(k, port))) return true;
      }
    return false;
  }

  // Decide the map: one run per scene key of the per-scene inputs, or a single run. Read
  // from the inputs' indexes, so nothing is loaded. A --shard run keeps its own scenes.
  void plan_items(std::size_t k) {
    auto& run = *runs[k];
    std::vector<std::string> keys;
    std::string keys_from;
    bool mapped = false, partial = false;
    for (auto& in : pn(k).stage->spec.inputs) {
      auto wit = pn(k).inputs.find(in.name);
      if (in.gather || wit == pn(k).inputs.end()) continue;
      std::vector<std::string> ks;
      for (auto& w : wit->second) {
        const auto& src = *runs[w.node];
        partial = partial || src.partial;
        if (run.stream_ports.count(in.name)) {  // still running: one item per scene (try_stream)
          ks.insert(ks.end(), src.keys.begin(), src.keys.end());
          continue;
        }
        auto ix = src.index.find(w.port);
        if (ix != src.index.end())
          for (auto& e : ix->second) ks.push_back(e.first);
      }
      if (ks.size() == 1 && ks[0].empty()) continue;
      if (sharded()) {
        auto n = ks.size();
        ks.erase(std::remove_if(ks.begin(), ks.end(),
                                [&](const std::string& s) { return shard_of(s, opt.shard_count) != opt.shard_index; }),
                 ks.end());
        partial = partial || ks.size() < n;
      }
      if (!mapped) {
        keys = ks;
        keys_from = in.name;
        mapped = true;
      } else if (ks != keys) {
        throw Error("inputs '" + keys_from + "' (" + std::to_string(keys.size()) + " scenes) and '" + in.name + "' (" +
                    std::to_string(ks.size()) + " scenes) do not carry the same scenes in the same order");
      }
    }
    run.mapped = mapped;
    run.partial = sharded() && (partial || shard_emit[k]);
    run.keys = mapped ? keys : std::vector<std::string>{""};
    if (mapped && keys.empty() && !run.partial) log.line("ctx3d: warning: " + label(k) + ": its inputs hold no scenes; nothing to do");
  }

  // A hit among a mapped node's scenes that also runs others: its values are read now.
  void load_item(std::size_t k, std::size_t i) {
    auto& t = runs[k]->tasks[i];
    const auto dir = cache.entry_dir(t.key);
    std::shared_ptr<CacheStore::Lease> lease;  // shared by its scene's chunks, if any
    for (auto& [port, items] : t.meta["outputs"].items())
      for (auto& it : items) {
        if (it.contains("chunks")) {  // read part by part by its reader, later
          if (!lease) lease = std::make_shared<CacheStore::Lease>(std::move(t.lease));
          std::vector<std::string> parts;
          for (auto& f : it["chunks"]) parts.push_back(dir + "/" + f.get<std::string>());
          t.out[port].push_back({it["key"], std::make_shared<StoredChunks>(it["type"], parts, "cache entry of node '" + label(k) + "'", lease)});
          continue;
        }
        std::ifstream in(dir + "/" + it["file"].get<std::string>(), std::ios::binary);
        if (!in) throw Error("cache entry " + t.key.substr(0, 12) + " lost its file " + it["file"].get<std::string>());
        t.out[port].push_back({it["key"], load_data(it["type"], in)});
      }
    const json metrics = t.meta.value("metrics", json::object()), infos = t.meta.value("info", json::object());
    for (auto& [scene, m] : metrics.items())
      for (auto& [name, v] : m.items())
        if (v.is_number()) t.metrics.emplace_back(name, v.get<double>());
        else t.metrics.emplace_back(name, std::nan(""));
    for (auto& [scene, m] : infos.items())
      for (auto& [name, v] : m.items()) t.infos.emplace_back(name, v.get<std::string>());
    t.warnings = t.meta.value("warnings", std::vector<std::string>{});
    t.restored = cache.restore_files(t.key, t.meta, tmp_dir);
    cache.mark_used(t.key);
  }

  void item(std::size_t k, std::size_t i) {
    CpuTracker::Scope cpu_scope(*cpu, k, 0);
    auto& run = *runs[k];
    if (!cancel) {
      auto& res = run.tasks[i];
      const auto& key = run.keys[i];
      if (res.hit) {
        try {
          load_item(k, i);
        } catch (const std::exception& e) {
          log.line("ctx3d: warning: " + label(k) + " [" + key + "]: cache entry " + res.key.substr(0, 12) +
                   " is unreadable (" + e.what() + "); recomputing");
          res.out.clear(), res.metrics.clear(), res.infos.clear(), res.warnings.clear(), res.restored.clear();
          res.read_files.clear(), res.digest.clear();
          res.hit = false;
        }
        res.meta = json{{"computed_by", res.meta.value("computed_by", json::object())}};  // for the manifest
        res.lease = CacheStore::Lease();
      }
      if (!res.hit) try {
        RunContext ctx(*this, k, i, res);
        cpu->set_helpers(ctx.threads() - 1);
        auto batches = input_batches(k);
        for (auto& in : pn(k).stage->spec.inputs) {
          if (run.stream_ports.count(in.name)) {
            if (!res.in_ch.count(in.name)) ctx.single[in.name] = stream_input(k, in.name, i);
            continue;
          }
          auto it = batches.find(in.name);
          if (it == batches.end()) continue;
          if (in.gather) {
            for (auto& x : it->second) ctx.gathered[in.name].emplace_back(x.key, x.data);
          } else if (it->second.size() == 1 && it->second[0].key.empty()) {
            ctx.single[in.name] = it->second[0].data;
          } else if (i < it->second.size() && it->second[i].key == key) {
            ctx.single[in.name] = it->second[i].data;
          } else {  // a --shard run maps over some of the input's scenes
            auto x = std::find_if(it->second.begin(), it->second.end(), [&](const Item& y) { return y.key == key; });
            if (x == it->second.end()) throw Error("input '" + in.name + "' holds no scene '" + key + "'");
            ctx.single[in.name] = x->data;
          }
        }
        // A scene a reused writer stored as its chunks is read part by part (next_chunk).
        for (auto it = ctx.single.begin(); it != ctx.single.end();) {
          auto stored = std::dynamic_pointer_cast<const StoredChunks>(it->second);
          if (!stored) {
            ++it;
            continue;
          }
          if (!chunks_readable_input(k, it->first))
            throw Failure(RunError::Kind::Kernel, "input '" + it->first + "' is a scene stored in chunks, and this input takes it whole");
          res.in_parts[it->first] = std::make_shared<TaskResult::PartsIn>();
          res.in_parts[it->first]->stored = stored;
          it = ctx.single.erase(it);
        }
        // Values emitted for later are made now, once for this task.
        for (auto& kv : ctx.single) kv.second = Later::made(kv.second);
        for (auto& kv : ctx.gathered) {
          auto in = std::find_if(pn(k).stage->spec.inputs.begin(), pn(k).stage->spec.inputs.end(),
                                 [&](const PortSpec& p) { return p.name == kv.first; });
          if (in != pn(k).stage->spec.inputs.end() && in->one_by_one) continue;  // made by each(), one at a time
          for (auto& x : kv.second) x.second = Later::made(x.second);
        }
        open_chunks(k, i, res);
        if (stores(k) && room_on_disk_locked())  // no staging that would not be stored
          for (auto& [port, ch] : res.out_ch) {
            auto st = std::make_shared<ChunkStage>();
            st->dir = cache.dir() + "/tmp/chunks." + host_name() + "." + std::to_string(::getpid()) + "." + std::to_string(chunk_seq++);
            res.out_stage[port] = st;
          }
        // The writer's queues close ok once its digest is set; on a failure only after
        // Runner::fail (the catches below), so its reader ends as cancelled, not as failed.
        struct Closer {
          TaskResult& r;
          bool ok = false;
          ~Closer() {
            if (ok)
              for (auto& c : r.out_ch) c.second->close(true);
          }
        } closer{res};
        struct ReaderDone {  // the reader's queues: on success wait for their writers' digests
          TaskResult& r;
          bool ok = true;
          void finish() {
            for (auto& c : r.in_ch) ok = c.second->reader_done() && ok;
            r.in_ch.clear();
          }
          ~ReaderDone() {
            for (auto& c : r.in_ch) c.second->abandon();
          }
        } reader_done{res};
        auto stage = Registry::create(*pn(k).stage);
        auto t0 = Clock::now();
        try {
          stage->run(ctx);
          double dt = seconds_since(t0);
          for (double cur = run.run_s; !run.run_s.compare_exchange_weak(cur, cur + dt);) {
          }
        } catch (const Cancelled&) {
          throw;
        } catch (...) {
          throw stage_failure(std::current_exception());
        }
        // Pin every value to the library whose code made it.
        for (auto& kv : res.out)
          for (auto& it : kv.second) it.data = pin_to_library(it.data, pn(k).stage->plugin);
        stage.reset();
        for (auto& [port, ch] : res.out_ch) {  // a chunked output given whole: one chunk
          auto o = res.out.find(port);
          if (o == res.out.end()) continue;
          for (auto& it : o->second) push_chunk(k, key, res, port, it.data);
          res.out.erase(o);
        }
        for (auto& out : pn(k).stage->spec.outputs) {
          auto ch = res.out_ch.find(out.name);
          if (!out.optional && !out.many && !res.out.count(out.name) && (ch == res.out_ch.end() || ch->second->pushed() == 0))
            throw Failure(RunError::Kind::Contract, "the stage finished without producing its output '" + out.name + "'" +
                        (ch == res.out_ch.end() ? "" : " (it was to give it in chunks: output_chunk)"));
        }
        if (!res.in_ch.empty()) {
          reader_done.finish();
          if (!reader_done.ok) throw Cancelled();  // its writer failed, and says why
          res.key = item_key(k, key);  // its writer's digest is known now
          ++run.chunked;
        }
        if (!res.out_ch.empty() || !res.in_parts.empty()) ++run.chunked;
        res.in_parts.clear();  // (the entry's lease goes with its last value)
        for (auto& f : res.files) {
          auto dst = fs::path(tmp_dir) / f.first;
          std::error_code rc;
          fs::rename(f.second, dst, rc);
          if (rc) throw Failure(RunError::Kind::Output, "cannot rename " + f.second + " to " + dst.string() + ": " + rc.message());
        }
        if (run.mapped) {
          std::set<std::string> seen;
          for (auto& p : res.reads)
            if (seen.insert(p).second) res.read_files.push_back(hash_read(p));
          res.digest = digest_of(res.key, res.read_files);
          closer.ok = true;
          // (An item whose output went in chunks is stored as its chunks, when all were saved.)
          bool parts_saved = true;
          for (auto& [port, ch] : res.out_ch) {
            auto st = res.out_stage.find(port);
            parts_saved = parts_saved && st != res.out_stage.end() && st->second->ok;
          }
          if (stores(k) && parts_saved) {
            std::vector<std::string> files;
            for (auto& f : res.files) files.push_back(f.first);
            store_item(k, i, files);
          }
          res.out_stage.clear();  // stored, or not to be: its staging folder goes now
          spill(k, res);
        }
      } catch (const Cancelled&) {
        close_chunks(res);
      } catch (const std::exception& e) {
        fail(k, key, e);
        close_chunks(res);
      }
      res.out_stage.clear(), res.in_parts.clear();  // (a failed item's parts and entry leases too)
      std::lock_guard<std::mutex> lk(values_m);
      for (auto& kv : res.out)
        for (auto& it : kv.second) run.live += in_memory(it.data);  // a spilled scene is on disk, not here
      run.live_peak = std::max(run.live_peak, run.live);
    }
    item_read(k, i);
    if (--run.left == 0) {
      // A reader of chunks can end before its writer node has (its last scene's queue
      // closes when that scene is written): it ends after the writer (schedule).
      if (chunk_reader.size() > k && chunk_reader[k]) return finish_later(k);
      return finish_node(k);
    }
    if (run.mapped) item_made(k, i);  // (the last item's is its node's end)
  }
  std::vector<char> chunk_reader;       // per node: some input of it may come in chunks
  std::deque<std::size_t> finish_wait;  // guarded by m: readers whose items are done
  std::size_t window_forced = 0;        // guarded by m: held-back items let go with nothing else to run
  void finish_later(std::size_t k) {
    {
      std::lock_guard<std::mutex> lk(m);
      finish_wait.push_back(k);
    }
    cv.notify_all();
  }

  // Chunked wires (RunOptions::chunk_rows), per writer node: output port -> (reader, its
  // port). Decided once (schedule): both ends chunkable, the output's only reader, read
  // one scene per item; both nodes per scene; streaming on; not a --shard run.
  std::vector<std::map<std::string, std::pair<std::size_t, std::string>>> chunk_wires;
  std::vector<std::thread> chunk_threads;  // guarded by m: readers' items (joined by schedule)
  // Spilling (RunOptions::spill), per node: the output ports every reader of which gathers
  // them one by one (PortSpec::one_by_one); decided once (schedule).
  std::vector<std::set<std::string>> spill_ports;
  std::string spill_dir;  // <out>.spill while the run goes
  std::atomic<std::size_t> spill_seq{0};
  std::atomic<std::size_t> chunk_seq{0};  // staging folders of chunks for the cache (push_chunk)
  std::atomic<bool> spill_failed{false};  // a spill file could not be written: hold the rest
  struct SpillFile {  // removed with the last value that can read it
    std::string path;
    ~SpillFile() {
      std::error_code ec;
      fs::remove(path, ec);
    }
  };

  // A computed scene whose every reader gathers it one by one goes to a file in
  // <out>.spill (after the cache has stored it), and its place holds a Later that reads it
  // back when each() gets to it. A gather of many scenes' samples (a training set) then
  // holds one scene at a time, not all of them; the values are the same bits.
  void spill(std::size_t k, TaskResult& res) {
    if (k >= spill_ports.size() || spill_ports[k].empty() || spill_failed) return;
    auto& run = *runs[k];
    for (auto& [port, items] : res.out) {
      if (!spill_ports[k].count(port)) continue;
      for (auto& it : items) {
        if (!it.data || Later::of(it.data)) continue;  // made by its reader anyway
        std::error_code ec;
        fs::create_directories(spill_dir, ec);
        auto file = std::make_shared<SpillFile>();
        file->path = spill_dir + "/" + std::to_string(k) + "-" + std::to_string(spill_seq++) + ".value";
        {
          errno = 0;
          std::ofstream out(file->path, std::ios::binary);
          if (out) it.data->save(out);
          out.close();
          if (!out) {
            // Spilling only saves memory: like a cache that cannot store, it never decides
            // the run. The scene (and every later one) stays in memory.
            const std::string why = errno ? std::strerror(errno) : "write failed";
            if (!spill_failed.exchange(true))
              log.line("ctx3d: warning: cannot write " + file->path + " (" + why +
                       "); scenes waiting for a gather stay in memory from now on");
            return;
          }
        }
        const std::string type = it.data->type_name(), who = "the spill file of node '" + label(k) + "'";
        auto read = [file, type, who]() -> DataPtr { return read_value_file(file->path, type, who, RunError::Kind::Kernel); };
        auto bytes = fs::file_size(file->path, ec);
        run.spilled_bytes += ec ? 0 : bytes;
        ++run.spilled;
        it.data = std::make_shared<Later>(type, read, it.data->summary(), who, nullptr, std::vector<std::string>{},
                                          std::string(), true);
      }
    }
  }

  // Writer k is about to run scene i: where its reader has started streaming and has every
  // other input of scene i, the reader's item starts now on a thread of its own, reading
  // this item's output chunk by chunk as it is written.
  void open_chunks(std::size_t k, std::size_t i, TaskResult& res) {
    if (k >= chunk_wires.size() || chunk_wires[k].empty()) return;
    std::lock_guard<std::mutex> lk(m);
    for (auto& [port, reader] : chunk_wires[k]) {
      const auto& [u, uport] = reader;
      auto& ur = *runs[u];
      if (!ur.streaming || !ur.stream_ports.count(uport) || i >= ur.submitted.size() || ur.submitted[i] ||
          ur.keys[i] != runs[k]->keys[i])
        continue;
      bool ready = true;
      for (auto& [p, wires] : pn(u).inputs) {
        if (p == uport) continue;
        for (auto& w : wires) {
          const auto& sr = *runs[w.node];
          if (sr.done) ready = ready && (sr.status == Status::Ran || sr.status == Status::Reused);
          else ready = ready && ur.stream_ports.count(p) && i < sr.seen.size() && sr.seen[i];
        }
      }
      if (!ready) continue;
      auto ch = std::make_shared<Channel>(2, cancel);
      try {
        chunk_threads.reserve(chunk_threads.size() + 1);  // (a throw here leaves everything as it was)
        ur.submitted[i] = 1;
        ++ur.nsubmitted;
        res.out_ch[port] = ch;
        ur.tasks[i].in_ch[uport] = ch;
        ur.tasks[i].chunked_in.insert(uport);
        chunk_threads.emplace_back([this, u, i] { item(u, i); });
      } catch (const std::exception&) {  // no thread: this scene goes whole
        ur.submitted[i] = 0;
        --ur.nsubmitted;
        res.out_ch.erase(port);
        ur.tasks[i].in_ch.erase(uport);
        ur.tasks[i].chunked_in.erase(uport);
      }
    }
  }

  // A writer's item failed (or was cancelled; Runner::fail has been called): its readers end.
  static void close_chunks(TaskResult& res) {
    for (auto& c : res.out_ch) c.second->close(false);
  }

  // A streamed node's item: its key needs its sources' scene i, made just now.
  void stream_item(std::size_t k, std::size_t i) {
    auto& run = *runs[k];
    if (!cancel) try {
        run.tasks[i].key = item_key(k, run.keys[i]);
        if (stores(k)) try_restore_item(k, i, false);
      } catch (const std::exception& e) {
        fail(k, run.keys[i], e);
      }
    item(k, i);
  }

  void finish_node(std::size_t k) {
    auto& run = *runs[k];
    try {
      if (cancel) {
        for (auto& t : run.tasks)
          for (auto& f : t.files) fs::remove(f.second);
        // Failed when one of its own scenes threw; NotRun when another node's failure cancelled it.
        run.status = node_failed(k) ? Status::Failed : Status::NotRun;
        run.active = false;
        return node_done(k);
      }
      std::set<std::string> read_paths;
      if (run.mapped) run.index.clear();
      std::unique_lock<std::mutex> vl(values_m);  // streamed users read the tasks' values as they move
      for (std::size_t i = 0; i < run.tasks.size(); ++i) {
        auto& t = run.tasks[i];
        const auto& key = run.keys[i];
        for (auto& [port, items] : t.out) {
          auto& b = run.outputs[port];
          for (auto& it : items) {
            b.push_back(it);
            if (run.mapped) run.index[port].emplace_back(it.key, port_digest(t.digest, port, it.key));
          }
        }
        // A scene handed over in chunks keeps its place (an empty value), so the outputs'
        // positions stay those of the tasks (streamed_item, the drop bookkeeping).
        for (auto& [port, ch] : t.out_ch) {
          auto& b = run.outputs[port];
          b.push_back({key, nullptr});
          run.dropped[port][b.size() - 1] = json{{"key", key}, {"type", "?"}, {"summary", "handed over in chunks"}};
          if (run.mapped) run.index[port].emplace_back(key, port_digest(t.digest, port, key));
        }
        t.out.clear();  // run.outputs holds them now; release() must be able to drop the last reference
        if (run.mapped) {
          for (auto& f : t.read_files)
            if (read_paths.insert(f.path).second) run.reads.push_back(f);
          run.origin[key] = t.hit ? t.meta.value("computed_by", json::object()) : json("this run");
          run.files_written.insert(run.files_written.end(), t.restored.begin(), t.restored.end());
        } else {
          for (auto& p : t.reads) read_paths.insert(p);
        }
        for (auto& f : t.files) run.files_written.push_back(f.first);
        for (auto& m : t.metrics) run.metrics[key.empty() ? "_" : key][m.first] = m.second;
        for (auto& m : t.infos) run.infos[key.empty() ? "_" : key][m.first] = m.second;
        for (auto& w : t.warnings) run.warnings.push_back(w);
      }
      vl.unlock();
      for (auto& out : pn(k).stage->spec.outputs) {
        auto b = run.outputs.find(out.name);  // (find: streamed readers look outputs up under values_m)
        if (b == run.outputs.end()) continue;
        std::set<std::string> seen;
        for (auto& it : b->second)
          if (!seen.insert(it.key).second) throw Failure(RunError::Kind::Contract, "output '" + out.name + "' holds scene '" + it.key + "' twice");
      }
      if (run.mapped) {
        if (run.streaming) {
          node_key_mapped(k);
          std::size_t hits = 0;
          for (auto& t : run.tasks) hits += t.hit;
          if (hits > 0)
            log.line("ctx3d: " + label(k) + ": " + std::to_string(hits) + " of " + std::to_string(run.tasks.size()) +
                     " scenes from the cache");
        }
        seal_mapped(k);  // its scenes are stored one by one, as they finish (store_item)
        if (stores(k)) write_index(k);
      } else {
        for (auto& p : read_paths) run.reads.push_back(hash_read(p));
        run.digest = digest_of(run.key, run.reads);
        index_unmapped(k);  // by the node's digest; by content once stored
        // Values emitted for later are not stored: storing would make every one of them now,
        // and a run that reads them again computes the same digest (its read files).
        bool later = false;
        for (auto& t : run.tasks) later = later || t.later;
        if (stores(k) && !later) {
          store(k);
          write_index(k);
        }
      }
      run.status = Status::Ran;
      run.wall = seconds_since(run.start);
      run.active = false;
      if (objective_nodes.count(k)) {
        // A misspelt objective shows in the first variant, not after the last.
        double x = 0;
        const auto& objective = plan.doc.sweep_objective;
        auto problem = objective_value(k, objective_metric(objective), x);
        if (!problem.empty()) fail_with(RunError::Kind::Sweep, sweep_where() + "sweep objective '" + objective + "': " + problem);
      }
      std::ostringstream ss;
      ss << "ctx3d: " << label(k) << ": ran";
      if (!(run.keys.size() == 1 && run.keys[0].empty())) ss << " on " << run.keys.size() << " items";
      ss << " in " << std::fixed << std::setprecision(2) << run.wall << " s";
      log.line(ss.str());
    } catch (const std::exception& e) {
      fail(k, "", e);
      run.status = Status::Failed;
      run.active = false;
    }
    node_done(k);
  }

  // ---- the scheduler -------------------------------------------------------------------
  void schedule() {
    const std::size_t n = plan.nodes.size();
    runs.clear();
    for (std::size_t k = 0; k < n; ++k) runs.emplace_back(new NodeRun);
    find_shard_emitters();
    cpu.reset(new CpuTracker(n));
    std::vector<std::size_t> deps(n, 0);
    std::vector<std::vector<std::size_t>> users(n), sources(n);
    for (std::size_t k = 0; k < n; ++k) {
      std::set<std::size_t> srcs;
      for (auto& kv : pn(k).inputs)
        for (auto& w : kv.second) srcs.insert(w.node);
      deps[k] = srcs.size();
      for (auto s : srcs) users[s].push_back(k), sources[k].push_back(s);
    }
    // Users still to finish per node: at zero its outputs are released (peak memory is
    // then what the running frontier holds, not everything the run ever made).
    // Depth: the longest path from a source (plan.order is topological).
    depth.assign(n, 0);
    for (auto k : plan.order)
      for (auto s : sources[k]) depth[k] = std::max(depth[k], depth[s] + 1);
    // Before depth, what a broadcast waits for: a per-scene node that also reads one whole
    // value (a model) cannot start its scenes until that value is made, so the chain that
    // makes it goes first and the scenes waiting for it are not made (and held) meanwhile.
    // level: the most such broadcast wires on a path down from the node; mapped: whether
    // the node runs per scene, as far as the graph says (plan_items decides for sure).
    std::vector<char> mapped(n, 0);
    // The window: gate[k], the per-scene readers whose progress bounds how far node k may
    // run ahead (only where every reader of k reads it scene by scene over a port that can
    // stream, so a held-back scene never starves a gather); below[k][v]: v depends on k.
    std::vector<std::vector<std::size_t>> gate(n), streamed_from(n);  // streamed_from[u]: sources u can stream
    std::vector<std::vector<char>> below;
    const std::size_t window = opt.window < 0 ? 2 * static_cast<std::size_t>(jobs) : static_cast<std::size_t>(opt.window);
    {
      auto many = [&](std::size_t k, const std::string& port) {
        if (k == select_k || !pn(k).stage) return false;
        for (auto& o : pn(k).stage->spec.outputs)
          if (o.name == port) return o.many;
        return false;
      };
      auto per_scene = [&](std::size_t u, const std::string& port) { return u != select_k && pn(u).stage && !is_gather(u, port); };
      for (auto k : plan.order)
        for (auto& [port, wires] : pn(k).inputs)
          for (auto& w : wires) mapped[k] = mapped[k] || (per_scene(k, port) && (mapped[w.node] || many(w.node, w.port)));
      std::vector<std::size_t> level(n, 0);
      for (auto it = plan.order.rbegin(); it != plan.order.rend(); ++it)
        for (auto& [port, wires] : pn(*it).inputs)
          for (auto& w : wires) {
            bool broadcast = per_scene(*it, port) && mapped[*it] && !mapped[w.node] && !many(w.node, w.port);
            level[w.node] = std::max(level[w.node], level[*it] + (broadcast ? 1 : 0));
          }
      // Then, what a node works towards: the first gather (in plan order) it feeds, so the
      // chains that feed different gathers run one after another, not scene for scene side
      // by side (six classes' training samples would then all wait for their balancing at
      // once); a node that feeds no gather follows its sources.
      std::vector<std::size_t> pos(n, 0), group(n, n);
      for (std::size_t o = 0; o < plan.order.size(); ++o) pos[plan.order[o]] = o;
      for (auto it = plan.order.rbegin(); it != plan.order.rend(); ++it)
        for (auto& [port, wires] : pn(*it).inputs)
          for (auto& w : wires) {
            if (!per_scene(*it, port)) group[w.node] = std::min(group[w.node], pos[*it]);
            group[w.node] = std::min(group[w.node], group[*it]);
          }
      for (auto k : plan.order)
        if (group[k] == n)
          for (auto src : sources[k]) group[k] = std::min(group[k], group[src] == n ? n : group[src]);
      // Only above level 0: chains that make a broadcast value (several classes' training
      // sets, each gathered for its balancing); the rest keeps scene-major order, which
      // keeps both cores busy.
      for (std::size_t k = 0; k < n; ++k)
        depth[k] += level[k] * 1000000000000ull + (level[k] > 0 ? (n - std::min(group[k], n)) * 1000000ull : 0);
      if (window > 0 && opt.stream && !sharded()) {
        below.assign(n, std::vector<char>(n, 0));
        for (auto it = plan.order.rbegin(); it != plan.order.rend(); ++it)
          for (auto u : users[*it]) {
            below[*it][u] = 1;
            for (std::size_t v = 0; v < n; ++v) below[*it][v] = below[*it][v] || below[u][v];
          }
        std::vector<char> whole(n, 0);
        for (std::size_t u = 0; u < n; ++u)
          for (auto& [port, wires] : pn(u).inputs)
            for (auto& w : wires) {
              if (other_variant(u)) continue;  // deferred (--shard-by variant): it never reads
              bool streams = per_scene(u, port) && mapped[u] && mapped[w.node] && wires.size() == 1 && !many(w.node, w.port);
              if (streams && pn(w.node).stage)
                for (auto& o : pn(w.node).stage->spec.outputs) streams = streams && (o.name != w.port || !o.optional);
              if (!streams) whole[w.node] = 1;
              else if (std::find(gate[w.node].begin(), gate[w.node].end(), u) == gate[w.node].end()) gate[w.node].push_back(u);
              if (streams) streamed_from[u].push_back(w.node);
            }
        for (std::size_t k = 0; k < n; ++k)
          if (whole[k] || !mapped[k]) gate[k].clear();
      }
    }
    chunk_wires.assign(n, {});
    chunk_reader.assign(n, 0);
    finish_wait.clear();
    chunk_threads.clear();
    // Not in a --shard run of either kind: a chunked wire's scenes are not stored, and the
    // gather must find every scene a shard computed.
    if (opt.chunk_rows > 0 && opt.stream && !any_shard() && !opt.keep_outputs) {
      std::map<std::pair<std::size_t, std::string>, std::vector<std::pair<std::size_t, std::string>>> readers;
      for (std::size_t u = 0; u < n; ++u)
        for (auto& [port, wires] : pn(u).inputs)
          for (auto& w : wires) readers[{w.node, w.port}].emplace_back(u, wires.size() == 1 ? port : std::string());
      auto chunkable = [](const std::vector<PortSpec>& ports, const std::string& name) {
        for (auto& p : ports)
          if (p.name == name) return p.chunks && !p.gather && !p.many && !p.optional;
        return false;
      };
      for (auto& [src, rs] : readers) {
        auto [k, port] = src;
        if (rs.size() != 1 || rs[0].second.empty() || k == select_k || rs[0].first == select_k || !pn(k).stage ||
            !pn(rs[0].first).stage || !mapped[k] || !mapped[rs[0].first])
          continue;
        if (chunkable(pn(k).stage->spec.outputs, port) && chunkable(pn(rs[0].first).stage->spec.inputs, rs[0].second)) {
          chunk_wires[k][port] = rs[0];
          chunk_reader[rs[0].first] = 1;
        }
      }
    }
    // Ports every reader gathers one by one can wait on disk (spill). Not in a --shard run
    // (its gathers are left to the gather run), nor where every output is kept.
    spill_ports.assign(n, {});
    if (opt.spill && !opt.keep_outputs && !any_shard()) {
      std::map<std::pair<std::size_t, std::string>, bool> one_by_one;
      for (std::size_t u = 0; u < n; ++u)
        for (auto& [port, wires] : pn(u).inputs) {
          bool yes = u != select_k && pn(u).stage;
          if (yes) {
            const auto& ins = pn(u).stage->spec.inputs;
            auto in = std::find_if(ins.begin(), ins.end(), [&](const auto& x) { return x.name == port; });
            yes = in != ins.end() && in->gather && in->one_by_one;
          }
          for (auto& w : wires) {
            auto f = one_by_one.find({w.node, w.port});
            one_by_one[{w.node, w.port}] = (f == one_by_one.end() || f->second) && yes;
          }
        }
      for (auto& [src, yes] : one_by_one)
        if (yes && src.first != select_k && !chunk_wires[src.first].count(src.second)) spill_ports[src.first].insert(src.second);
    }
    std::vector<std::size_t> users_left(n);
    for (std::size_t k = 0; k < n; ++k) users_left[k] = users[k].size();
    // Ports read one scene per item by every user can drop scene by scene (NodeRun::item_users).
    {
      std::map<std::pair<std::size_t, std::string>, int> reads;
      std::set<std::pair<std::size_t, std::string>> whole;
      for (std::size_t u = 0; u < n; ++u)
        for (auto& [port, wires] : pn(u).inputs) {
          if (other_variant(u)) continue;  // deferred: never reads, so it holds nothing back
          bool per_item = u != select_k && pn(u).stage && wires.size() == 1;
          if (per_item) {
            const auto& ins = pn(u).stage->spec.inputs;
            auto in = std::find_if(ins.begin(), ins.end(), [&](const auto& x) { return x.name == port; });
            per_item = in != ins.end() && !in->gather;
          }
          for (auto& w : wires) (per_item ? reads[{w.node, w.port}]++ : (whole.insert({w.node, w.port}), 0));
        }
      for (auto& [src, count] : reads)
        if (!whole.count(src)) runs[src.first]->item_users[src.second] = count;
    }
    auto user_finished = [&](std::size_t u) {
      for (auto s : sources[u])
        if (--users_left[s] == 0 && !opt.keep_outputs) release(s);
    };
    // Peak memory: sample the process RSS while nodes run and charge it to each of them.
    std::atomic<bool> sampling{true};
    std::thread sampler([&] {
      cpu->add_kernel_thread();
      while (sampling) {
        std::size_t rss = current_rss_bytes();
        for (auto& r : runs)
          if (r->active && rss > r->peak_rss) r->peak_rss = rss;
        cpu->sample();
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
    {
      Pool pool(jobs);
      std::size_t done = 0;
      // Streaming (RunOptions::stream), all on this thread under m. A mapped node u starts
      // before its sources have finished when each unfinished source is a mapped node whose
      // scene list is final (keyed) and u reads it one scene per item through a port that
      // holds one value per scene; its item i is submitted once every such source has made
      // its item i. Deeper nodes go first (Pool), so scene i runs down the chain before the
      // next scene is started, and the drop-by-item rule keeps a few scenes in memory.
      std::vector<std::size_t> held_finish;  // from finish_wait: readers waiting for their writers
      // The window: item j of node k may start while each per-scene reader u of k (gate)
      // has been given more than j - window scenes. A reader that cannot start yet has been
      // given none, unless what it waits for (a source it does not read scene by scene)
      // shares an unfinished ancestor with k, k included: holding k back would then hold
      // back what that source needs, for ever. If the pool has nothing left to do with
      // items held back (a longer loop than this sees), they all go (window_forced).
      auto entangled = [&](std::size_t k, std::size_t s) {
        for (std::size_t x = 0; x < n; ++x)
          if (!runs[x]->done && (x == k || below[x][k]) && (x == s || below[x][s])) return true;
        return false;
      };
      auto allowed = [&](std::size_t k, std::size_t j) {
        if (gate.empty() || gate[k].empty() || cancel) return true;
        for (auto u : gate[k]) {
          const auto& ur = *runs[u];
          if (ur.done || ur.no_stream) continue;
          std::size_t given = 0;
          if (ur.streaming) {
            given = ur.nsubmitted;
          } else if (ur.status == Status::Pending) {
            bool stuck = false;
            for (auto s : sources[u]) {
              // (A source it will stream from is no wait once its scene list is known.)
              const auto& sf = streamed_from[u];
              if (s == k || runs[s]->done || (runs[s]->keyed && std::find(sf.begin(), sf.end(), s) != sf.end())) continue;
              stuck = stuck || entangled(k, s);
            }
            if (stuck) continue;
          } else {
            continue;
          }
          if (j >= given + window) return false;
        }
        return true;
      };
      auto launch = [&](std::size_t k, std::size_t j) {
        auto& kr = *runs[k];
        if (kr.streaming) {
          if (kr.submitted[j]) return;
          kr.submitted[j] = 1;
          ++kr.nsubmitted;
          pool.submit([this, k, j] { stream_item(k, j); }, depth[k]);
        } else {
          ++kr.nsubmitted;
          pool.submit([this, k, j] { item(k, j); }, depth[k]);
        }
      };
      auto offer = [&](std::size_t k, std::size_t j) {
        auto& kr = *runs[k];
        if (kr.held_back.empty() && allowed(k, j)) return launch(k, j);
        kr.held_back.push_back(j);
        kr.held_back_peak = std::max(kr.held_back_peak, kr.held_back.size());
      };
      auto release_held = [&](bool force) {
        bool any = false;
        for (std::size_t k = 0; k < n; ++k) {
          auto& q = runs[k]->held_back;
          if (force && !q.empty()) ++window_forced;
          while (!q.empty() && (force || allowed(k, q.front()))) {
            auto j = q.front();
            q.pop_front();
            launch(k, j);
          }
          any = any || !q.empty();
        }
        return any;
      };
      auto submit_item = [&](std::size_t u, std::size_t j) {
        if (runs[u]->submitted[j]) return;
        offer(u, j);
      };
      auto streamed_wires = [&](std::size_t u, std::size_t k) {
        int c = 0;
        for (auto& p : runs[u]->stream_ports) c += pn(u).inputs.at(p)[0].node == k;
        return c;
      };
      auto mark_seen = [&](std::size_t k, std::size_t j) {
        auto& kr = *runs[k];
        if (j >= kr.seen.size() || kr.seen[j]) return;
        kr.seen[j] = 1;
        for (auto u : users[k]) {
          auto& ur = *runs[u];
          if (!ur.streaming || ur.waiting.empty()) continue;
          int c = streamed_wires(u, k);
          if (c > 0 && (ur.waiting[j] -= c) == 0) submit_item(u, j);
        }
      };
      auto try_stream = [&](std::size_t u) {
        auto& ur = *runs[u];
        if (!opt.stream || sharded() || other_variant(u) || u == select_k || !pn(u).stage || ur.streaming || ur.status != Status::Pending ||
            deps[u] == 0)
          return;
        std::set<std::string> ports;
        for (auto& [port, wires] : pn(u).inputs)
          for (auto& w : wires) {
            const auto& sr = *runs[w.node];
            if (sr.done) {
              if (sr.status == Status::Ran || sr.status == Status::Reused) continue;
              return;
            }
            if (!sr.keyed || wires.size() != 1 || is_gather(u, port)) return;
            const auto& outs = pn(w.node).stage->spec.outputs;
            auto o = std::find_if(outs.begin(), outs.end(), [&](const auto& x) { return x.name == w.port; });
            if (o == outs.end() || o->optional || o->many) return;
            ports.insert(port);
          }
        if (ports.empty()) return;
        ur.streaming = true;
        ur.stream_ports = ports;
        ur.start = Clock::now();
        ur.status = Status::Running;
        ur.active = true;
        std::size_t items = 0;
        try {
          plan_items(u);
          items = ur.keys.size();
          for (auto& p : ports)
            if (runs[pn(u).inputs.at(p)[0].node]->keys.size() != items || !ur.mapped || items == 0)
              throw Error("internal: streamed input '" + p + "' does not hold one value per scene");
        } catch (const std::exception&) {
          // Not streamed: prepared once its sources are done, which reports the error then
          // (ending it now could release a source that is still running).
          ur.no_stream = true;
          ur.streaming = false;
          ur.stream_ports.clear();
          ur.status = Status::Pending;
          ur.active = false;
          return;
        }
        ur.tasks.resize(items);
        ur.item_progress.assign(items, 0.0);
        ur.left = items;
        ur.submitted.assign(items, 0);
        ur.waiting.assign(items, 0);
        for (auto& p : ports) {
          const auto& sr = *runs[pn(u).inputs.at(p)[0].node];
          for (std::size_t j = 0; j < items; ++j) ur.waiting[j] += sr.seen[j] ? 0 : 1;
        }
        ur.keyed = true;
        ur.seen.assign(items, 0);
        keyed_events.push_back(u);  // its own users may stream from it; then its ready items go
      };
      for (auto k : plan.order)
        if (deps[k] == 0) pool.submit([this, &pool, k] { prepare(pool, k); }, depth[k]);
      std::unique_lock<std::mutex> lk(m);
      bool holding = false;  // some item is held back (release_held)
      while (done < n) {
        auto event = [this] { return !finished.empty() || !keyed_events.empty() || !item_events.empty() || !finish_wait.empty(); };
        if (!holding) {
          cv.wait(lk, event);
        } else if (!cv.wait_for(lk, std::chrono::milliseconds(50), event)) {
          // Nothing has happened: with nothing queued or running, nothing would open the
          // window (a reader waiting for what the window holds back), so every item goes.
          if (pool.pending() == 0) holding = release_held(true);
          continue;
        }
        for (;;) {
          // Readers of chunks whose items are done end once every node they read is done.
          held_finish.insert(held_finish.end(), finish_wait.begin(), finish_wait.end());
          finish_wait.clear();
          for (auto it = held_finish.begin(); it != held_finish.end();) {
            bool ready = true;
            for (auto src : sources[*it]) ready = ready && runs[src]->done;
            if (!ready) {
              ++it;
              continue;
            }
            auto k = *it;
            it = held_finish.erase(it);
            pool.submit([this, k] { finish_node(k); }, depth[k]);
          }
          if (!keyed_events.empty()) {
            auto k = keyed_events.front();
            keyed_events.pop_front();
            auto& kr = *runs[k];
            if (!kr.keyed) {
              kr.keyed = true;
              kr.seen.assign(kr.keys.size(), 0);
            }
            for (auto u : users[k]) try_stream(u);
            // Its items go now that its users had the chance to stream (or take chunks).
            if (kr.streaming) {
              for (std::size_t j = 0; j < kr.waiting.size(); ++j)
                if (kr.waiting[j] == 0) submit_item(k, j);
            } else {
              for (std::size_t j = 0; j < kr.keys.size(); ++j) offer(k, j);
            }
            continue;
          }
          if (!item_events.empty()) {
            auto [k, j] = item_events.front();
            item_events.pop_front();
            mark_seen(k, j);
            continue;
          }
          if (finished.empty()) {
            holding = release_held(false);  // readers have moved on: held-back items whose window opened go
            break;
          }
          auto k = finished.front();
          finished.pop_front();
          ++done;
          runs[k]->done = true;
          for (std::size_t j = 0; j < runs[k]->seen.size(); ++j) mark_seen(k, j);
          user_finished(k);
          for (auto u : users[k])
            if (--deps[u] == 0) {
              if (runs[u]->streaming) continue;  // started already; it ends by itself
              if (runs[k]->status == Status::Ran || runs[k]->status == Status::Reused) {
                pool.submit([this, &pool, u] { prepare(pool, u); }, depth[u]);
              } else {
                // An upstream node failed: everything below it is not run (or, below a
                // node a --shard run left to the gather run, left too).
                const Status below = runs[k]->status == Status::Deferred ? Status::Deferred : Status::NotRun;
                std::function<void(std::size_t)> skip = [&](std::size_t v) {
                  runs[v]->status = below;
                  runs[v]->done = true;
                  ++done;
                  user_finished(v);
                  for (auto w : users[v])
                    if (--deps[w] == 0 && !runs[w]->streaming) skip(w);
                };
                skip(u);
              }
            } else {
              try_stream(u);  // one of its sources is done; the others may be streaming
            }
        }
      }
      lk.unlock();
      for (auto& t : chunk_threads) t.join();  // (done: every node ended, so no more are made)
      pool.wait_idle();
      cpu->freeze();  // before the pool's threads (and their clocks) end
    }
    sampling = false;
    sampler.join();
    for (std::size_t k = 0; k < n; ++k) runs[k]->cpu_s = cpu->node_cpu(k);
    cpu_total = cpu->total();
  }

  // The sweep's variants, their objective values and the choice, for the manifest (null:
  // the graph has no sweep).
  json sweep_record() const {
    json sw;
    if (opt.variants.size() > 1 || select_k != std::string::npos) {
      std::vector<double> values;
      std::size_t best = best_variant(opt.variants, values);
      sw["objective"] = plan.doc.sweep_objective;
      sw["goal"] = plan.doc.sweep_maximize ? "max" : "min";
      sw["variants"] = json::array();
      for (std::size_t v = 0; v < opt.variants.size(); ++v) {
        auto& var = opt.variants[v];
        json jv;
        jv["name"] = var.name;
        for (auto& st : var.settings) jv["settings"][st.first] = st.second;
        jv["nodes"] = var.nodes;
        if (std::isfinite(values[v])) jv["objective"] = values[v];
        sw["variants"].push_back(jv);
      }
      // A --shard run has seen only some variants: no best of them all.
      if (best != std::string::npos && !any_shard()) sw["best"] = opt.variants[best].name;
      // The choice the nodes after the selection were given: which variant, by what value,
      // and which of its outputs (so a reader can tell the test numbers chose nothing).
      if (select_k != std::string::npos && selected != std::string::npos) {
        json js;
        js["node"] = label(select_k);
        js["variant"] = selected_name;
        js["objective"] = selected_value;
        if (best != std::string::npos)
          for (auto& st : opt.variants[best].settings) js["settings"][st.first] = st.second;
        for (auto& [port, wires] : pn(select_k).inputs)
          if (port != "objective") js["outputs"][port] = label(wires.at(selected).node) + "." + wires.at(selected).port;
        sw["selected"] = js;
      }
    }
    return sw;
  }
};

// ---- RunContext --------------------------------------------------------------------------
RunContext::RunContext(Runner& r, std::size_t node, std::size_t item, TaskResult& res)
    : r_(r), node_(node), item_(item), res_(res) {
  key_ = r.runs[node]->keys[item];
  seed_ = mix_seed(mix_seed(r.plan.doc.seed, r.pn(node).decl.id), key_);
  // Share the cores between the scenes of this node that run at once: with n items still
  // to start (this one included) each gets jobs / min(n, jobs) threads. The last items of
  // a node get more, so a worker that runs out of scenes does not sit idle while the
  // others finish theirs (briefly oversubscribed until they do).
  auto& run = *r.runs[node];
  std::size_t remaining = run.keys.size() - std::min(run.keys.size(), run.started.fetch_add(1));
  threads_ = std::max(1, r.jobs / static_cast<int>(std::max<std::size_t>(1, std::min<std::size_t>(remaining, r.jobs))));
}
const std::string& RunContext::node_id() const { return r_.pn(node_).decl.id; }
uint64_t RunContext::seed() const {
  // The cache key holds the seed only for stages that say they use it.
  const auto& spec = r_.pn(node_).stage->spec;
  if (!spec.seeded)
    throw ContractError("stage " + spec.name + " calls ctx.seed() but its spec does not declare .uses_seed() (without it the cache "
                "key ignores the graph seed and the node id, and another seed would reuse this result)");
  return seed_;
}
DataPtr RunContext::input_data(const std::string& port) const {
  auto it = single.find(port);
  if (it != single.end()) return it->second;
  for (auto& in : r_.pn(node_).stage->spec.inputs)
    if (in.name == port) {
      if (in.gather) throw ContractError("input '" + port + "' gathers every scene: read it with gather(), not input()");
      return nullptr;  // optional and unconnected
    }
  throw ContractError("the stage has no input port '" + port + "'");
}
std::vector<std::pair<std::string, DataPtr>> RunContext::gather_data(const std::string& port) const {
  auto it = gathered.find(port);
  if (it != gathered.end()) {
    auto all = it->second;  // (a gather read one by one holds Laters: read whole, all are made)
    for (auto& x : all) x.second = Later::made(x.second);
    return all;
  }
  for (auto& in : r_.pn(node_).stage->spec.inputs)
    if (in.name == port) {
      if (!in.gather) throw ContractError("input '" + port + "' is per scene: read it with input(), not gather()");
      return {};
    }
  throw ContractError("the stage has no input port '" + port + "'");
}
void RunContext::each_gathered(const std::string& port, const std::function<void(const std::string&, DataPtr)>& fn) const {
  auto it = gathered.find(port);
  if (it == gathered.end()) {
    gather_data(port);  // (the same errors: no such port, a per-scene port)
    return;
  }
  for (auto& x : it->second) fn(x.first, Later::made(x.second));  // made now, let go after fn
}
bool RunContext::connected(const std::string& port) const { return r_.pn(node_).inputs.count(port) > 0; }
const ParamValue& RunContext::param(const std::string& name) const {
  auto& params = r_.pn(node_).params;
  auto it = params.find(name);
  if (it == params.end()) throw ContractError("the stage has no parameter '" + name + "'");
  return it->second;
}
const PortSpec* RunContext::out_port(const std::string& port, bool many) const {
  for (auto& o : r_.pn(node_).stage->spec.outputs)
    if (o.name == port) {
      if (o.many != many)
        throw ContractError("output '" + port + (many ? "' is not a many-output: use output(), not emit()"
                                              : "' is a many-output: use emit(port, key, value)"));
      return &o;
    }
  throw ContractError("the stage has no output port '" + port + "'");
}
void RunContext::output(const std::string& port, DataPtr value) {
  const PortSpec* o = out_port(port, false);
  if (!value) throw ContractError("output '" + port + "' given a null value");
  if (o->type != value->type_name())
    throw ContractError("output '" + port + "' is declared '" + o->type + "' but was given a '" + value->type_name() + "'");
  if (res_.out.count(port)) throw ContractError("output '" + port + "' set twice");
  res_.out[port].push_back({key_, std::move(value)});
}
void RunContext::emit(const std::string& port, const std::string& key, DataPtr value) {
  const PortSpec* o = out_port(port, true);
  if (!key_.empty()) throw ContractError("emit() is for unmapped runs; this run is mapped over scene '" + key_ + "'");
  if (key.empty()) throw ContractError("emit() needs a non-empty key");
  if (!value || o->type != value->type_name())
    throw ContractError("output '" + port + "' is declared '" + o->type + "' but was given a '" +
                (value ? value->type_name() : "null") + "'");
  res_.out[port].push_back({key, std::move(value)});
}
std::string RunContext::output_file(const std::string& relative) {
  fs::path rel(relative);
  if (rel.empty() || rel.is_absolute())
    throw ContractError("output_file('" + relative + "'): give a path relative to the run folder");
  for (auto& part : rel)
    if (part == "..") throw ContractError("output_file('" + relative + "'): '..' is not allowed");
  // A sweep variant's clone ("evaluate@v03") writes under its variant's folder (v03/...),
  // so the variants' files never collide and each variant's results stay together.
  const std::string& id = node_id();
  if (auto at = id.find('@'); at != std::string::npos) rel = fs::path(id.substr(at + 1)) / rel;
  {
    std::lock_guard<std::mutex> lk(r_.files_m);
    if (!r_.claimed_files.insert(rel.lexically_normal().string()).second)
      throw ContractError("output file '" + relative + "' is written twice in this run");
  }
  auto dst = fs::path(r_.tmp_dir) / rel;
  fs::create_directories(dst.parent_path());
  std::string tmp = dst.string() + ".partial";
  res_.files.emplace_back(rel.lexically_normal().string(), tmp);
  return tmp;
}
void RunContext::read_file(const std::string& path) {
  // A stage that is not stored is remade from its inputs alone; --explain and the nodes after
  // it take its digest from its key, which a file it read would change.
  const auto& spec = r_.pn(node_).stage->spec;
  if (!spec.stored)
    throw ContractError("stage " + spec.name + " reads the file " + path + " but its spec says .not_stored(), which is for "
                        "stages remade from their inputs alone");
  res_.reads.push_back(fs::absolute(path).lexically_normal().string());
}
void RunContext::progress(double done, double total) {
  if (r_.cancel) throw Cancelled();
  double frac = total > 0 ? std::min(1.0, std::max(0.0, done / total)) : 0.0;
  auto& run = *r_.runs[node_];
  double overall;
  {
    std::lock_guard<std::mutex> lk(run.m);
    run.item_progress[item_] = frac;
    double s = 0;
    for (double f : run.item_progress) s += f;
    overall = s / static_cast<double>(run.item_progress.size());
  }
  r_.log.progress(node_id(), run.keys.size() > 1 ? "" : key_, overall);
}
void RunContext::log(const std::string& message) {
  r_.log.line("ctx3d: " + node_id() + (key_.empty() ? "" : " [" + key_ + "]") + ": " + message);
}
void RunContext::warn(const std::string& message) {
  res_.warnings.push_back((key_.empty() ? "" : key_ + ": ") + message);
  r_.log.line("ctx3d: warning: " + node_id() + (key_.empty() ? "" : " [" + key_ + "]") + ": " + message);
}
void RunContext::metric(const std::string& name, double value) { res_.metrics.emplace_back(name, value); }
void RunContext::info(const std::string& name, const std::string& value) { res_.infos.emplace_back(name, value); }
std::size_t RunContext::chunk_rows(const std::string& port) const {
  return res_.out_ch.count(port) ? r_.opt.chunk_rows : 0;
}
void RunContext::output_chunk(const std::string& port, DataPtr value) {
  const PortSpec* o = out_port(port, false);
  auto ch = res_.out_ch.find(port);
  if (ch == res_.out_ch.end()) throw ContractError("output_chunk('" + port + "'): this run does not take chunks (check chunk_rows first)");
  if (!value || o->type != value->type_name())
    throw ContractError("output '" + port + "' is declared '" + o->type + "' but was given a '" + (value ? value->type_name() : "null") + "'");
  r_.push_chunk(node_, key_, res_, port, pin_to_library(std::move(value), r_.pn(node_).stage->plugin));
}
bool RunContext::chunked(const std::string& port) const { return res_.in_ch.count(port) > 0 || res_.in_parts.count(port) > 0; }
DataPtr RunContext::next_chunk(const std::string& port) {
  if (auto p = res_.in_parts.find(port); p != res_.in_parts.end()) {  // from a cache entry, part by part
    auto& in = *p->second;
    std::string file;
    {
      std::lock_guard<std::mutex> lk(in.m);
      if (in.next >= in.stored->files.size()) return nullptr;
      file = in.stored->files[in.next++];
    }
    return read_value_file(file, in.stored->type_name(), in.stored->who, RunError::Kind::Cache,
                           " (run again, or with --no-cache)");
  }
  auto ch = res_.in_ch.find(port);
  if (ch == res_.in_ch.end()) throw ContractError("next_chunk('" + port + "'): this input does not come in chunks (check chunked first)");
  return ch->second->pop();
}
bool RunContext::wanted(const std::string& key) const {
  if (key.empty()) return false;
  {
    std::lock_guard<std::mutex> lk(wanted_m);
    res_.wanted_order.emplace(key, static_cast<long long>(res_.wanted_order.size()));
  }
  return !r_.shard_emit[node_] || Runner::shard_of(key, r_.opt.shard_count) == r_.opt.shard_index;
}

// Later: only where every reader takes the port scene by scene (a gather would make every
// scene at once anyway), in a streamed run without --shard (shards record what they emit)
// that hands no outputs back (keep_outputs).
bool RunContext::emits_later(const std::string& port) const {
  const auto& run = *r_.runs[node_];
  return key_.empty() && r_.opt.stream && !r_.sharded() && !r_.opt.keep_outputs && run.item_users.count(port) &&
         out_port(port, true)->many;
}
void RunContext::emit_later(const std::string& port, const std::string& key, std::function<DataPtr()> make,
                            const std::string& summary, const std::vector<std::string>& files, const std::string& recipe) {
  if (!emits_later(port)) return emit(port, key, make());
  const PortSpec* o = out_port(port, true);
  if (key.empty()) throw ContractError("emit_later() needs a non-empty key");
  if (!make) throw ContractError("emit_later('" + port + "', '" + key + "'): no function to make it");
  const auto& node = r_.pn(node_);
  auto who = "node '" + r_.label(node_) + "' (stage " + node.decl.stage + "), scene '" + key + "' (made when first read)";
  std::vector<std::string> from;  // as read_file records them
  for (auto& f : files) {
    from.push_back(fs::absolute(f).lexically_normal().string());
    if (std::find(res_.reads.begin(), res_.reads.end(), from.back()) == res_.reads.end())
      throw ContractError("emit_later('" + port + "', '" + key + "'): file '" + f + "' was not declared with read_file()");
  }
  res_.out[port].push_back({key, std::make_shared<Later>(o->type, std::move(make), summary.empty() ? "made when read" : summary,
                                                         who, node.stage->plugin, std::move(from), recipe)});
  res_.later = true;
  ++r_.runs[node_]->made_later;
}

bool stderr_is_tty() { return ::isatty(2) != 0; }

// One row per sweep variant: its parameter values and every metric its cloned nodes
// reported (unmapped nodes: their "_" metrics), as "node.metric"; the best is marked (the
// variant the selection chose, when the sweep selects). Nodes after the selection are not
// variants' nodes, so no test number appears here.
std::string sweep_table(const Plan& plan, Runner& r, const std::vector<Variant>& variants) {
  std::vector<std::string> params, metrics;
  for (auto& s : variants[0].settings) params.push_back(s.first);
  std::vector<std::map<std::string, double>> values(variants.size());
  for (std::size_t v = 0; v < variants.size(); ++v)
    for (auto& id : variants[v].nodes) {
      std::size_t k = plan.index_of(id);
      if (k == std::string::npos || !r.runs[k]->metrics.contains("_")) continue;
      std::string base = id.substr(0, id.find('@'));
      for (auto& [name, val] : r.runs[k]->metrics["_"].items()) {
        if (!val.is_number()) continue;
        std::string col = base + "." + name;
        if (std::find(metrics.begin(), metrics.end(), col) == metrics.end()) metrics.push_back(col);
        values[v][col] = val.get<double>();
      }
    }
  const std::string& obj = plan.doc.sweep_objective;
  std::vector<double> objective;
  std::size_t best = r.best_variant(variants, objective);
  // The objective first: it is the column the variants were ranked by.
  if (auto it = std::find(metrics.begin(), metrics.end(), obj); it != metrics.end()) std::rotate(metrics.begin(), it, it + 1);
  std::ostringstream o;
  o << "variant";
  for (auto& p : params) o << "," << p;
  for (auto& m : metrics) o << "," << m;
  o << ",best\n";
  o.precision(10);
  for (std::size_t v = 0; v < variants.size(); ++v) {
    o << variants[v].name;
    for (auto& s : variants[v].settings) o << "," << s.second;
    for (auto& m : metrics) {
      o << ",";
      auto it = values[v].find(m);
      if (it != values[v].end()) o << it->second;
    }
    o << "," << (v == best ? "best" : "") << "\n";
  }
  if (!obj.empty() && best == std::string::npos)
    r.log.line("ctx3d: warning: no variant reported the sweep objective '" + obj + "'");
  return o.str();
}

}  // namespace

RunResult run_plan(const Plan& plan, const RunOptions& opt) {
  RunResult result;
  auto refuse = [&result](RunError::Kind kind, std::string msg) {
    result.failure = RunError{kind, "", "", "", std::move(msg)};
    result.error = result.failure->str();
    return result;
  };
  {  // a run may hold one lease (an open file) per reused scene until it has read them
    rlimit rl{};
    if (::getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur < rl.rlim_max) {
      rl.rlim_cur = rl.rlim_max;
      ::setrlimit(RLIMIT_NOFILE, &rl);
    }
  }
  std::ostream& out = opt.log ? *opt.log : std::cerr;
  bool tty = opt.progress == 1 || (opt.progress == -1 && !opt.log && stderr_is_tty());
  Logger log(out, tty);
  Runner r(plan, opt, log);
  r.jobs = opt.jobs > 0 ? opt.jobs : default_jobs();
  r.use_cache = opt.use_cache;
  r.cache = CacheStore(opt.cache_dir.empty() ? default_cache_dir() : opt.cache_dir,
                       opt.cache_max_bytes > 0 ? opt.cache_max_bytes : default_cache_max_bytes(),
                       opt.cache_min_free_bytes > 0 ? opt.cache_min_free_bytes : default_cache_min_free_bytes());
  r.find_select();
  r.find_variants();
  if (opt.shard_count > 0) {
    if (opt.shard_index < 0 || opt.shard_index >= opt.shard_count) {
      return refuse(RunError::Kind::Options,
                    "--shard " + r.shard_name() + ": the shard index runs from 0 to " + std::to_string(opt.shard_count - 1));
    }
    if (opt.shard_by_variant && opt.variants.size() < 2) {
      return refuse(RunError::Kind::Options,
                    "--shard-by variant: the graph '" + plan.doc.name + "' has no <sweep> with two or more variants to share out");
    }
    if (!opt.use_cache) {
      return refuse(RunError::Kind::Options, "--shard needs the cache (its scenes go there for the gather run); drop --no-cache");
    }
  }
  for (auto& n : plan.nodes)
    if (!n.stage) {
      return refuse(RunError::Kind::Plan, "the plan is not valid (node '" + n.decl.id + "' has no stage)");
    }
  // The run is built in <out>.incomplete and renamed to <out> only when it succeeded.
  fs::path outp = fs::absolute(opt.out_dir).lexically_normal();
  std::string final_dir = outp.string();
  r.tmp_dir = final_dir + ".incomplete";
  r.spill_dir = final_dir + ".spill";
  std::error_code ec;
  fs::remove_all(r.tmp_dir, ec);
  fs::remove_all(r.spill_dir, ec);  // (left by a run that was killed)
  fs::create_directories(r.tmp_dir);
  if (r.use_cache) {
    fs::create_directories(r.cache.dir(), ec);
    r.sweep_chunk_stages();
  }
  log.open_file(r.tmp_dir + "/run.log");
  std::string started = now_iso();
  auto t0 = Clock::now();
  log.line("ctx3d: running graph '" + plan.doc.name + "' (" + std::to_string(plan.nodes.size()) + " nodes, " +
           std::to_string(r.jobs) + " jobs) into " + final_dir);
  if (!plan.unused.empty())
    log.line("ctx3d: left out (run=\"if-used\", nothing reads them): " + join(plan.unused, ", "));
  r.schedule();
  fs::remove_all(r.spill_dir, ec);  // (its files go with their values; this catches the rest)
  log.finish();
  bool ok = !r.failed();
  double wall = seconds_since(t0);
  for (auto k : plan.order) {
    if (opt.keep_outputs && r.runs[k]->lazy) {
      try {
        r.ensure_loaded(k);
      } catch (const std::exception& e) {
        if (!r.first_error) r.first_error = RunError{RunError::Kind::Cache, plan.nodes[k].decl.id, plan.nodes[k].decl.stage, "", e.what()};
        ok = false;
      }
    }
    if (opt.keep_outputs) try {
        for (auto& [port, batch] : r.runs[k]->outputs)
          for (auto& it : batch) result.outputs[plan.nodes[k].decl.id][port].emplace_back(it.key, Later::made(it.data));
      } catch (const std::exception& e) {
        auto* f = dynamic_cast<const Failure*>(&e);
        if (!r.first_error)
          r.first_error = RunError{f ? f->kind : RunError::Kind::Kernel, plan.nodes[k].decl.id, plan.nodes[k].decl.stage, "", e.what()};
        ok = false;
      }
    if (r.runs[k]->status == Status::Ran) result.ran.push_back(plan.nodes[k].decl.id);
    if (r.runs[k]->status == Status::Reused) result.reused.push_back(plan.nodes[k].decl.id);
    if (r.runs[k]->status == Status::Deferred) result.deferred.push_back(plan.nodes[k].decl.id);
  }
  // Evict only now: kept outputs are loaded, and this run's own leases go first (another
  // run's leases still protect the entries it may read).
  if (r.use_cache) {
    for (auto& run : r.runs) {
      run->lease = CacheStore::Lease();
      run->item_leases.clear();
      for (auto& t : run->tasks) t.lease = CacheStore::Lease();
    }
    try {
      r.evict();
    } catch (const std::exception& e) {
      log.line(std::string("ctx3d: warning: cache eviction failed: ") + e.what());
    }
  }
  if (ok && r.sharded())
    log.line("ctx3d: shard " + r.shard_name() + ": its scenes are in the cache " + r.cache.dir() + "; " +
             std::to_string(result.deferred.size()) + " nodes left for the gather run (the same command without --shard)");
  if (ok && r.variant_sharded()) {
    std::vector<std::string> mine;
    for (std::size_t v = static_cast<std::size_t>(opt.shard_index); v < opt.variants.size(); v += opt.shard_count)
      mine.push_back(opt.variants[v].name);
    log.line("ctx3d: shard " + r.shard_name() + ": variants " + (mine.empty() ? std::string("(none)") : join(mine, ", ")) +
             " are in the cache " + r.cache.dir() + "; " + std::to_string(result.deferred.size()) +
             " nodes left for the gather run (the same command without --shard)");
  }
  if (ok && !r.any_shard() && (opt.variants.size() > 1 || (r.select_k != std::string::npos && !opt.variants.empty()))) {
    try {
      write_file_atomic(r.tmp_dir + "/sweep.csv", sweep_table(plan, r, opt.variants));
    } catch (const std::exception& e) {
      r.first_error = RunError{RunError::Kind::Output, "", "", "", std::string("cannot write the sweep table: ") + e.what()};
      ok = false;
    }
  }
  try {
    RunFacts facts;
    facts.ok = ok;
    facts.failure = r.first_error;
    facts.started = started;
    facts.wall = wall;
    facts.cpu = r.cpu_total;
    facts.jobs = r.jobs;
    facts.window_released = r.window_forced;
    facts.cache = r.use_cache ? r.cache.dir() : "off";
    if (r.any_shard()) facts.shard = r.shard_name();
    facts.sweep = r.sweep_record();
    write_file_atomic(r.tmp_dir + "/manifest.json", run_manifest(plan, opt, facts, r.runs).dump(2) + "\n");
  } catch (const std::exception& e) {
    if (ok) r.first_error = RunError{RunError::Kind::Output, "", "", "", std::string("cannot write the manifest: ") + e.what()};
    ok = false;
  }
  if (ok) {
    // Replace an earlier run: it is moved away first so no mix of old and new remains.
    std::string previous = final_dir + ".previous";
    fs::remove_all(previous, ec);
    if (fs::exists(final_dir)) fs::rename(final_dir, previous, ec);
    fs::rename(r.tmp_dir, final_dir, ec);
    if (ec) {
      result.out_dir = r.tmp_dir;  // complete, but under its temporary name
      return refuse(RunError::Kind::Output, "cannot rename " + r.tmp_dir + " to " + final_dir + ": " + ec.message());
    }
    fs::remove_all(previous, ec);
    std::ostringstream ss;
    ss << "ctx3d: done in " << std::fixed << std::setprecision(2) << wall << " s; results in " << final_dir;
    log.line(ss.str());
    result.ok = true;
    result.out_dir = final_dir;
  } else {
    std::string failed = final_dir + ".failed";
    fs::remove_all(failed, ec);
    fs::rename(r.tmp_dir, failed, ec);
    if (!r.first_error) r.first_error = RunError{RunError::Kind::Kernel, "", "", "", "the run failed"};
    log.line("ctx3d: error: " + r.first_error->str());
    log.line("ctx3d: the run failed; its log and manifest are in " + failed);
    result.failure = r.first_error;
    result.error = r.first_error->str();
    result.out_dir = failed;
  }
  return result;
}

std::vector<std::string> explain_plan(const Plan& plan, const RunOptions& opt) {
  std::ostringstream sink;
  Logger log(sink, false);
  Runner r(plan, opt, log);
  r.jobs = 1;
  r.use_cache = opt.use_cache;
  r.cache = CacheStore(opt.cache_dir.empty() ? default_cache_dir() : opt.cache_dir, default_cache_max_bytes());
  r.tmp_dir = (fs::temp_directory_path() / ("ctx3d-explain-" + std::to_string(::getpid()))).string();
  fs::create_directories(r.tmp_dir);
  for (std::size_t k = 0; k < plan.nodes.size(); ++k) r.runs.emplace_back(new NodeRun);
  r.find_select();
  r.find_variants();
  r.find_shard_emitters();
  std::vector<std::string> lines;
  std::vector<bool> will_run(plan.nodes.size(), false);
  for (auto k : plan.order) {
    auto& n = plan.nodes[k];
    std::string why;
    std::vector<std::string> running_up;
    for (auto& kv : n.inputs)
      for (auto& w : kv.second)
        if (will_run[w.node]) running_up.push_back(plan.nodes[w.node].decl.id);
    if (r.any_shard() && r.defer(k, false)) {  // as prepare decides it, before the map
      r.runs[k]->status = Status::Deferred;
      lines.push_back(n.decl.id + " (" + n.decl.stage + "): deferred: " +
                      (r.other_variant(k)        ? "another shard's variant"
                       : r.variant_sharded()     ? "it needs other shards' variants"
                                                 : "it needs other shards' scenes") +
                      " (the run without --shard does it)");
      continue;
    }
    if (k == r.select_k) {
      // Cheap and never cached: chosen again from the variants' (restored) metrics, so
      // what comes after it is reused when the same variant wins.
      const std::string obj = n.params.at("objective").text();
      if (!running_up.empty()) {
        why = "run: selects the best variant by " + obj + " once the variants have run";
        will_run[k] = true;
      } else {
        try {
          r.run_select(k);
          why = "select: " + r.selected_name + " by " + obj + " (every variant reused)";
        } catch (const std::exception& e) {
          why = std::string("run: ") + e.what();
          will_run[k] = true;
        }
      }
      lines.push_back(n.decl.id + " (" + n.decl.stage + "): " + why);
      continue;
    }
    bool left_for_gather = false;
    if (r.sharded()) {  // what a --shard run leaves to the gather once its map is known
      try {
        r.plan_items(k);
        left_for_gather = r.defer(k, true);
      } catch (const std::exception&) {
      }
    }
    if (left_for_gather) {
      r.runs[k]->status = Status::Deferred;
      why = "deferred: it needs other shards' scenes (the run without --shard does it)";
    } else if (!opt.use_cache) {
      why = "run: the cache is off (--no-cache)";
    } else if (!n.stage->spec.cacheable) {
      why = "run: stage " + n.stage->spec.name + " is not cacheable";
    } else if (!n.stage->spec.stored) {
      // Remade from its inputs every run. It reads no files, so its scenes' digests are
      // their keys, and the nodes after it are probed as the run will find them.
      why = "run: stage " + n.stage->spec.name + " is remade from its inputs (its outputs are not stored)";
      if (running_up.empty()) try {
          r.plan_items(k);
          if (r.runs[k]->mapped) {
            r.key_mapped(k);
            auto& run = *r.runs[k];
            for (auto& t : run.tasks) t.digest = r.digest_of(t.key, {});
            for (auto& o : n.stage->spec.outputs)
              for (std::size_t i = 0; i < run.keys.size(); ++i)
                run.index[o.name].emplace_back(run.keys[i], r.port_digest(run.tasks[i].digest, o.name, run.keys[i]));
            r.seal_mapped(k);
          } else {  // one value per port, indexed as the run indexes it (index_unmapped)
            auto& run = *r.runs[k];
            run.key = r.compute_key(k);
            run.digest = r.digest_of(run.key, {});
            run.index.clear();
            for (auto& o : n.stage->spec.outputs) run.index[o.name].emplace_back("", r.port_digest(run.digest, o.name, ""));
          }
          why = "remake: from its inputs, which are reused (stage " + n.stage->spec.name + " is not stored)";
        } catch (const std::exception& e) {
          why = std::string("run (and fail): ") + e.what();
        }
    } else if (!running_up.empty()) {
      std::sort(running_up.begin(), running_up.end());
      running_up.erase(std::unique(running_up.begin(), running_up.end()), running_up.end());
      why = "run: upstream " + join(running_up, ", ") + " will run";
    } else {
      std::size_t hits = 0, items = 0;
      bool reused = false;
      try {
        r.plan_items(k);
        if (r.runs[k]->mapped) {
          r.key_mapped(k);
          items = r.runs[k]->tasks.size();
          for (std::size_t i = 0; i < items; ++i) hits += r.try_restore_item(k, i, true);
          if (hits > 0 && hits == items) {
            r.reuse_mapped(k, true);
            reused = true;
            why = "reuse: the cache entries of its " + std::to_string(items) + " scenes";
          }
        } else {
          r.runs[k]->key = r.compute_key(k);
          if (r.try_restore(k, true)) {
            reused = true;
            why = "reuse: cache entry " + r.runs[k]->key.substr(0, 12);
          } else if (!r.sharded() && r.try_restore_parts(k, true)) {
            reused = true;
            why = "reuse: the shares of " + std::to_string(r.runs[k]->shares) + " --shard runs";
          }
        }
      } catch (const std::exception& e) {
        why = std::string("run (and fail): ") + e.what();
      }
      std::size_t refused = 0;
      if (r.runs[k]->mapped)
        for (auto& t : r.runs[k]->tasks) refused += t.chunks_refused;
      if (reused || !why.empty()) {
      } else if (refused > 0) {
        why = "run: " + std::to_string(refused) + " of its " + std::to_string(items) +
              " scenes are stored in chunks and a reader takes them whole (this run stores them whole)";
      } else if (hits > 0) {
        why = "run: " + std::to_string(items - hits) + " of its " + std::to_string(items) +
              " scenes are not in the cache (the others are reused)";
      } else {
        // Say what changed since the last run of this node.
        json now = r.key_components(k), before;
        std::ifstream in(r.index_file(k));
        if (!in) {
          why = "run: no earlier run of this node in the cache";
        } else {
          try {
            in >> before;
          } catch (...) {
          }
          std::vector<std::string> changes;
          if (before.value("stage", "") != now.value("stage", "")) changes.push_back("stage version changed");
          if (before.value("plugin", "") != now.value("plugin", "")) changes.push_back("plugin library changed");
          if (before.value("seed", 0ull) != now.value("seed", 0ull)) changes.push_back("graph seed changed");
          for (auto& [p, v] : now["params"].items()) {
            auto old = before.contains("params") && before["params"].contains(p) ? before["params"][p].get<std::string>() : "(unset)";
            if (old != v.get<std::string>()) changes.push_back("parameter '" + p + "' changed (" + old + " -> " + v.get<std::string>() + ")");
          }
          if (before.value("inputs", json::object()) != now.value("inputs", json::object())) changes.push_back("an input changed");
          if (changes.empty()) changes.push_back("a file it reads changed, or its cache entry is gone");
          why = "run: " + join(changes, "; ");
        }
      }
    }
    will_run[k] = why.rfind("run", 0) == 0;
    lines.push_back(n.decl.id + " (" + n.decl.stage + "): " + why);
  }
  std::error_code ec;
  fs::remove_all(r.tmp_dir, ec);
  for (auto& id : plan.unused) lines.push_back(id + ": left out (run=\"if-used\" and no node reads it)");
  return lines;
}

}  // namespace ctx3d
