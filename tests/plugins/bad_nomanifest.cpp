// A shared library without the ctx3d manifest.
extern "C" __attribute__((visibility("default"))) int not_a_plugin() { return 42; }
