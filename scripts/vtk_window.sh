# Sourced by the scripts that drive a PCL/VTK viewer under Xvfb (scripts/viewer_screenshot.sh,
# tests/annotate_session.sh). PCL's viewer saves screenshot-<time>.png in the current
# folder on the key 'j'.

# wait_for_vtk_window PID LOG: the viewer's window id once it is up (30 s at most), else
# the log on stderr, the viewer killed, and a failure.
wait_for_vtk_window() {
  local wid=""
  for _ in $(seq 1 60); do
    wid=$(xdotool search --class vtk 2>/dev/null | tail -1 || true)
    [ -n "$wid" ] && { sleep 3; echo "$wid"; return 0; }  # the window is up; let it draw
    sleep 0.5
  done
  echo "the viewer opened no window" >&2
  cat "$2" >&2
  kill "$1" 2>/dev/null
  return 1
}

# take_screenshot WID OUT.png: press 'j' and move the file the viewer wrote to OUT.png.
take_screenshot() {
  rm -f screenshot-*.png
  xdotool key --window "$1" j
  for _ in $(seq 1 20); do ls screenshot-*.png > /dev/null 2>&1 && break; sleep 0.5; done
  local f
  f=$(ls screenshot-*.png 2>/dev/null | head -1 || true)
  [ -n "$f" ] || { echo "the viewer wrote no screenshot" >&2; return 1; }
  mv "$f" "$2"
  rm -f screenshot-*.cam
}
