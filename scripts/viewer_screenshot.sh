#!/usr/bin/env bash
# A screenshot of a cloud as pcl_viewer shows it, headless: run under Xvfb, e.g.
#   xvfb-run -a -s "-screen 0 1280x1024x24" scripts/viewer_screenshot.sh CLOUD.pcd OUT.png
# pcl_viewer saves a screenshot on the key 'j'; xdotool presses it once the window is up.
set -euo pipefail
source "$(dirname "$(readlink -f "$0")")/vtk_window.sh"
cloud=$(readlink -f "$1")
out=$(readlink -f "$(dirname "$2")")/$(basename "$2")
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
pcl_viewer "$cloud" -bc 1,1,1 -ps 2 > viewer.log 2>&1 &
pid=$!
wid=$(wait_for_vtk_window "$pid" viewer.log)
take_screenshot "$wid" "$out" || { cat viewer.log >&2; kill "$pid" 2>/dev/null; exit 1; }
kill "$pid" 2>/dev/null || true
echo "$out"
