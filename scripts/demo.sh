#!/usr/bin/env bash
# The main job: set up, build, run graphs/demo.xml, and print where the results are.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
OUT=${OUT:-runs/demo}
./build/ctx3d run graphs/demo.xml --out "$OUT" "$@"
