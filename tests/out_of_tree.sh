#!/usr/bin/env bash
# A plugin built out of tree against an installed ctx3d, then run by the installed binary:
#   out_of_tree.sh SOURCE_DIR BUILD_DIR WORK_DIR
# installs BUILD_DIR into WORK_DIR/prefix, builds tests/out_of_tree with find_package(ctx3d),
# lists the new stage and runs a graph that mixes it with the installed example stages.
set -euo pipefail
src=$1 build=$2 work=$3
rm -rf "$work"
mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" >"$work/install.log"
cmake -S "$src/tests/out_of_tree" -B "$work/build" -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release >"$work/configure.log"
cmake --build "$work/build" >"$work/build.log"
ctx3d="$work/prefix/bin/ctx3d"
# The installed binary finds its own plugins (lib/ctx3d/plugins), not the build tree's.
"$ctx3d" plugins --plugin-path "$work/build/plugins" >"$work/plugins.txt"
grep -E "hello.offset +hello \(1.0\)" "$work/plugins.txt"
grep -E "$work/prefix/lib/ctx3d/plugins/ctx3d_example.so" "$work/plugins.txt" >/dev/null ||
  { echo "the installed ctx3d did not load the installed example plugin:"; cat "$work/plugins.txt"; exit 1; }
"$ctx3d" run "$src/tests/out_of_tree/graph.xml" --plugin-path "$work/build/plugins" --out "$work/run" --no-cache --no-progress
# 1, 2, 3, each + 0.25: 6.75
sum=$(tr -d '[:space:]' <"$work/run/sum.txt")
[ "$sum" = "6.75" ] || { echo "sum.txt holds '$sum', expected 6.75"; exit 1; }
echo "out-of-tree plugin: ok (sum $sum)"
