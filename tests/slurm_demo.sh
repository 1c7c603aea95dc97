#!/usr/bin/env bash
# The demo graph on a private single-node Slurm (scripts/slurm_local.sh): `ctx3d slurm` writes
# a 4-task job array (one --shard each, into a shared cache) and a gather job (afterok on the
# array); the gather's metrics must equal a local run's bit for bit, every per-scene node of
# the gather must be reused from the shards, and its manifest must name the shard that
# computed each scene. Prints the wall times of both (docs/scale.md quotes them).
# A graph with a <sweep> (graphs/sweep.xml) also gets the variant array between them: every
# variant's nodes must then be reused in the gather, each named with the variant shard
# that computed it, and sweep.csv must equal the local run's.
#   tests/slurm_demo.sh CTX3D [GRAPH [--set NAME=VALUE ...]]
#                                          exit 0 pass, 1 fail, 77 skip (no Slurm or not root)
set -euo pipefail
ctx3d=$(realpath "$1")
root=$(cd "$(dirname "$0")/.." && pwd)
graph=$(realpath "${2:-$root/graphs/demo.xml}")
shift $(($# < 2 ? $# : 2))
sets=("$@")  # graph variables for both runs (a bigger demo: --set train_rooms=20 --set test_rooms=20)
harness=$root/scripts/slurm_local.sh
work=$(mktemp -d /tmp/ctx3d-slurm.XXXXXX)  # short: the munge socket's path must fit a socket name
chmod 711 "$work"  # munged wants every folder above its socket searchable by all
cleanup() { bash "$harness" stop "$work/s" >/dev/null 2>&1 || true; rm -rf "$work"; }
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
fail() {
  echo "FAIL: $*" >&2
  for f in "$work"/scripts/logs/*.log "$work"/s/slurmctld.log; do
    [ -f "$f" ] && { echo "----- $f (last 30 lines)"; tail -n 30 "$f"; }
  done >&2
  exit 1
}

rc=0
bash "$harness" start "$work/s" || rc=$?
[ "$rc" = 77 ] && { echo "SKIP: no local Slurm" >&2; exit 77; }
[ "$rc" = 0 ] || exit 1
eval "$(bash "$harness" env "$work/s")"

# The reference: one local run on both cores, computing everything.
t0=$(date +%s.%N)
"$ctx3d" run "$graph" ${sets[@]+"${sets[@]}"} --no-cache --no-progress --out "$work/local" >"$work/local.log" 2>&1 || { cat "$work/local.log"; fail "local run"; }
t1=$(date +%s.%N)

# Two cores per task (CTX3D_SLURM_CPUS), as the local run has: on a 2-core machine the
# shards then run one after another.
"$ctx3d" slurm "$graph" ${sets[@]+"${sets[@]}"} --tasks 4 --cpus "${CTX3D_SLURM_CPUS:-2}" --cache "$work/cache" --out "$work/gather" --scripts "$work/scripts"
submitted=$(sh "$work/scripts/submit.sh") || fail "submit"
echo "$submitted"
gather=$(echo "$submitted" | sed -n 's/.*gather \([0-9]*\);.*/\1/p')
[ -n "$gather" ] || fail "no gather job id in: $submitted"
# Wait for the gather job to end (it is cancelled when a shard fails: afterok).
state=
for _ in $(seq 3600); do
  state=$(scontrol -o show job "$gather" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2) || true
  case "$state" in COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY) break ;; esac
  sleep 0.5
done
t2=$(date +%s.%N)
[ "$state" = COMPLETED ] || fail "gather job $gather: ${state:-unknown state} after up to 30 min"
[ -f "$work/gather/manifest.json" ] || fail "the gather job wrote no run folder"

python3 - "$work/local/manifest.json" "$work/gather/manifest.json" "$work"/gather.shards/*/manifest.json <<'PY' || fail "the gather differs from the local run"
import json, sys
local, gather = (json.load(open(p)) for p in sys.argv[1:3])
runs = [json.load(open(p)) for p in sys.argv[3:]]
shard_runs = [r for r in runs if not r["shard"].endswith("by variant")]
variant_runs = [r for r in runs if r["shard"].endswith("by variant")]
deferred = set(shard_runs[0]["deferred_nodes"]) if shard_runs else set()
ok = gather["status"] == "complete" and len(shard_runs) == 4
variants = [v["name"] for v in local.get("sweep", {}).get("variants", [])]
if len(variants) > 1:  # a sweep: min(4, variants) variant shards, each variant's nodes from one
    if [v["name"] for v in gather.get("sweep", {}).get("variants", [])] != variants:
        print("the gather's sweep lists other variants than the local run's"); ok = False
    ok = ok and len(variant_runs) == min(4, len(variants))
    if len(variant_runs) != min(4, len(variants)):
        print(f"{len(variant_runs)} variant shards for {len(variants)} variants")
    by_variant = set()
    for n in gather["nodes"]:
        if "@" not in n["id"]:
            continue
        whos = list(n["item_origin"].values()) if "item_origin" in n else [n.get("computed_by")]
        if n["status"] != "reused" or not whos or not all(isinstance(o, dict) and o.get("shard", "").endswith("by variant") and "slurm_job" in o for o in whos):
            print(f"node {n['id']}: {n['status']}, computed by {whos}"); ok = False
        else:
            by_variant |= {o["shard"] for o in whos}
    print(f"{len(variants)} variants, computed by variant shards {sorted(by_variant)}")
def timeless(m):  # metrics without the timings (seconds, train_s), which no two runs share
    if isinstance(m, dict):
        return {k: timeless(v) for k, v in m.items() if not (k.endswith("seconds") or k.endswith("_s"))}
    return m
ln = {n["id"]: n for n in local["nodes"]}
gn = {n["id"]: n for n in gather["nodes"]}
shards = set()
for i, n in ln.items():
    g = gn[i]
    lm, gm = timeless(n["metrics"]), timeless(g["metrics"])
    if n.get("items_made_later") or g.get("items_made_later"):
        # A source whose scenes its readers made (Context::emit_later; the local run, not a
        # shard's) has not seen them: what it reports must agree with the other run's.
        few, full = (lm, gm) if n.get("items_made_later") else (gm, lm)
        if not all(k in full and all(full[k].get(x) == y for x, y in v.items()) for k, v in few.items()):
            print(f"node {i}: metrics differ"); ok = False
    elif lm != gm:
        print(f"node {i}: metrics differ"); ok = False
    if n["info"] != g["info"]:
        print(f"node {i}: info differs"); ok = False
    if "item_origin" in g and i not in deferred:  # per-scene work of the shards: reused, never redone
        if g["status"] != "reused":
            print(f"node {i}: {g['status']}, not reused from the shards"); ok = False
        for scene, o in g["item_origin"].items():
            if "@" in i:  # a variant's node: checked above
                continue
            if not (isinstance(o, dict) and o.get("shard", "").endswith("/4") and "slurm_job" in o):
                print(f"node {i} scene {scene}: computed by {o}"); ok = False
            else:
                shards.add(o["shard"])
print(f"{len(ln)} nodes with equal metrics; {len(deferred)} left to the gather; scenes computed by shards {sorted(shards)}")
sys.exit(0 if ok and len(shards) >= 2 else 1)
PY
# The result files too, byte for byte (the model, the tables, the heat maps).
(cd "$work/local" && find . -name '*.json' -o -name '*.csv' -o -name '*.ctx3d' -o -name '*.ply' -o -name '*.txt') |
  grep -v 'manifest.json\|run.log\|^\./sweep.csv$' |
  while read -r f; do cmp "$work/local/$f" "$work/gather/$f" || fail "$f differs"; done
# A sweep's table holds each variant's training time: equal but for the timing columns.
if [ -f "$work/local/sweep.csv" ]; then
  python3 - "$work/local/sweep.csv" "$work/gather/sweep.csv" <<'PY' || fail "sweep.csv differs"
import csv, sys
def timeless(p):
    rows = list(csv.reader(open(p)))
    keep = [i for i, h in enumerate(rows[0]) if not (h.endswith("_s") or h.endswith("seconds"))]
    return [[r[i] for i in keep] for r in rows]
a, b = (timeless(p) for p in sys.argv[1:3])
print(f"sweep.csv: {len(a) - 1} variants, equal but for timings" if a == b else "sweep.csv differs")
sys.exit(0 if a == b else 1)
PY
fi
echo "result files equal: $(cd "$work/local" && find . -name '*.csv' -o -name '*.ctx3d' -o -name '*.ply' -o -name 'metrics.json' | wc -l)"
echo "shared cache: $(du -sh "$work/cache" | cut -f1)"
for f in "$work"/scripts/logs/*.log; do echo "$(basename "$f" .log): $(grep -o 'done in [0-9.]* s' "$f")"; done
python3 -c "import sys; l, s = float(sys.argv[2]) - float(sys.argv[1]), float(sys.argv[3]) - float(sys.argv[2]); print(f'local run {l:.1f} s; 4 shards + gather on Slurm {s:.1f} s ({s / l:.2f}x)')" "$t0" "$t1" "$t2"
echo "PASS: the Slurm run equals the local run"
