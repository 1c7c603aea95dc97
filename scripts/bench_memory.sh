#!/usr/bin/env bash
# Peak memory (and wall time) of the runs the memory issue names, each from scratch
# (--no-cache), measured with /usr/bin/time -v, against its target. About 30 minutes on
# 2 cores. Writes runs/bench_memory/table.md and prints it.
#
#   bash scripts/bench_memory.sh              streamed (the default), the floor with --chunks
#   bash scripts/bench_memory.sh --compare    also each run node after node (--no-stream,
#                                             no --chunks), for the before/after column
set -euo pipefail
cd "$(dirname "$0")/.."
compare=0
for arg in "$@"; do
  case $arg in
    --compare) compare=1 ;;
    *) echo "usage: scripts/bench_memory.sh [--compare]" >&2; exit 2 ;;
  esac
done
bash scripts/build.sh >/dev/null
B=runs/bench_memory
mkdir -p "$B"
ctx3d=./build/ctx3d
rows=()
# measure NAME TARGET_GIB ARGS... -> "peak_kB wall_s" of one run
measure() {
  local name=$1; shift
  /usr/bin/time -v "$ctx3d" run "$@" --no-cache --no-progress --out "$B/$name" >"$B/$name.log" 2>&1 ||
    { tail -20 "$B/$name.log"; echo "bench_memory: $name failed" >&2; exit 1; }
  local kb wall
  kb=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$B/$name.log")
  wall=$(python3 -c 'import json,sys; print(round(json.load(open(sys.argv[1]))["wall_s"], 1))' "$B/$name/manifest.json")
  echo "$kb $wall"
}
gib() { python3 -c "print(f'{$1 / 1048576:.2f}')"; }
row() {  # label target_gib target_s name args...
  local label=$1 target=$2 target_s=$3 name=$4; shift 4
  read -r kb wall < <(measure "$name" "$@")
  local before="-"
  if [ "$compare" = 1 ]; then
    # node after node, without chunks
    local args=() skip=0
    for a in "$@"; do
      if [ $skip = 1 ]; then skip=0; continue; fi
      if [ "$a" = --chunks ]; then skip=1; continue; fi
      args+=("$a")
    done
    read -r kb0 wall0 < <(measure "${name}_whole" "${args[@]}" --no-stream)
    before="$(gib "$kb0") GiB, ${wall0} s"
  fi
  local verdict=met
  python3 -c "import sys; sys.exit(0 if $kb / 1048576 <= $target else 1)" || verdict="not met"
  if [ "$target_s" != - ]; then
    python3 -c "import sys; sys.exit(0 if $wall <= $target_s else 1)" || verdict="not met (time)"
  fi
  rows+=("| $label | $(gib "$kb") GiB, ${wall} s | $before | ≤ $target GiB$([ "$target_s" = - ] || echo ", ≤ $target_s s") | $verdict |")
  echo "${rows[-1]}"
}

SR=(graphs/synthetic_removed.xml --set test_styles=open --set test_first=5000 --set feature_set=context_geometry)
row "place_classify.xml" 4 - place graphs/place_classify.xml
row "held-out, one 0.2 m class, 15 rooms (telephone)" 4 - tel15 "${SR[@]}" --set object_class=telephone \
  --set object_size=0.2 --set places=office,conference_room --set test_rooms=15
# evaluate_context.xml on synthetic rooms: 10 training rooms, then 5 and 50 test rooms (the
# first 5 of the same 50), trash bins, at the rooms' 2 cm spacing.
[ -f "$B/train10/scenes.txt" ] || "$ctx3d" synthesize --out "$B/train10" --set rooms=10 --no-progress >"$B/train10.log" 2>&1
[ -f "$B/test50/scenes.txt" ] || "$ctx3d" synthesize --out "$B/test50" --set rooms=50 --set first=5000 --no-progress >"$B/test50.log" 2>&1
grep -v '^#' "$B/test50/scenes.txt" | head -5 >"$B/test50/first5.txt"
EV=(graphs/evaluate_context.xml --set train="$B/train10/scenes.txt" --set labels=auto --set object_class="trash bin"
    --set object_size=0.3 --set reference=floor --set spacing=0.02 --set normal_radius=0.05 --set train_negative_share=0.1)
read -r kb5 _ < <(measure ev5 "${EV[@]}" --set test="$B/test50/first5.txt")
read -r kb50 _ < <(measure ev50 "${EV[@]}" --set test="$B/test50/scenes.txt")
growth=$(python3 -c "print(f'{100 * ($kb50 / $kb5 - 1):.1f}')")
rows+=("| evaluate_context.xml, 5 → 50 synthetic test rooms | $(gib "$kb5") → $(gib "$kb50") GiB (+$growth%) | | < +20% | $(python3 -c "print('met' if $growth < 20 else 'not met')") |")
echo "${rows[-1]}"
# The 5.2-million-point floor: 28 rooms side by side as one scene, a demo-trained model.
[ -f "$B/floor28/scenes.txt" ] || "$ctx3d" synthesize --out "$B/floor28" --set rooms=1 --set rooms_per_scene=28 >"$B/floor28.log" 2>&1
[ -f runs/demo/model.ctx3d ] || "$ctx3d" run graphs/demo.xml --no-progress >"$B/demo.log" 2>&1
row "5.2M-point floor prediction (--chunks 200000)" 3 90 floor graphs/predict_context.xml --chunks 200000 \
  --set scenes="$B/floor28/scenes.txt" --set model=runs/demo/model.ctx3d
{
  echo "| run | peak RSS, wall | node after node (--no-stream) | target | |"
  echo "|---|---|---|---|---|"
  printf '%s\n' "${rows[@]}"
} >"$B/table.md"
echo
cat "$B/table.md"
