// ctx3d kernel (internal) — a node's state during a run (NodeRun) and one item's result
// (TaskResult): what the scheduler (run.cpp) updates and the run recorder (recorder.cpp)
// reads to write the manifest.
#pragma once

#include <cxxabi.h>

#include <atomic>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cache.hpp"
#include "ctx3d/kernel/registry.hpp"
#include "ctx3d/kernel/run.hpp"
#include "exec.hpp"

namespace ctx3d::detail {

using json = nlohmann::json;

// An error whose kind is known where the kernel throws it; the scheduler files it under
// that kind (anything else a node's task throws is RunError::Kind::Kernel).
struct Failure : Error {
  Failure(RunError::Kind k, const std::string& what) : Error(what), kind(k) {}
  RunError::Kind kind;
};

// What a stage threw, copied out now (the exception object belongs to the plugin) and
// classed: a ctx3d::Error is the stage's report of bad input; a ContractError is the
// Context refusing a use against the stage's declaration; anything else is a crash, named
// by its C++ type so a bug report says what was thrown.
inline Failure stage_failure(std::exception_ptr p) {
  try {
    std::rethrow_exception(p);
  } catch (const Failure& f) {
    return f;  // the kernel's own (a spilled or cached value the stage read back), already classed
  } catch (const ContractError& e) {
    return Failure(RunError::Kind::Contract, e.what());
  } catch (const Error& e) {
    return Failure(RunError::Kind::Stage, e.what());
  } catch (const std::exception& e) {
    int status = 0;
    char* name = abi::__cxa_demangle(typeid(e).name(), nullptr, nullptr, &status);
    std::string type = status == 0 && name ? name : typeid(e).name();
    std::free(name);
    return Failure(RunError::Kind::Crash, "the stage threw " + type + ": " + e.what());
  } catch (...) {
    return Failure(RunError::Kind::Crash, "the stage threw an exception that is not a std::exception");
  }
}


struct Item {
  std::string key;
  DataPtr data;
};

// A value emitted for later (Context::emit_later): made when a reader's task first needs
// it (Runner::item, make_now), pinned to the library whose code makes it. Saving one (the
// cache) makes it too.
class Later final : public Data {
 public:
  Later(std::string type, std::function<DataPtr()> make, std::string summary, std::string who,
        std::shared_ptr<LoadedPlugin> lib, std::vector<std::string> files, std::string recipe, bool stored = false)
      : files(std::move(files)), recipe(std::move(recipe)), stored(stored), lib_(std::move(lib)), type_(std::move(type)),
        make_(std::move(make)), summary_(std::move(summary)), who_(std::move(who)) {}
  static const Later* of(const DataPtr& d) { return dynamic_cast<const Later*>(d.get()); }
  const std::vector<std::string> files;  // what it is made from (Runner::index_unmapped)
  const std::string recipe;
  const bool stored;  // a reused node's scene, read from its cache entry (Runner::ensure_loaded)
  const char* type_name() const override { return type_.c_str(); }
  void save(std::ostream& out) const override { make()->save(out); }
  std::string summary() const override { return summary_; }
  DataPtr make() const {
    DataPtr v;
    try {
      v = make_();
    } catch (const Failure&) {
      throw;  // the kernel's own, already saying where (a cache entry that cannot be read)
    } catch (...) {
      // The emitting stage's code threw: classed as if run() had (the message copied: the
      // exception is the plugin's).
      auto f = stage_failure(std::current_exception());
      throw Failure(f.kind, who_ + ": " + f.what());
    }
    if (!v || type_ != v->type_name())
      throw Failure(stored ? RunError::Kind::Cache : RunError::Kind::Contract,
                    who_ + ": made a '" + std::string(v ? v->type_name() : "null") + "', not the '" + type_ + "' it emitted");
    return pin_to_library(std::move(v), lib_);
  }
  // A Later is made; anything else is itself.
  static DataPtr made(DataPtr d) {
    if (auto l = of(d)) return l->make();
    return d;
  }

 private:
  std::shared_ptr<LoadedPlugin> lib_;  // first: it outlives make_ (the plugin's code)
  std::string type_;
  std::function<DataPtr()> make_;
  std::string summary_, who_;
};
using Batch = std::vector<Item>;

// A scene a chunked writer stored in the cache as its chunks (one file each, in order):
// never whole, so only a chunkable input reads it, part by part (RunContext::next_chunk).
// It holds its entry against eviction for as long as someone may read it.
class StoredChunks final : public Data {
 public:
  StoredChunks(std::string type, std::vector<std::string> files, std::string who, std::shared_ptr<CacheStore::Lease> lease)
      : files(std::move(files)), who(std::move(who)), type_(std::move(type)), lease_(std::move(lease)) {}
  static const StoredChunks* of(const DataPtr& d) { return dynamic_cast<const StoredChunks*>(d.get()); }
  const std::vector<std::string> files;  // absolute, in the writer's order
  const std::string who;                 // the entry, for messages
  const char* type_name() const override { return type_.c_str(); }
  void save(std::ostream&) const override {
    throw Failure(RunError::Kind::Kernel, who + " holds its scene in chunks; only a chunkable input can read it");
  }
  std::string summary() const override { return "in " + std::to_string(files.size()) + " chunks (cached)"; }

 private:
  std::string type_;
  std::shared_ptr<CacheStore::Lease> lease_;
};

// A chunked output's parts as they go by, saved for its cache entry (Runner::push_chunk);
// whatever is not published goes with it.
struct ChunkStage {
  std::string dir;
  std::vector<std::string> files;  // names in dir, in order
  std::string type;
  uint64_t bytes = 0;
  bool ok = true;  // false: too big, or a write failed (the scene is not stored)
  ~ChunkStage() {
    std::error_code ec;
    if (!dir.empty()) std::filesystem::remove_all(dir, ec);
  }
};

struct TaskResult {
  std::map<std::string, std::vector<Item>> out;
  bool later = false;  // some of out are Later values (Context::emit_later): not stored
  // Chunked wires of this item: output port -> the queue to its reader; input port -> the
  // queue from its writer.
  std::map<std::string, std::shared_ptr<Channel>> out_ch, in_ch;
  std::set<std::string> chunked_in;  // input ports that came in chunks (item_read: nothing to drop)
  // Chunks read from a cache entry (a reused writer's StoredChunks): input port -> the
  // entry and the next part; and a chunked output's parts saved for this item's entry.
  struct PartsIn {
    std::shared_ptr<const StoredChunks> stored;
    std::size_t next = 0;  // guarded by m (a stage may call next_chunk from its helper threads)
    std::mutex m;
  };
  std::map<std::string, std::shared_ptr<PartsIn>> in_parts;
  std::map<std::string, std::shared_ptr<ChunkStage>> out_stage;
  std::vector<std::string> reads;
  std::vector<std::pair<std::string, std::string>> files;  // relative, temporary path
  std::vector<std::pair<std::string, double>> metrics;
  std::vector<std::pair<std::string, std::string>> infos;
  std::vector<std::string> warnings;
  // A mapped node's item: its cache key, and its digest once computed or restored.
  std::string key, digest;
  bool hit = false;                    // restored from its item entry, not run
  bool chunks_refused = false;         // its entry holds it in chunks, and some reader takes it whole
  json meta;                           // a hit: the entry's meta.json
  CacheStore::Lease lease;             // a hit: held against eviction while the run may read it
  std::vector<FileRead> read_files;    // hashed files it read
  std::vector<std::string> restored;   // a hit: the files it wrote, copied back (relative)
  // Context::wanted's calls in order: key -> its place among every item the stage would
  // emit (a --shard run's share keeps them, so a gather can merge the shares in order).
  std::map<std::string, long long> wanted_order;
};

// Deferred: a --shard run leaves the node to the gather run (it needs other shards' items).
enum class Status { Pending, Running, Ran, Reused, Failed, NotRun, Deferred };
inline const char* status_name(Status s) {
  switch (s) {
    case Status::Pending: return "pending";
    case Status::Running: return "running";
    case Status::Ran: return "ran";
    case Status::Reused: return "reused";
    case Status::Failed: return "failed";
    case Status::NotRun: return "not run";
    case Status::Deferred: return "deferred";
  }
  return "?";
}

struct NodeRun {
  Status status = Status::Pending;
  std::map<std::string, Batch> outputs;
  // Once every user of the node has finished, its outputs are dropped (unless the run keeps
  // them); what the manifest says of them is kept here.
  bool released = false;
  json output_summary = json::object();
  // Item by item, sooner: a port whose every user reads it one scene per item (no gather,
  // one wire) drops scene i once each of those users has run its item i, so a chain of
  // per-scene nodes (features -> join -> predict) holds about one copy of the scenes'
  // samples, not one per node. item_users: such reads per port (absent: the port is kept
  // whole until release); item_left: reads still to come per item; dropped: the manifest's
  // summary of a dropped item. Guarded by Runner::values_m.
  std::map<std::string, int> item_users;
  std::map<std::string, std::vector<int>> item_left;
  std::map<std::string, std::map<std::size_t, json>> dropped;
  // A cache hit is restored lazily: its values are read from lazy_dir only when a node that
  // runs needs them, so a hit whose users are all hits costs no memory and no reading.
  bool lazy = false, loaded = false;  // loaded: a cache hit's values were read
  std::string lazy_dir;
  json lazy_outputs;
  CacheStore::Lease lease;  // holds the entry against eviction by other runs while this one may read it
  std::mutex load_m;
  std::string key, digest;
  Clock::time_point start;
  double wall = 0;
  std::atomic<double> run_s{0};  // time inside Stage::run, summed over items
  double cpu_s = 0;              // CPU time for the node (CpuTracker), set when the pool is idle
  std::atomic<std::size_t> peak_rss{0};
  std::atomic<bool> active{false};
  std::vector<FileRead> reads;
  std::vector<std::string> files_written;
  json metrics = json::object(), infos = json::object();
  std::vector<std::string> warnings;
  // mapping
  // A mapped node (one run per scene) is cached item by item: each scene's outputs are an
  // entry of their own, keyed by that scene's inputs only, so a run that adds scenes
  // computes only the new ones and the shards of a --shard run fill one shared cache that a
  // later run gathers from.
  bool mapped = false;
  bool partial = false;  // --shard: holds only this shard's scenes (mapped) or follows such a node
  // What the node's outputs hold without loading them: port -> (scene key, item digest),
  // in output order. Item keys of mapped users derive from it.
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> index;
  std::vector<CacheStore::Lease> item_leases;  // a fully reused mapped node: its items' entries
  json origin = json::object();                // scene key -> who computed it (manifest)
  json computed_by;                            // an unmapped node reused: who stored it (manifest)
  std::size_t shares = 0;                      // reused from this many --shard runs' shares (try_restore_parts)
  std::vector<std::string> keys;  // scene keys of the items ("" for a single run)
  std::vector<TaskResult> tasks;
  std::atomic<std::size_t> left{0};
  std::atomic<std::size_t> started{0};  // items that have begun (threads per item)
  std::mutex m;
  std::vector<double> item_progress;
  // Streaming (Runner::try_stream; RunOptions::stream): the node started before each of its
  // per-scene sources had finished; stream_ports are the ports read from such a source,
  // whose scene i is taken from that source's task i as soon as it is made. waiting: per
  // item, source items still to come; submitted: per item. keyed: a mapped node whose
  // scene list is final and whose items are submitted (it may feed streaming users); done:
  // the scheduler has seen it finish; seen: per item, the scheduler has seen it made.
  // These six are the scheduler thread's (Runner::m).
  bool streaming = false, keyed = false, done = false;
  std::set<std::string> stream_ports;
  std::vector<int> waiting;
  std::vector<char> submitted, seen;
  // The window (RunOptions::window; Runner::allowed): items held back until the node's
  // per-scene readers catch up, in scene order; submitted counts its submitted items.
  std::deque<std::size_t> held_back;
  std::size_t nsubmitted = 0, held_back_peak = 0;
  bool no_stream = false;  // tried to stream and could not: prepared once its sources are done
  // Items of the node's outputs in memory now, and at most (Runner::values_m).
  std::size_t live = 0, live_peak = 0;
  std::atomic<std::size_t> chunked{0};  // items whose input or output went in chunks
  std::atomic<std::size_t> made_later{0};  // values emitted for later (Context::emit_later)
  std::atomic<std::size_t> spilled{0};           // scenes written to disk for a one-by-one gather (Runner::spill)
  std::atomic<std::uint64_t> spilled_bytes{0};
  std::atomic<std::size_t> read_when_needed{0};  // a reused node's scenes read by the task that needs each (ensure_loaded)
};

}  // namespace ctx3d::detail
