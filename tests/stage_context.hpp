// A Context for running one stage directly on hand-made artifacts (no graph): parameters
// from the spec's defaults, parsed as a graph would; inputs set by hand; outputs, metrics,
// info, warnings and log lines kept; files into `dir` (none when it is empty).
#pragma once

#include <algorithm>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "ctx3d/kernel/registry.hpp"
#include "ctx3d/stage.hpp"

class FakeContext : public ctx3d::Context {
 public:
  explicit FakeContext(const ctx3d::StageInfo& info, std::string dir = "") : info_(info), dir_(std::move(dir)) {
    for (auto& p : info.spec.params)
      if (p.def) set(p.name, *p.def);
  }
  void set(const std::string& name, const std::string& text) {
    for (auto& p : info_.spec.params)
      if (p.name == name) {
        std::string err;
        auto v = ctx3d::parse_param_value(p, text, err);
        if (!err.empty()) throw ctx3d::Error(name + ": " + err);
        params_[name] = v;
        return;
      }
    throw ctx3d::Error("no parameter " + name);
  }
  void run() { ctx3d::Registry::create(info_)->run(*this); }

  std::map<std::string, ctx3d::DataPtr> in, out;
  std::map<std::string, double> metrics;
  std::map<std::string, std::string> infos;
  std::vector<std::string> warnings, logs;
  uint64_t seed_ = 1;
  int threads_ = 1;
  std::string id_ = "n";

  const std::string& node_id() const override { return id_; }
  const std::string& key() const override { return id_; }
  uint64_t seed() const override { return seed_; }
  int threads() const override { return threads_; }
  ctx3d::DataPtr input_data(const std::string& port) const override {
    auto it = in.find(port);
    return it == in.end() ? nullptr : it->second;
  }
  std::vector<std::pair<std::string, ctx3d::DataPtr>> gather_data(const std::string&) const override { return {}; }
  bool connected(const std::string& port) const override { return in.count(port) > 0; }
  const ctx3d::ParamValue& param(const std::string& name) const override { return params_.at(name); }
  void output(const std::string& port, ctx3d::DataPtr value) override { out[port] = std::move(value); }
  void emit(const std::string&, const std::string&, ctx3d::DataPtr) override { throw ctx3d::Error("not a source"); }
  std::string output_file(const std::string& relative) override {
    if (dir_.empty()) throw ctx3d::Error("no files here");
    auto p = std::filesystem::path(dir_) / relative;
    std::filesystem::create_directories(p.parent_path());
    return p.string();
  }
  void read_file(const std::string&) override {}
  void progress(double, double) override {}
  void log(const std::string& m) override { logs.push_back(m); }
  void warn(const std::string& m) override { warnings.push_back(m); }
  void metric(const std::string& name, double v) override { metrics[name] = v; }
  void info(const std::string& name, const std::string& value) override { infos[name] = value; }

 private:
  const ctx3d::StageInfo& info_;
  std::string dir_;
  std::map<std::string, ctx3d::ParamValue> params_;
};

// Runs one stage object directly with parameters set by hand (ctx.params), inputs and
// gathered inputs by hand; metrics, info and warnings kept.
struct DirectContext : ctx3d::Context {
  std::map<std::string, ctx3d::DataPtr> in, out;
  std::map<std::string, std::vector<std::pair<std::string, ctx3d::DataPtr>>> gathered;
  std::map<std::string, ctx3d::ParamValue> params;
  std::map<std::string, double> metrics;
  std::map<std::string, std::string> infos;
  std::vector<std::string> warnings;
  std::string node = "n", scene_key = "s";
  const std::string& node_id() const override { return node; }
  const std::string& key() const override { return scene_key; }
  uint64_t seed() const override { return 1; }
  int threads() const override { return 1; }
  ctx3d::DataPtr input_data(const std::string& port) const override { return in.count(port) ? in.at(port) : nullptr; }
  std::vector<std::pair<std::string, ctx3d::DataPtr>> gather_data(const std::string& port) const override {
    return gathered.count(port) ? gathered.at(port) : std::vector<std::pair<std::string, ctx3d::DataPtr>>{};
  }
  bool connected(const std::string& port) const override { return in.count(port) > 0 || gathered.count(port) > 0; }
  const ctx3d::ParamValue& param(const std::string& name) const override { return params.at(name); }
  void output(const std::string& port, ctx3d::DataPtr v) override { out[port] = std::move(v); }
  void emit(const std::string&, const std::string&, ctx3d::DataPtr) override {}
  std::string output_file(const std::string&) override { throw ctx3d::Error("no files here"); }
  void read_file(const std::string&) override {}
  void progress(double, double) override {}
  void log(const std::string&) override {}
  void warn(const std::string& m) override { warnings.push_back(m); }
  void metric(const std::string& n, double v) override { metrics[n] = v; }
  void info(const std::string& n, const std::string& v) override { infos[n] = v; }
  bool warned(const std::string& needle) const {
    return std::any_of(warnings.begin(), warnings.end(), [&](auto& w) { return w.find(needle) != std::string::npos; });
  }
};
