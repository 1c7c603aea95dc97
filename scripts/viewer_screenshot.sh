#!/usr/bin/env bash
# A screenshot of a cloud as pcl_viewer shows it, headless: run under Xvfb, e.g.
#   xvfb-run -a -s "-screen 0 1280x1024x24" scripts/viewer_screenshot.sh CLOUD.pcd OUT.png
# pcl_viewer saves a screenshot on the key 'j'; xdotool presses it once the window is up.
set -euo pipefail
cloud=$(readlink -f "$1")
out=$(readlink -f "$(dirname "$2")")/$(basename "$2")
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
pcl_viewer "$cloud" -bc 1,1,1 -ps 2 > viewer.log 2>&1 &
pid=$!
wid=""
for _ in $(seq 1 60); do
  wid=$(xdotool search --class vtk 2>/dev/null | tail -1 || true)
  [ -n "$wid" ] && break
  sleep 0.5
done
[ -n "$wid" ] || { echo "pcl_viewer opened no window" >&2; cat viewer.log >&2; kill "$pid" 2>/dev/null; exit 1; }
sleep 3  # let it draw the cloud
xdotool key --window "$wid" j
for _ in $(seq 1 20); do
  ls screenshot-*.png > /dev/null 2>&1 && break
  sleep 0.5
done
kill "$pid" 2>/dev/null || true
f=$(ls screenshot-*.png 2>/dev/null | head -1 || true)
[ -n "$f" ] || { echo "pcl_viewer wrote no screenshot" >&2; cat viewer.log >&2; exit 1; }
mv "$f" "$out"
echo "$out"
