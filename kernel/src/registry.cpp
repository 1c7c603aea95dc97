// Plugin loading. Libraries are opened with RTLD_NOW so an unresolved symbol fails here,
// at load, naming the file, rather than in the middle of a run. The manifest's C header
// (magic, ABI version, fingerprint) is checked before any C++ object is touched.
#include "ctx3d/kernel/registry.hpp"

#include <dlfcn.h>
#include <link.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <set>

#include <boost/dll/shared_library.hpp>

#include "ctx3d/kernel/graph.hpp"
#include "ctx3d/kernel/util.hpp"

#ifndef CTX3D_DEFAULT_PLUGIN_DIR
#define CTX3D_DEFAULT_PLUGIN_DIR ""
#endif

namespace fs = std::filesystem;

namespace ctx3d {

// Plugin-defined port types (below): registered when their library loads.
std::string register_types(const PluginManifest& m, const std::shared_ptr<LoadedPlugin>& lib);
void unregister_types(const PluginManifest& m, const std::string& file);

// RTLD_DEEPBIND: a plugin binds to its own dependencies before the host program's.
// Without it, a host that links PCL's libpcl_ml (which bundles a modified LIBSVM) makes
// the SVM plugins call PCL's svm_train with another struct layout. ThreadSanitizer's
// runtime refuses deep binding (google/sanitizers#611), so its build (scripts/tsan.sh)
// loads without it; its host, kernel_tests, links no libpcl_ml to capture the symbols.
#if defined(__SANITIZE_THREAD__)
constexpr auto kLoadMode = boost::dll::load_mode::rtld_now | boost::dll::load_mode::rtld_local;
constexpr int kDlopenFlags = RTLD_NOW | RTLD_LOCAL;
#else
constexpr auto kLoadMode =
    boost::dll::load_mode::rtld_now | boost::dll::load_mode::rtld_local | boost::dll::load_mode::rtld_deepbind;
constexpr int kDlopenFlags = RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND;
#endif

// What makes a stage spec unusable: port types the kernel cannot carry (did-you-mean),
// repeated or empty names, flags that contradict the port's direction, and defaults
// that fail their own type, range or choices.
static std::vector<std::string> spec_problems(const StageSpec& sp) {
  std::vector<std::string> out;
  auto types = known_types();
  if (sp.name.empty()) out.push_back("the stage has no name");
  for (auto* dir : {&sp.inputs, &sp.outputs}) {
    bool input = dir == &sp.inputs;
    std::set<std::string> ports;  // an input and an output may share a name (scene in, scene out)
    for (auto& p : *dir) {
      std::string what = std::string(input ? "input" : "output") + " '" + p.name + "'";
      if (p.name.empty()) out.push_back(std::string("an ") + (input ? "input" : "output") + " port has no name");
      if (!ports.insert(p.name).second) out.push_back(what + ": a port of that name is declared twice");
      if (!(input && p.type == "any") && !is_known_type(p.type))
        out.push_back(what + ": unknown port type '" + p.type + "'" + did_you_mean(p.type, types) + " (known: " +
                      join(types, ", ") + (input ? "; inputs may also take 'any'" : "") + ")");
      if (input && p.many) out.push_back(what + ": 'many' is for outputs");
      // A stage that is not stored is remade per scene or per value: an emitter's scenes, and
      // chunks, are indexed and restored through the cache, which would never hold them.
      if (!input && !sp.stored && p.many) out.push_back(what + ": a stage that is not stored cannot emit many scenes");
      if (!input && !sp.stored && p.chunks) out.push_back(what + ": a stage that is not stored cannot pass chunks");
      if (!input && p.gather) out.push_back(what + ": 'gather' is for inputs");
    }
  }
  std::set<std::string> params;
  for (auto& ps : sp.params) {
    if (ps.name.empty()) out.push_back("a parameter has no name");
    if (!params.insert(ps.name).second) out.push_back("parameter '" + ps.name + "' is declared twice");
    if (ps.type == ParamType::Enum && ps.choices.empty()) out.push_back("parameter '" + ps.name + "': an enum with no choices");
    if (!ps.choices.empty() && ps.type != ParamType::Enum && !(ps.type == ParamType::List && ps.element == ParamType::String))
      out.push_back("parameter '" + ps.name + "': choices are for an enum or a list of strings");
    if (ps.def) {
      std::string err;
      parse_param_value(ps, *ps.def, err);
      if (!err.empty()) out.push_back("parameter '" + ps.name + "': its default '" + *ps.def + "' is invalid: " + err);
    }
  }
  return out;
}

Stage::~Stage() = default;
Context::~Context() = default;

std::string kernel_fingerprint() { return CTX3D_BUILD_FINGERPRINT; }

std::string default_plugin_dir() {
  if (const char* d = std::getenv("CTX3D_DEFAULT_PLUGIN_DIR")) return d;
  // Installed (cmake --install): lib/ctx3d/plugins beside this library, wherever the prefix
  // is; otherwise the build tree's plugins.
  std::error_code ec;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&default_plugin_dir), &info) && info.dli_fname) {
    auto installed = fs::path(info.dli_fname).parent_path() / CTX3D_INSTALLED_PLUGIN_SUBDIR;
    if (fs::is_directory(installed, ec)) return installed.string();
  }
  return CTX3D_DEFAULT_PLUGIN_DIR;
}

Registry::Registry() = default;
Registry::~Registry() {
  // Stage infos hold plugin pointers; drop them before the libraries themselves.
  stages_.clear();
  plugins_.clear();
}

void Registry::load_default() {
  auto dir = default_plugin_dir();
  if (!dir.empty() && fs::is_directory(dir)) load_path(dir);
  if (const char* p = std::getenv("CTX3D_PLUGIN_PATH"))
    for (auto& entry : split(p, ':'))
      if (!entry.empty()) load_path(entry);
}

void Registry::load_path(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    std::vector<std::string> files;
    for (auto& e : fs::directory_iterator(path, ec)) {
      auto name = e.path().filename().string();
      if (e.is_regular_file() && name.rfind("ctx3d_", 0) == 0 && e.path().extension() == ".so")
        files.push_back(e.path().string());
    }
    std::sort(files.begin(), files.end());  // deterministic order, deterministic messages
    for (auto& f : files) load_file(f);
  } else if (fs::is_regular_file(path, ec)) {
    load_file(path);
  } else {
    problems_.push_back({path, "plugin path does not exist"});
  }
}

namespace {
// "a=1;b=2" -> the fields that differ, for a precise mismatch message.
std::string fingerprint_diff(const std::string& mine, const std::string& theirs) {
  auto parse = [](const std::string& s) {
    std::map<std::string, std::string> m;
    for (auto& kv : split(s, ';')) {
      auto eq = kv.find('=');
      if (eq != std::string::npos) m[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
    return m;
  };
  auto a = parse(mine), b = parse(theirs);
  std::vector<std::string> diffs;
  for (auto& kv : a) {
    auto it = b.find(kv.first);
    std::string other = it == b.end() ? "(missing)" : it->second;
    if (other != kv.second) diffs.push_back(kv.first + ": kernel " + kv.second + ", plugin " + other);
  }
  return join(diffs, "; ");
}
}  // namespace

// Types libraries, process-wide like the types: every object now in the process that
// defines CTX3D_TYPES_LIBRARY's symbol itself has its types registered once and is held for
// the rest of the process (it is a dependency of plugins; holding it longer than they do
// is safe, and values loaded by its loaders never outlive it). Problems are returned.
namespace {
struct TypeLibraries {
  std::mutex m;
  std::set<std::string> looked_at;  // loaded objects already searched
  std::vector<std::shared_ptr<LoadedPlugin>> held;
};
TypeLibraries& type_libs() {
  static TypeLibraries t;
  return t;
}
}  // namespace

std::vector<PluginProblem> scan_type_libraries() {
  std::vector<std::string> names;
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* out) {
        if (info->dlpi_name && *info->dlpi_name) static_cast<std::vector<std::string>*>(out)->push_back(info->dlpi_name);
        return 0;
      },
      &names);
  std::vector<PluginProblem> problems;
  auto& T = type_libs();
  std::lock_guard<std::mutex> lk(T.m);
  for (auto& name : names) {
    if (!T.looked_at.insert(name).second) continue;
    void* h = dlopen(name.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NOLOAD);
    if (!h) continue;
    void* sym = dlsym(h, kTypesManifestSymbol);
    Dl_info where{};
    // dlsym searches the object's dependencies too: only the object that defines it counts.
    std::error_code ec;
    const bool own = sym && dladdr(sym, &where) && where.dli_fname &&
                     fs::weakly_canonical(where.dli_fname, ec) == fs::weakly_canonical(name, ec);
    dlclose(h);
    if (!own) continue;
    auto abs = fs::weakly_canonical(name, ec).string();
    auto lib = std::make_shared<LoadedPlugin>();
    lib->file = abs;
    try {
      lib->lib = std::make_shared<boost::dll::shared_library>(abs, kLoadMode);
      lib->file_sha1 = file_sha1(abs);
    } catch (const std::exception& e) {
      problems.push_back({abs, std::string("types library: cannot hold it: ") + e.what()});
      continue;
    }
    const PluginManifest* m = lib->lib->get<const PluginManifest*()>(kTypesManifestSymbol)();
    if (!m || m->magic != kManifestMagic) {
      problems.push_back({abs, "types library: its manifest has the wrong magic number"});
      continue;
    }
    if (m->abi_version != CTX3D_ABI_VERSION) {
      problems.push_back({abs, "types library: built for ctx3d ABI " + std::to_string(m->abi_version) +
                                   ", this kernel has ABI " + std::to_string(CTX3D_ABI_VERSION) + "; its types were not registered"});
      continue;
    }
    lib->fingerprint = m->fingerprint ? m->fingerprint : "";
    if (lib->fingerprint != kernel_fingerprint()) {
      problems.push_back({abs, "types library: build fingerprint mismatch (" +
                                   fingerprint_diff(kernel_fingerprint(), lib->fingerprint) + "); its types were not registered"});
      continue;
    }
    lib->name = m->plugin_name ? m->plugin_name : "";
    lib->version = m->plugin_version ? m->plugin_version : "";
    if (auto why = register_types(*m, lib); !why.empty()) {
      problems.push_back({abs, "types library: " + why});
      continue;
    }
    T.held.push_back(lib);
  }
  return problems;
}

std::vector<std::shared_ptr<LoadedPlugin>> type_libraries() {
  scan_type_libraries();
  auto& T = type_libs();
  std::lock_guard<std::mutex> lk(T.m);
  return T.held;
}

bool Registry::load_file(const std::string& file) {
  auto abs = fs::absolute(file).lexically_normal().string();
  for (auto& p : plugins_)
    if (p->file == abs) return true;  // already loaded
  auto plugin = std::make_shared<LoadedPlugin>();
  plugin->file = abs;
  try {
    plugin->lib = std::make_shared<boost::dll::shared_library>(abs, kLoadMode);
  } catch (const std::exception& e) {
    // Boost's message is generic; dlerror's names the unresolved symbol, so open once more
    // (with the same flags) to read it.
    std::string msg = e.what();
    if (void* h = dlopen(abs.c_str(), kDlopenFlags)) dlclose(h);
    else if (const char* why = dlerror()) msg = why;
    problems_.push_back({abs, "cannot load: " + msg});
    return false;
  }
  if (!plugin->lib->has(kManifestSymbol)) {
    problems_.push_back({abs, std::string("not a ctx3d plugin: it exports no '") + kManifestSymbol +
                                  "' (end the plugin with CTX3D_PLUGIN(...))"});
    return false;
  }
  auto fn = plugin->lib->get<const PluginManifest*()>(kManifestSymbol);
  const PluginManifest* m = fn();
  if (!m || m->magic != kManifestMagic) {
    problems_.push_back({abs, "manifest has the wrong magic number: not a ctx3d manifest"});
    return false;
  }
  if (m->abi_version != CTX3D_ABI_VERSION) {
    problems_.push_back({abs, "ABI version mismatch: plugin built for ctx3d ABI " + std::to_string(m->abi_version) +
                                  ", this kernel has ABI " + std::to_string(CTX3D_ABI_VERSION) +
                                  "; rebuild the plugin against this kernel's headers"});
    return false;
  }
  plugin->fingerprint = m->fingerprint ? m->fingerprint : "";
  if (plugin->fingerprint != kernel_fingerprint()) {
    problems_.push_back({abs, "build fingerprint mismatch (" + fingerprint_diff(kernel_fingerprint(), plugin->fingerprint) +
                                  "); rebuild the plugin with the kernel's compiler and libraries"});
    return false;
  }
  plugin->name = m->plugin_name ? m->plugin_name : "";
  plugin->version = m->plugin_version ? m->plugin_version : "";
  try {
    plugin->file_sha1 = file_sha1(abs);
  } catch (const std::exception& e) {
    problems_.push_back({abs, e.what()});
    return false;
  }
  // The types libraries it brought in (it links them: libctx3d_types), then its own port
  // types: its stages' specs may use either.
  for (auto& p : scan_type_libraries()) problems_.push_back(p);
  if (auto why = register_types(*m, plugin); !why.empty()) {
    problems_.push_back({abs, why + "; this library was not loaded"});
    return false;
  }
  // Refused below: its types go again (a library that stays loaded keeps them).
  struct Unregister {
    const PluginManifest& m;
    std::string file;
    bool keep = false;
    ~Unregister() {
      if (!keep) unregister_types(m, file);
    }
  } unregister{*m, abs};
  std::vector<StageInfo> found;
  std::vector<std::string> spec_errors;
  for (uint32_t k = 0; k < m->n_stages; ++k) {
    StageInfo info;
    info.entry = &m->stages[k];
    try {
      info.spec = info.entry->spec();
    } catch (const std::exception& e) {
      problems_.push_back({abs, std::string("stage spec threw: ") + e.what()});
      return false;
    }
    for (auto& err : spec_problems(info.spec)) spec_errors.push_back("stage '" + info.spec.name + "': " + err);
    info.plugin = plugin;
    auto it = stages_.find(info.spec.name);
    if (it != stages_.end()) {
      problems_.push_back({abs, "stage '" + info.spec.name + "' is already provided by " + it->second.plugin->file +
                                    "; this library was not loaded"});
      return false;
    }
    found.push_back(std::move(info));
  }
  // A spec the kernel could not plan against is refused here, when the library loads,
  // rather than found by the first graph that uses the stage.
  if (!spec_errors.empty()) {
    std::string msg = "invalid stage spec (the library was not loaded): " + spec_errors[0];
    for (std::size_t i = 1; i < spec_errors.size(); ++i) msg += "; " + spec_errors[i];
    problems_.push_back({abs, msg});
    return false;
  }
  for (auto& f : found) stages_[f.spec.name] = std::move(f);
  plugins_.push_back(plugin);
  unregister.keep = true;
  return true;
}

const StageInfo* Registry::find(const std::string& stage) const {
  auto it = stages_.find(stage);
  return it == stages_.end() ? nullptr : &it->second;
}

std::vector<std::string> Registry::stage_names() const {
  std::vector<std::string> v;
  for (auto& kv : stages_) v.push_back(kv.first);
  return v;
}

std::shared_ptr<Stage> Registry::create(const StageInfo& info) {
  auto plugin = info.plugin;
  auto destroy = info.entry->destroy;
  Stage* s = info.entry->create();
  // The deleter runs plugin code and then lets go of the library: in that order.
  return std::shared_ptr<Stage>(s, [plugin, destroy](Stage* p) mutable {
    destroy(p);
    plugin.reset();
  });
}

DataPtr pin_to_library(DataPtr d, std::shared_ptr<LoadedPlugin> lib) {
  if (!d) return d;
  const Data* raw = d.get();
  return DataPtr(raw, [d, lib](const Data*) mutable {
    d.reset();
    lib.reset();
  });
}

namespace {
using Loader = DataPtr (*)(std::istream&);
}  // namespace

// Port types, process-wide: defined by a types library (CTX3D_TYPES_LIBRARY, such as
// libctx3d_types with scene, samples, model, ...) or by a plugin (CTX3D_PLUGIN_WITH_TYPES);
// the kernel itself defines none. The cache reads a value back with the defining library's
// loader. A record holds the library weakly; loaded values are pinned to it (nothing from
// a library outlives it).
namespace {
struct PluginType {
  Loader load = nullptr;
  std::weak_ptr<LoadedPlugin> owner;
  std::string file;
};
std::mutex& plugin_types_m() {
  static std::mutex m;
  return m;
}
std::map<std::string, PluginType>& plugin_types() {
  static std::map<std::string, PluginType> m;
  return m;
}
}  // namespace

// Registers a library's types; "" or why not (a name another loaded library already
// defines). Registering the same library again is a no-op.
std::string register_types(const PluginManifest& m, const std::shared_ptr<LoadedPlugin>& lib) {
  std::lock_guard<std::mutex> lk(plugin_types_m());
  auto& table = plugin_types();
  for (uint32_t k = 0; k < m.n_types; ++k) {
    const char* name = m.types[k].name;
    if (!name || !*name || !m.types[k].load) return "type entry " + std::to_string(k) + " has no name or loader";
    auto it = table.find(name);
    if (it != table.end() && !it->second.owner.expired() && it->second.file != lib->file)
      return std::string("port type '") + name + "' is already defined by " + it->second.file;
  }
  for (uint32_t k = 0; k < m.n_types; ++k) table[m.types[k].name] = {m.types[k].load, lib, lib->file};
  return "";
}

void unregister_types(const PluginManifest& m, const std::string& file) {
  std::lock_guard<std::mutex> lk(plugin_types_m());
  for (uint32_t k = 0; k < m.n_types; ++k) {
    auto it = plugin_types().find(m.types[k].name ? m.types[k].name : "");
    if (it != plugin_types().end() && it->second.file == file) plugin_types().erase(it);
  }
}

namespace {
bool registered(const std::string& type) {
  std::lock_guard<std::mutex> lk(plugin_types_m());
  auto it = plugin_types().find(type);
  return it != plugin_types().end() && !it->second.owner.expired();
}
}  // namespace
// A name not registered yet may be in a types library loaded since the last look (a program
// that links libctx3d_types and loads no plugin, such as a test).
bool is_known_type(const std::string& type) {
  if (registered(type)) return true;
  scan_type_libraries();
  return registered(type);
}
std::vector<std::string> known_types() {
  scan_type_libraries();
  std::vector<std::string> v;
  std::lock_guard<std::mutex> lk(plugin_types_m());
  for (auto& kv : plugin_types())
    if (!kv.second.owner.expired()) v.push_back(kv.first);
  return v;
}
std::string type_library(const std::string& type) {
  is_known_type(type);
  std::lock_guard<std::mutex> lk(plugin_types_m());
  auto it = plugin_types().find(type);
  return it == plugin_types().end() || it->second.owner.expired() ? "" : it->second.file;
}
DataPtr load_data(const std::string& type, std::istream& in) {
  if (!registered(type)) scan_type_libraries();
  std::shared_ptr<LoadedPlugin> lib;
  Loader load = nullptr;
  {
    std::lock_guard<std::mutex> lk(plugin_types_m());
    auto pt = plugin_types().find(type);
    if (pt != plugin_types().end()) {
      lib = pt->second.owner.lock();
      load = pt->second.load;
    }
  }
  if (!lib) throw Error("no loader for port type '" + type + "' (no loaded plugin or types library defines it)");
  return pin_to_library(load(in), lib);
}

}  // namespace ctx3d
