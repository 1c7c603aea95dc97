// ctx3d kernel — plugin discovery and loading, stage and type look-up.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ctx3d/plugin.hpp"

namespace boost { namespace dll { class shared_library; } }

namespace ctx3d {

struct LoadedPlugin {
  std::string file;
  std::string name, version, fingerprint;
  std::string file_sha1;  // part of every cache key of its stages
  std::shared_ptr<boost::dll::shared_library> lib;
};

struct StageInfo {
  StageSpec spec;
  const StageEntry* entry = nullptr;
  std::shared_ptr<LoadedPlugin> plugin;
};

struct PluginProblem {
  std::string file;
  std::string message;
};

class CTX3D_API Registry {
 public:
  Registry();
  ~Registry();
  // The build's plugin folder, then every entry of CTX3D_PLUGIN_PATH (folders or files).
  void load_default();
  // A folder (every ctx3d_*.so in it) or one library file. Problems are recorded, not thrown.
  void load_path(const std::string& dir_or_file);
  bool load_file(const std::string& file);

  const StageInfo* find(const std::string& stage) const;
  std::vector<std::string> stage_names() const;
  const std::vector<std::shared_ptr<LoadedPlugin>>& plugins() const { return plugins_; }
  const std::vector<PluginProblem>& problems() const { return problems_; }

  // A new stage object. The returned pointer keeps the plugin library loaded.
  static std::shared_ptr<Stage> create(const StageInfo& info);

 private:
  std::vector<std::shared_ptr<LoadedPlugin>> plugins_;
  std::map<std::string, StageInfo> stages_;
  std::vector<PluginProblem> problems_;
};

// Keep `lib` loaded for as long as `d` (an object made by code in that library) lives.
CTX3D_API DataPtr pin_to_library(DataPtr d, std::shared_ptr<LoadedPlugin> lib);

// Port types the loaded libraries define, and loading one back from bytes (for the cache).
CTX3D_API bool is_known_type(const std::string& type);
CTX3D_API std::vector<std::string> known_types();
// The library that defines a port type ("" if none does).
CTX3D_API std::string type_library(const std::string& type);
CTX3D_API DataPtr load_data(const std::string& type, std::istream& in);
// Types libraries (CTX3D_TYPES_LIBRARY: port types, no stages) in the process, found with
// the plugins that link them and held from then on.
CTX3D_API std::vector<std::shared_ptr<LoadedPlugin>> type_libraries();

CTX3D_API std::string kernel_fingerprint();
CTX3D_API std::string default_plugin_dir();

}  // namespace ctx3d
