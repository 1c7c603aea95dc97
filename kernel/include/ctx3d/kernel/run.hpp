// ctx3d kernel — running a validated plan: scheduling, per-scene mapping, caching,
// the run folder and its manifest.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "ctx3d/kernel/graph.hpp"

namespace ctx3d {

struct RunOptions {
  std::string out_dir = "ctx3d-run";
  int jobs = 0;                 // 0: all cores
  std::string cache_dir;        // "" : default (CTX3D_CACHE or ~/.cache/ctx3d)
  bool use_cache = true;
  int progress = -1;            // -1 auto (bars on a terminal), 0 plain lines, 1 bars
  std::ostream* log = nullptr;  // where messages go (default std::cerr)
  std::string command_line;     // recorded in the manifest
  Overrides overrides;          // recorded in the manifest
  bool keep_outputs = false;    // return every node's outputs in RunResult (tests, embedding)
  std::vector<Variant> variants;  // from expand_sweep: written as sweep.csv with the best marked
  uint64_t cache_max_bytes = 0;   // 0: default ($CTX3D_CACHE_MAX_GB, else 20 GiB); LRU eviction above it
  // What the cache leaves free on its disk: short of it a run stores nothing more, and
  // evicts after it ends (docs/architecture.md).
  uint64_t cache_min_free_bytes = 0;  // 0: default ($CTX3D_CACHE_MIN_FREE_GB, else 5 GiB)
  // --shard I/N: compute only the scenes of mapped nodes whose key hashes to shard I (of N)
  // into the cache; nodes that need other shards' scenes are left ("deferred") to a later
  // run without --shard, which gathers every shard's scenes from the shared cache.
  int shard_index = 0, shard_count = 0;  // shard_count 0: not sharded
  // --shard-by variant: shard a sweep's variants instead of the scenes. Shard I computes
  // the nodes cloned for variants I, I+N, I+2N, ... whole (and what they read, shared nodes
  // included, reusing what an earlier --shard run by scenes stored); the other variants'
  // nodes and what follows the selection are left to the gather run.
  bool shard_by_variant = false;
  // Stream scenes through chains of per-scene nodes: a mapped node starts its scene i as
  // soon as the scene i of each per-scene input is made, instead of after every scene of
  // the node before it, so a chain holds a few scenes at a time, not all of them. Results
  // are the same either way (false: node after node, for comparison).
  bool stream = true;
  // --window N: how many scenes a streamed chain may run ahead of a per-scene reader that
  // cannot start yet (waiting for a model, say): each node of the chain holds at most about
  // N scenes the reader has not taken, however many scenes there are. -1: 2 x jobs; 0: no
  // limit. Order only: results are the same for every N.
  int window = -1;
  // --chunks N: where a per-scene output and its one reader are both chunkable, the value
  // goes from writer to reader in chunks of about N rows through a bounded queue while both
  // run, and is never held whole (nor cached: neither end's scene is stored). 0: off.
  std::size_t chunk_rows = 0;
  // Where every reader of a per-scene output gathers it one scene at a time
  // (StageSpec::gathered_one_by_one: a training set's balancing), each computed scene
  // waits in a file in <out>.spill instead of memory and is read back when the reader gets
  // to it, so such a gather holds one scene at a time. Results are the same bits either
  // way (false: --no-spill, every scene held).
  bool spill = true;
};

// Why a run failed, as a value: what kind of failure, where, and the message. Callers
// (the CLI, tests, a program embedding the kernel) branch on `kind`, never on the text.
struct RunError {
  enum class Kind {
    Options,   // the run options cannot be honoured (a --shard index out of range, ...): nothing ran
    Plan,      // the plan cannot be run (a node without a stage)
    Stage,     // a stage reported bad input or bad data (it threw ctx3d::Error)
    Crash,     // a stage threw something else (std::bad_alloc, a library's exception): a bug or a resource
    Contract,  // a stage broke its declaration (no value for an output, a value of another type, an
               // undeclared port or parameter, ctx.seed() without uses_seed())
    Cache,     // a cache entry the run needs cannot be read
    Sweep,     // the sweep's objective cannot choose a variant
    Output,    // the run folder, the sweep table or the manifest cannot be written
    Kernel,    // the kernel could not carry a node out otherwise (a file it read became unreadable)
  };
  Kind kind = Kind::Kernel;
  std::string node, stage, scene;  // "" where it does not apply (scene: a mapped node's item)
  std::string message;             // the stage's (or the system's) own words
  // One line, as the CLI prints it: "node 'n' (stage s) failed on scene 'k': message".
  CTX3D_API std::string str() const;
};
CTX3D_API const char* to_string(RunError::Kind k);

struct RunResult {
  bool ok = false;
  std::optional<RunError> failure;  // the first failure (when !ok)
  std::string error;                // failure->str(): node, stage, scene and message
  std::string out_dir;  // where the results are (or the .failed folder)
  std::vector<std::string> ran, reused;  // node ids
  std::vector<std::string> deferred;     // --shard: nodes left to the gather run
  // With keep_outputs: node id -> port -> (key, value). Values keep their plugin loaded.
  std::map<std::string, std::map<std::string, std::vector<std::pair<std::string, DataPtr>>>> outputs;
};

CTX3D_API RunResult run_plan(const Plan& plan, const RunOptions& opt);

// For each node in order: whether it would run or be reused, and why.
CTX3D_API std::vector<std::string> explain_plan(const Plan& plan, const RunOptions& opt);

CTX3D_API std::string default_cache_dir();
CTX3D_API uint64_t default_cache_max_bytes();
CTX3D_API int default_jobs();

}  // namespace ctx3d
