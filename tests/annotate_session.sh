#!/usr/bin/env bash
# Drives `ctx3d annotate` under Xvfb the way a user would (xdotool), for the tests:
#   xvfb-run -a -s "-screen 0 1280x1024x24" tests/annotate_session.sh CTX3D SCENE CENTRES OUTDIR [reopen]
# session: screenshot (before.png), shift+click 2 points (class 1), 'n', 2 more (class 2),
#          'd' (undo the last), screenshot (after.png), 'q'.
# reopen:  open and quit at once (the tool must load CENTRES and leave it as it was).
set -euo pipefail
source "$(dirname "$(readlink -f "$0")")/../scripts/vtk_window.sh"
ctx3d=$1 scene=$2 centres=$3 out=$(readlink -f "$4") mode=${5:-session}
mkdir -p "$out"
cd "$out"
"$ctx3d" annotate "$scene" --out "$centres" --classes mug,bowl --radius 0.05 > tool.log 2>&1 &
pid=$!
wid=$(wait_for_vtk_window "$pid" tool.log)
shot() { take_screenshot "$wid" "$1"; }
pick() {
  xdotool mousemove --window "$wid" "$1" "$2"
  xdotool keydown shift click 1 keyup shift
  sleep 0.7
}
if [ "$mode" = session ]; then
  shot before.png
  pick 320 256
  pick 360 300
  xdotool key --window "$wid" n
  pick 280 220
  pick 250 300
  xdotool key --window "$wid" d
  sleep 1
  shot after.png
fi
xdotool key --window "$wid" q 2>/dev/null || true  # the window may be gone before the key-up
for _ in $(seq 1 20); do kill -0 "$pid" 2> /dev/null || break; sleep 0.5; done
kill "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
cat tool.log
