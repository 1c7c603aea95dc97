#!/usr/bin/env bash
# Re-runs every measurement of docs/results.md into runs/results/ (one run folder each,
# with report.html). About 60 minutes on 2 cores; peak RSS about 14 GiB.
#
# Then checks them: every metric the runs report (their manifests' node metrics and their
# *metrics.json files; see scripts/compare_results.py) is compared with the recorded table
# docs/results.json. Any change beyond 1e-9 (absolute below 1, relative above), and any
# metric or run present on one side only, is printed with its run, name, recorded and new
# value, and the script exits non-zero. The new table is runs/results/results.json.
#
#   bash scripts/results.sh            run and compare with docs/results.json
#   bash scripts/results.sh --record   run and write docs/results.json from this run
set -euo pipefail
cd "$(dirname "$0")/.."
record=0
for arg in "$@"; do
  case $arg in
    --record) record=1 ;;
    *) echo "usage: scripts/results.sh [--record]" >&2; exit 2 ;;
  esac
done
bash scripts/build.sh
R=runs/results
mkdir -p "$R"
RUNS=()  # the run folders this script made: only these are compared
run() { local out=$1; shift; ./build/ctx3d run "$@" --out "$R/$out" --no-progress; ./build/ctx3d report "$R/$out"; RUNS+=("$out"); }
run tabletop graphs/tabletop.xml
run eval_mosd graphs/evaluate_context.xml --set train_glob='learn1*.pcd'
run removed_mosd graphs/removed_context.xml
run demo graphs/demo.xml
# The thesis's four classes with the objects removed, on rooms of the categories where each
# occurs (more rooms than 30 where some hide the object from the sensor).
for spec in "trash bin:0.3:office,kitchen,bathroom,conference_room,corridor:50" "telephone:0.2:office,conference_room:40" \
            "computer mouse:0.2:office:35" "whiteboard wiper:0.2:conference_room:35"; do
  IFS=: read -r cls size places rooms <<< "$spec"
  run "removed_${cls// /_}" graphs/synthetic_removed.xml --set object_class="$cls" --set object_size="$size" \
    --set places="$places" --set test_rooms="$rooms"
done
# Trained on the surroundings (the bins taken out of the training rooms too).
run removed_trash_bin_surroundings graphs/synthetic_removed.xml --set object_class="trash bin" --set object_size=0.3 \
  --set test_rooms=50 --set train_remove_class="trash bin"
run place graphs/place_classify.xml --no-cache
run nyu graphs/nyu_place.xml --no-cache
./build/ctx3d synthesize --out "$R/floor28" --no-progress --set rooms=1 --set rooms_per_scene=28
RUNS+=(floor28)
run floor28_predict graphs/predict_context.xml --no-cache --set scenes="$R/floor28/scenes.txt" \
  --set model="$R/demo/model.ctx3d" --set object_class="trash bin" --set object_size=0.3
echo "results: $R"

python3 scripts/compare_results.py collect "$R" "${RUNS[@]}" -o "$R/results.json"
if [[ $record == 1 ]]; then
  cp "$R/results.json" docs/results.json
  echo "recorded: docs/results.json"
elif [[ ! -f docs/results.json ]]; then
  echo "results: no docs/results.json to compare with; run scripts/results.sh --record" >&2
  exit 1
else
  python3 scripts/compare_results.py compare docs/results.json "$R/results.json"
fi
