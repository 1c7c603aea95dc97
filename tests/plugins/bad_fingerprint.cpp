// A manifest written by hand with a foreign build fingerprint (other Eigen alignment).
#include "ctx3d/plugin.hpp"
extern "C" BOOST_SYMBOL_EXPORT const ctx3d::PluginManifest* ctx3d_plugin_manifest() {
  static const ctx3d::PluginManifest m{ctx3d::kManifestMagic, CTX3D_ABI_VERSION,
                                       "compiler=gcc-12.2;cxx11abi=1;eigen=3.4.0;eigen_align=32;pcl=1.13.0;boost=1_74",
                                       "bad_fingerprint", "0", 0, nullptr};
  return &m;
}
