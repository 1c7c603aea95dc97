// The run recorder (recorder.hpp): manifest.json from the plan and the nodes' records.
#include "recorder.hpp"

#include <filesystem>
#include <map>
#include <set>

#include "ctx3d/kernel/util.hpp"

namespace fs = std::filesystem;

namespace ctx3d::detail {

json lazy_summary(const NodeRun& run) {
  json o = json::object();
  for (auto& [port, items] : run.lazy_outputs.items())
    for (auto& it : items) o[port].push_back({{"key", it["key"]}, {"type", it["type"]}, {"summary", it.value("summary", "")}});
  return o;
}

json item_summary(const NodeRun& run, const std::string& port, std::size_t i, const Item& it) {
  if (!it.data) {
    auto p = run.dropped.find(port);
    if (p != run.dropped.end() && p->second.count(i)) return p->second.at(i);
    return {{"key", it.key}, {"type", "?"}, {"summary", "dropped"}};
  }
  return {{"key", it.key}, {"type", it.data->type_name()}, {"summary", it.data->summary()}};
}

namespace {

// One node's record; `inputs` collects every file read (path -> sha1) for the run's list.
json node_record(const Plan& plan, const PlanNode& n, const NodeRun& r, std::map<std::string, std::string>& inputs) {
  json jn;
  jn["id"] = n.decl.id;
  jn["stage"] = n.decl.stage;
  jn["stage_version"] = n.stage->spec.version;
  jn["plugin"] = is_sweep_select(n) ? std::string("(kernel)") : n.stage->plugin->file;
  jn["defined_at"] = n.decl.loc.file + ":" + std::to_string(n.decl.loc.line);
  jn["status"] = status_name(r.status);
  jn["params"] = json::object();
  for (auto& kv : n.params) jn["params"][kv.first] = kv.second.text();
  for (auto& kv : n.inputs)
    for (auto& w : kv.second)
      jn["inputs"][kv.first].push_back(plan.nodes[w.node].decl.id + (w.port.empty() ? "" : "." + w.port));
  jn["seed_base"] = mix_seed(plan.doc.seed, n.decl.id);
  if (!r.key.empty()) jn["cache_key"] = r.key;
  jn["items"] = r.keys.size();
  if (r.mapped && !r.origin.empty()) {
    // Per scene, who computed it: "this run", or the host, shard and Slurm job of the
    // run that stored its cache entry.
    std::size_t reused = 0;
    for (auto& [scene, o] : r.origin.items()) reused += o.is_object();
    jn["items_reused"] = reused;
    jn["item_origin"] = r.origin;
  }
  // Reused whole: the host, shard and Slurm job of the run that stored it.
  if (!r.mapped && r.status == Status::Reused && r.computed_by.is_object()) jn["computed_by"] = r.computed_by;
  jn["wall_s"] = r.wall;
  jn["run_s"] = r.run_s.load();
  // CPU time for the node and cores_used = cpu_s / wall_s (wall_s includes time its
  // items waited for a pool thread); see CpuTracker for how it is measured and its limits.
  jn["cpu_s"] = r.cpu_s;
  jn["cores_used"] = r.wall > 0 ? r.cpu_s / r.wall : 0.0;
  jn["peak_rss_mb"] = static_cast<double>(r.peak_rss.load()) / (1024.0 * 1024.0);
  {  // items dropped scene by scene, before the node's release (NodeRun::item_users)
    std::size_t dropped = 0;
    for (auto& kv : r.dropped) dropped += kv.second.size();
    jn["items_dropped_early"] = dropped;
  }
  // At most this many of its output items were in memory at once (a streamed chain
  // holds a few; a node run after its source holds all its scenes).
  jn["items_held_peak"] = r.live_peak;
  if (r.held_back_peak) jn["items_held_back_peak"] = r.held_back_peak;
  if (r.made_later) jn["items_made_later"] = r.made_later.load();  // made by their readers (emit_later)
  if (r.streaming) jn["streamed"] = true;
  if (r.chunked) jn["items_chunked"] = r.chunked.load();
  // Scenes that waited on disk for a gather reading them one by one (RunOptions::spill).
  if (r.spilled) {
    jn["items_spilled"] = r.spilled.load();
    jn["spilled_mb"] = static_cast<double>(r.spilled_bytes.load()) / (1024.0 * 1024.0);
  }
  if (r.status == Status::Reused) jn["cache_loaded"] = r.loaded;
  // Of a reused node's scenes, how many were read one at a time by the task that needed
  // each (every reader takes them scene by scene), not all at once.
  if (r.read_when_needed) jn["cache_items_read_when_needed"] = r.read_when_needed.load();
  if (r.shares) jn["cache_shares"] = r.shares;  // put together from this many --shard runs' shares
  if (r.released || r.lazy) {
    auto o = r.lazy ? lazy_summary(r) : r.output_summary;
    if (!o.empty()) jn["outputs"] = o;
  } else {
    for (auto& [port, b] : r.outputs)
      for (std::size_t i = 0; i < b.size(); ++i) jn["outputs"][port].push_back(item_summary(r, port, i, b[i]));
  }
  jn["files_read"] = json::array();
  for (auto& f : r.reads) {
    jn["files_read"].push_back({{"path", f.path}, {"sha1", f.sha1}});
    inputs[f.path] = f.sha1;
  }
  jn["files_written"] = r.files_written;
  jn["metrics"] = r.metrics;
  jn["info"] = r.infos;
  jn["warnings"] = r.warnings;
  return jn;
}

}  // namespace

json run_manifest(const Plan& plan, const RunOptions& opt, const RunFacts& facts,
                  const std::vector<std::unique_ptr<NodeRun>>& runs) {
  json j;
  j["ctx3d_version"] = CTX3D_VERSION;
  j["status"] = facts.ok ? "complete" : "failed";
  if (!facts.ok && facts.failure) {
    j["error"] = facts.failure->str();
    j["failure"] = {{"kind", to_string(facts.failure->kind)},
                    {"node", facts.failure->node},
                    {"stage", facts.failure->stage},
                    {"scene", facts.failure->scene},
                    {"message", facts.failure->message}};
  }
  j["started"] = facts.started;
  j["finished"] = now_iso();
  j["wall_s"] = facts.wall;
  j["cpu_s"] = facts.cpu;
  j["cores_used"] = facts.wall > 0 ? facts.cpu / facts.wall : 0.0;
  j["command"] = opt.command_line;
  j["jobs"] = facts.jobs;
  j["window"] = opt.window < 0 ? 2 * facts.jobs : opt.window;  // RunOptions::window (0: no limit)
  if (facts.window_released) j["window_released"] = facts.window_released;
  j["unused_nodes"] = plan.unused;  // run="if-used" nodes nothing reads: left out of the plan
  j["seed"] = plan.doc.seed;
  j["cache"] = facts.cache;
  if (!facts.shard.empty()) {
    j["shard"] = facts.shard;
    j["deferred_nodes"] = json::array();
    for (auto k : plan.order)
      if (runs[k]->status == Status::Deferred) j["deferred_nodes"].push_back(plan.nodes[k].decl.id);
  }
  std::string all;
  json sources = json::array();
  for (auto& s : plan.doc.sources) {
    all += s.first + "\n" + s.second;
    sources.push_back({{"path", s.first}, {"sha1", sha1_hex(s.second)}, {"text", s.second}});
  }
  j["graph"] = {{"file", fs::absolute(plan.doc.file).lexically_normal().string()},
                {"name", plan.doc.name},
                {"sha1", sha1_hex(all)},
                {"vars", plan.doc.vars},
                {"sources", sources}};
  json ovp = json::object();
  for (auto& kv : opt.overrides.vars) ovp[kv.first] = kv.second;
  for (auto& kv : opt.overrides.params) ovp[kv.first] = kv.second;
  j["overrides"] = ovp;
  j["kernel_fingerprint"] = kernel_fingerprint();
  if (!facts.sweep.is_null()) j["sweep"] = facts.sweep;
  std::set<std::string> seen_plugins;
  j["plugins"] = json::array();
  for (auto& n : plan.nodes)
    if (n.stage && !is_sweep_select(n) && seen_plugins.insert(n.stage->plugin->file).second)
      j["plugins"].push_back({{"file", n.stage->plugin->file},
                              {"name", n.stage->plugin->name},
                              {"version", n.stage->plugin->version},
                              {"fingerprint", n.stage->plugin->fingerprint},
                              {"sha1", n.stage->plugin->file_sha1}});
  std::map<std::string, std::string> inputs;
  j["nodes"] = json::array();
  for (auto k : plan.order) j["nodes"].push_back(node_record(plan, plan.nodes[k], *runs[k], inputs));
  j["input_files"] = json::array();
  for (auto& kv : inputs) j["input_files"].push_back({{"path", kv.first}, {"sha1", kv.second}});
  return j;
}

}  // namespace ctx3d::detail
