// ctx3d — the plugin manifest. A plugin library ends with one line:
//
//     CTX3D_PLUGIN("my_plugin", "1.0", MyStage, MyOtherStage)
//
// which exports the single symbol the kernel looks for. The manifest's first fields are
// plain C and frozen across ABI versions, so the kernel can read the ABI version and the
// build fingerprint of any library before it touches a C++ object from it.
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <boost/config.hpp>
#include <boost/version.hpp>
#include <pcl/pcl_config.h>

#include "ctx3d/stage.hpp"

// Bump when anything in kernel/include/ctx3d changes layout or virtual interface.
#define CTX3D_ABI_VERSION 8u  // 2: StageSpec::seeded, port types defined by plugins; 3: Context::wanted; 4: chunks; 5: emit_later; 6: no built-in port types (libctx3d_types); 7: gathers read one by one (Context::each_gathered); 8: StageSpec::stored

#define CTX3D_STR2(x) #x
#define CTX3D_STR(x) CTX3D_STR2(x)

// Everything that must agree between the kernel and a plugin for C++ objects to cross.
#define CTX3D_BUILD_FINGERPRINT                                                       \
  "compiler=gcc-" CTX3D_STR(__GNUC__) "." CTX3D_STR(__GNUC_MINOR__)                   \
  ";cxx11abi=" CTX3D_STR(_GLIBCXX_USE_CXX11_ABI)                                       \
  ";eigen=" CTX3D_STR(EIGEN_WORLD_VERSION) "." CTX3D_STR(EIGEN_MAJOR_VERSION) "." CTX3D_STR(EIGEN_MINOR_VERSION) \
  ";eigen_align=" CTX3D_STR(EIGEN_MAX_STATIC_ALIGN_BYTES)                              \
  ";pcl=" PCL_VERSION_PRETTY ";boost=" BOOST_LIB_VERSION

namespace ctx3d {

struct StageEntry {
  StageSpec (*spec)();
  Stage* (*create)();
  void (*destroy)(Stage*);
};

// A port type a plugin defines: its name (T::kType) and how the kernel's cache reads back
// what T::save wrote. The kernel knows graphs, not point clouds: a new type needs no
// kernel edit, only this entry in its plugin's manifest (CTX3D_PLUGIN_WITH_TYPES).
struct TypeEntry {
  const char* name;
  DataPtr (*load)(std::istream&);
};

extern "C" {
struct PluginManifest {
  uint32_t magic;  // kManifestMagic
  uint32_t abi_version;
  const char* fingerprint;
  const char* plugin_name;
  const char* plugin_version;
  uint32_t n_stages;
  const StageEntry* stages;
  uint32_t n_types;         // port types this library defines (may be 0)
  const TypeEntry* types;
};
}
constexpr uint32_t kManifestMagic = 0x43334450u;  // "C3DP"
constexpr const char* kManifestSymbol = "ctx3d_plugin_manifest";
// A types library (port types shared by many plugins, no stages) exports its manifest under
// this name instead; the kernel registers the types of every such library loaded with a
// plugin (a plugin links it), before that plugin's specs are checked.
constexpr const char* kTypesManifestSymbol = "ctx3d_types_manifest";

namespace detail {
template <class S>
StageSpec spec_of() { return S::spec(); }
template <class S>
Stage* create_of() { return new S(); }
template <class S>
void destroy_of(Stage* s) { delete s; }
template <class... S>
struct StageTable {
  static constexpr StageEntry entries[sizeof...(S)] = {{&spec_of<S>, &create_of<S>, &destroy_of<S>}...};
};
template <class T>
DataPtr load_of(std::istream& in) { return T::load(in); }
template <class... T>
struct TypeTable {
  static constexpr uint32_t n = sizeof...(T);
  static constexpr TypeEntry entries[sizeof...(T) + 1] = {{T::kType, &load_of<T>}..., {nullptr, nullptr}};
};
}  // namespace detail
}  // namespace ctx3d

#ifndef CTX3D_PLUGIN_ABI
#define CTX3D_PLUGIN_ABI CTX3D_ABI_VERSION  // tests override this to build a mismatching plugin
#endif

#define CTX3D_UNPAREN(...) __VA_ARGS__

// CTX3D_PLUGIN_WITH_TYPES("my_plugin", "1.0", (MyType, MyOtherType), MyStage, ...): the
// library also defines port types (each a Data with kType, save() and a static load()).
#define CTX3D_PLUGIN_WITH_TYPES(NAME, VERSION, TYPES, ...)                                     \
  extern "C" BOOST_SYMBOL_EXPORT const ::ctx3d::PluginManifest* ctx3d_plugin_manifest() {     \
    using table = ::ctx3d::detail::StageTable<__VA_ARGS__>;                                    \
    using types = ::ctx3d::detail::TypeTable<CTX3D_UNPAREN TYPES>;                             \
    static const ::ctx3d::PluginManifest m{                                                    \
        ::ctx3d::kManifestMagic, CTX3D_PLUGIN_ABI, CTX3D_BUILD_FINGERPRINT, NAME, VERSION,     \
        static_cast<uint32_t>(sizeof(table::entries) / sizeof(table::entries[0])), table::entries, \
        types::n, types::entries};                                                             \
    return &m;                                                                                 \
  }

#define CTX3D_PLUGIN(NAME, VERSION, ...) CTX3D_PLUGIN_WITH_TYPES(NAME, VERSION, (), __VA_ARGS__)

// CTX3D_TYPES_LIBRARY("my_types", "1.0", (MyType, ...)): in a shared library (not a plugin)
// that stage plugins link for the C++ types; no stages. See plugins/types/manifest.cpp.
#define CTX3D_TYPES_LIBRARY(NAME, VERSION, TYPES)                                              \
  extern "C" BOOST_SYMBOL_EXPORT const ::ctx3d::PluginManifest* ctx3d_types_manifest() {      \
    using types = ::ctx3d::detail::TypeTable<CTX3D_UNPAREN TYPES>;                             \
    static const ::ctx3d::PluginManifest m{::ctx3d::kManifestMagic, CTX3D_PLUGIN_ABI, CTX3D_BUILD_FINGERPRINT, \
                                           NAME, VERSION, 0, nullptr, types::n, types::entries}; \
    return &m;                                                                                 \
  }
