#!/usr/bin/env bash
# The main job: set up, build, run graphs/demo.xml (synthetic rooms, a trash-bin context
# model, evaluation on unseen rooms), write the HTML report, and print where it all is.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
OUT=${OUT:-runs/demo}
./build/ctx3d run graphs/demo.xml --out "$OUT" "$@"
./build/ctx3d report "$OUT"
