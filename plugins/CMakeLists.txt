# One folder per plugin. Each builds a MODULE library ctx3d_<name>.so in build/plugins.
ctx3d_add_plugin(example SOURCES example/example.cpp)
