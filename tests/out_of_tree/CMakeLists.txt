# A stage plugin built outside the ctx3d tree, as a user's lab repository would build one:
# find_package(ctx3d) gives ctx3d::kernel and ctx3d_add_plugin(). Built and loaded by the
# test "cli: an out-of-tree plugin builds against the installed ctx3d and runs" (tests/out_of_tree.sh).
cmake_minimum_required(VERSION 3.20)
project(ctx3d_hello LANGUAGES C CXX)
find_package(ctx3d REQUIRED)
ctx3d_add_plugin(hello SOURCES hello.cpp OUTPUT_DIR ${CMAKE_BINARY_DIR}/plugins)
