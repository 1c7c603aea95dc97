// Shared helpers for the kernel tests: temporary folders, graphs from strings.
#pragma once

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "ctx3d/kernel/graph.hpp"
#include "ctx3d/kernel/registry.hpp"
#include "ctx3d/kernel/run.hpp"
#include "ctx3d/kernel/util.hpp"

namespace fs = std::filesystem;

struct TempDir {
  fs::path path;
  TempDir() {
    static std::atomic<int> n{0};
    path = fs::temp_directory_path() / ("ctx3d-test-" + std::to_string(::getpid()) + "-" + std::to_string(n++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name, const std::string& text) const {
    auto p = path / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p.string();
  }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

inline std::string test_plugin(const std::string& name) { return std::string(CTX3D_TEST_PLUGIN_DIR) + "/" + name; }

inline ctx3d::Registry& testing_registry() {
  static ctx3d::Registry reg;
  static bool loaded = false;
  if (!loaded) {
    reg.load_path(test_plugin("testing"));
    loaded = true;
  }
  return reg;
}

struct Planned {
  ctx3d::Plan plan;
  std::vector<ctx3d::Diagnostic> diags;
  bool ok = false;
  bool has(const std::string& needle, int line = -1) const {
    for (auto& d : diags)
      if (d.str().find(needle) != std::string::npos && (line < 0 || d.loc.line == line)) return true;
    return false;
  }
  std::string all() const {
    std::string s;
    for (auto& d : diags) s += d.str() + "\n";
    return s;
  }
  std::size_t errors() const {
    std::size_t n = 0;
    for (auto& d : diags) n += !d.warning;
    return n;
  }
};

inline Planned plan_file(const std::string& file, const ctx3d::Overrides& ov = {},
                         const ctx3d::Registry& reg = testing_registry()) {
  Planned p;
  auto doc = ctx3d::parse_graph(file, ov, p.diags);
  bool parsed = p.errors() == 0;
  p.ok = ctx3d::build_plan(doc, reg, ov, p.plan, p.diags) && parsed;
  return p;
}

inline nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  nlohmann::json j;
  in >> j;
  return j;
}

inline nlohmann::json node_of(const nlohmann::json& manifest, const std::string& id) {
  for (auto& n : manifest["nodes"])
    if (n["id"] == id) return n;
  return {};
}

// The registry of the build's own plugins (build/plugins).
inline ctx3d::Registry& stage_registry() {
  static ctx3d::Registry reg;
  static bool loaded = false;
  if (!loaded) {
    reg.load_path(ctx3d::default_plugin_dir());
    loaded = true;
  }
  return reg;
}

inline std::string shared_data(const std::string& rel) { return std::string(CTX3D_SHARED_DATA) + "/" + rel; }

struct GraphRun {
  Planned planned;
  ctx3d::RunResult res;
  std::string log;
  template <class T>
  std::shared_ptr<const T> get(const std::string& node, const std::string& port, std::size_t i = 0) const {
    auto n = res.outputs.find(node);
    if (n == res.outputs.end()) return nullptr;
    auto p = n->second.find(port);
    if (p == n->second.end() || p->second.size() <= i) return nullptr;
    return ctx3d::data_cast<T>(p->second[i].second);
  }
  std::size_t count(const std::string& node, const std::string& port) const {
    auto n = res.outputs.find(node);
    if (n == res.outputs.end() || !n->second.count(port)) return 0;
    return n->second.at(port).size();
  }
};

// Run a graph given as text; outputs are kept, the cache is off.
inline GraphRun run_graph_on(const ctx3d::Registry& reg, const TempDir& t, const std::string& text,
                             const std::string& name, const ctx3d::Overrides& ov, int jobs) {
  GraphRun g;
  auto file = t.file(name, text);
  g.planned = plan_file(file, ov, reg);
  if (!g.planned.ok) {
    g.res.error = g.planned.all();
    return g;
  }
  ctx3d::RunOptions opt;
  opt.out_dir = t / (name == "graph.xml" ? std::string("out") : name + ".out");
  opt.jobs = jobs;
  opt.use_cache = false;
  opt.keep_outputs = true;
  opt.progress = 0;
  std::ostringstream log;
  opt.log = &log;
  g.res = ctx3d::run_plan(g.planned.plan, opt);
  g.log = log.str();
  return g;
}

// With the build's plugins.
inline GraphRun run_graph(const TempDir& t, const std::string& text, const ctx3d::Overrides& ov = {}, int jobs = 2) {
  return run_graph_on(stage_registry(), t, text, "graph.xml", ov, jobs);
}

// The build's plugins and the testing plugin together.
inline ctx3d::Registry& full_registry() {
  static ctx3d::Registry reg;
  static bool loaded = false;
  if (!loaded) {
    reg.load_path(ctx3d::default_plugin_dir());
    reg.load_path(test_plugin("testing"));
    loaded = true;
  }
  return reg;
}

inline GraphRun run_graph_with(const ctx3d::Registry& reg, const TempDir& t, const std::string& text,
                               const std::string& name = "graph.xml", int jobs = 2) {
  return run_graph_on(reg, t, text, name, {}, jobs);
}
