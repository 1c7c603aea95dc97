#!/usr/bin/env bash
# A whole graph streamed with chunks (the default, plus --chunks 2000: the features reach
# prediction in parts; training scenes spilled for their balancing) and node after node with
# every scene in memory (--no-stream --no-spill), both from scratch: every result
# file equal byte for byte, every node's metrics (but timings) and infos equal, the
# streamed run's per-scene nodes holding fewer scenes at once, and some scenes chunked.
#   tests/stream_same.sh CTX3D [GRAPH [--set ...]]     exit 0 pass, 1 fail
set -euo pipefail
ctx3d=$(realpath "$1")
root=$(cd "$(dirname "$0")/.." && pwd)
graph=$(realpath "${2:-$root/graphs/synthetic_removed.xml}")
shift $(( $# >= 2 ? 2 : $# ))
sets=("$@")
[ ${#sets[@]} -gt 0 ] || sets=(--set train_rooms=6 --set test_rooms=6)
work=$(mktemp -d /tmp/ctx3d-stream.XXXXXX)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
for mode in streamed whole; do
  extra=(--chunks 2000); [ $mode = whole ] && extra=(--no-stream --no-spill)
  /usr/bin/time -f "%M" -o "$work/$mode.rss" "$ctx3d" run "$graph" --no-cache --no-progress "${extra[@]}" \
    --out "$work/$mode" "${sets[@]}" >"$work/$mode.log" 2>&1 || { tail -20 "$work/$mode.log"; fail "$mode run"; }
done
n=0
while read -r f; do
  cmp -s "$work/streamed/$f" "$work/whole/$f" || fail "$f differs"
  n=$((n + 1))
done < <(cd "$work/streamed" && find . -name '*.json' -o -name '*.csv' -o -name '*.ctx3d' -o -name '*.ply' -o -name '*.txt' | grep -v 'manifest.json')
[ "$n" -gt 0 ] || fail "no result files"
python3 - "$work/streamed/manifest.json" "$work/whole/manifest.json" <<'PY' || fail "the runs differ"
import json, sys
s, w = (json.load(open(p)) for p in sys.argv[1:3])
def timeless(m):
    if isinstance(m, dict):
        return {k: timeless(v) for k, v in m.items() if not (k.endswith("seconds") or k.endswith("_s"))}
    return m
sn = {n["id"]: n for n in s["nodes"]}
wn = {n["id"]: n for n in w["nodes"]}
ok = sn.keys() == wn.keys()
held_s = held_w = streamed = chunked = spilled = 0
for i, n in sn.items():
    sm, wm = timeless(n["metrics"]), timeless(wn[i]["metrics"])
    if n.get("items_made_later"):
        # A source whose scenes its readers made (Context::emit_later) has not seen them:
        # what it reports must agree with the other run, which made them itself.
        same = all(k in wm and all(wm[k].get(x) == y for x, y in v.items()) for k, v in sm.items())
        if not same or any(n["info"].get(k) != v for k, v in n["info"].items() if k in wn[i]["info"]):
            print(f"node {i}: metrics or info differ"); ok = False
    elif sm != wm or n["info"] != wn[i]["info"]:
        print(f"node {i}: metrics or info differ"); ok = False
    streamed += bool(n.get("streamed"))
    chunked += n.get("items_chunked", 0)
    spilled += n.get("items_spilled", 0)
    if wn[i].get("items_spilled"):
        print(f"node {i} spilled with --no-spill"); ok = False
    held_s += n["items_held_peak"]; held_w += wn[i]["items_held_peak"]
print(f"{streamed} nodes streamed, {chunked} node scenes in chunks, {spilled} spilled; values held at once, summed over nodes: "
      f"{held_s} streamed, {held_w} node after node")
if streamed == 0 or held_s >= held_w:
    print("streaming did not hold fewer values"); ok = False
if chunked == 0:
    print("no scene went in chunks"); ok = False
if spilled == 0:
    print("no scene was spilled"); ok = False
sys.exit(0 if ok else 1)
PY
echo "result files equal: $n; peak RSS streamed $(cat "$work/streamed.rss") kB, node after node $(cat "$work/whole.rss") kB"
echo "PASS: streamed and node-after-node runs are equal"
