#!/usr/bin/env bash
# Re-runs every measurement of docs/results.md into runs/results/ (one run folder each,
# with report.html). About 25 minutes on 2 cores; peak RSS about 14 GiB.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
R=runs/results
mkdir -p "$R"
run() { local out=$1; shift; ./build/ctx3d run "$@" --out "$R/$out" --no-progress; ./build/ctx3d report "$R/$out"; }
run tabletop graphs/tabletop.xml
run eval_mosd graphs/evaluate_context.xml --set train_glob='learn1*.pcd'
run demo graphs/demo.xml
for spec in "trash bin:0.3" "telephone:0.2" "computer mouse:0.2" "whiteboard wiper:0.2"; do
  cls=${spec%%:*}; size=${spec##*:}
  run "c15_${cls// /_}" graphs/demo.xml --set object_class="$cls" --set object_size="$size" --set test_rooms=15
done
run place graphs/place_classify.xml --no-cache
run nyu graphs/nyu_place.xml --no-cache
./build/ctx3d synthesize --out "$R/floor28" --no-progress --set rooms=1 --set rooms_per_scene=28
run floor28_predict graphs/predict_context.xml --no-cache --set scenes="$R/floor28/scenes.txt" \
  --set model="$R/demo/model.ctx3d" --set object_class="trash bin" --set object_size=0.3
echo "results: $R"
