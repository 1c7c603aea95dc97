// ctx3d kernel (internal) — the run recorder: what a run did, written as manifest.json.
// It reads the plan, the options and each node's NodeRun once the run is over; it
// schedules nothing, and knows nothing of how the cache lays entries out. The scheduler
// (run.cpp) hands it what only it knows as RunFacts.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ctx3d/kernel/graph.hpp"
#include "ctx3d/kernel/run.hpp"
#include "node_run.hpp"

namespace ctx3d::detail {

// The run as a whole, as the scheduler saw it.
struct RunFacts {
  bool ok = false;
  std::optional<RunError> failure;
  std::string started;       // ISO time
  double wall = 0, cpu = 0;  // cpu: every thread's CPU time while the nodes ran (the kernel's too)
  int jobs = 1;
  std::size_t window_released = 0;  // nodes whose held-back items went with nothing else to run
  std::string cache;                // the cache folder, or "off"
  std::string shard;                // "I/N" of a --shard run, "" otherwise
  json sweep;                       // the sweep's variants and choice (null: no sweep)
};

// manifest.json: the run, the graph and its sources, the plugins, and one record per node.
json run_manifest(const Plan& plan, const RunOptions& opt, const RunFacts& facts,
                  const std::vector<std::unique_ptr<NodeRun>>& runs);

// What the manifest says of a node's outputs: of a lazily restored cache hit (from its
// entry, unread), and of output item i of a port (kept when the item was dropped early).
json lazy_summary(const NodeRun& run);
json item_summary(const NodeRun& run, const std::string& port, std::size_t i, const Item& it);

}  // namespace ctx3d::detail
