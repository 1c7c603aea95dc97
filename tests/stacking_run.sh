#!/usr/bin/env bash
# The stacked feature set through a whole graph (graphs/synthetic_removed.xml, a few
# telephone rooms): every training scene's geo_bins out of fold, every test scene's from
# the fit on all, the column in the model's feature blocks, a metrics file with a real
# E(5%) for the model and geometry_bins_extent beside it.
#   tests/stacking_run.sh CTX3D      exit 0 pass, 1 fail
set -euo pipefail
ctx3d=$(realpath "$1")
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d /tmp/ctx3d-stack.XXXXXX)
trap 'rm -rf "$work"' EXIT
"$ctx3d" run "$root/graphs/synthetic_removed.xml" --no-cache --no-progress --out "$work/run" \
  --set object_class=telephone --set object_size=0.2 --set places=office,conference_room \
  --set train_rooms=4 --set test_rooms=4 --set test_first=3001 --set scan_without=telephone --set train_scan_without=telephone \
  --set feature_set=context_geometry_bins >"$work/log" 2>&1 || { tail -20 "$work/log"; echo "FAIL: the run"; exit 1; }
python3 - "$work/run" <<'PY'
import json, sys
d = sys.argv[1]
m = json.load(open(d + "/manifest.json"))
nodes = {n["id"]: n for n in m["nodes"]}
def fail(msg):
    print("FAIL: " + msg); sys.exit(1)
fit = nodes["bins_fit"]["metrics"]["_"]
if fit["scenes"] != 4 or fit["fits"] != 5: fail("bins_fit: %r" % fit)
tr = nodes["train_features"]["metrics"]; te = nodes["removed_test_features"]["metrics"]
if len(tr) != 4 or any(v["bins_out_of_fold"] != 1 for v in tr.values()): fail("training scenes not out of fold: %r" % tr)
if len(te) != 4 or any(v["bins_out_of_fold"] != 0 for v in te.values()): fail("test scenes out of fold: %r" % te)
if any(k.startswith("train") for k in te) or any(k.startswith("removed") for k in tr): fail("scenes on the wrong side")
model = open(d + "/model.ctx3d", "rb").read()
if b"geo_bins" not in model: fail("the model's feature blocks lack geo_bins")
j = json.load(open(d + "/removed_metrics.json"))
p = j["pooled"]
if not (0 <= p["model"]["E(5%)"] <= 1) or "geometry_bins_extent" not in p: fail("metrics: %r" % list(p))
if j["positives"] <= 0: fail("no positives in the test rooms")
print("PASS: stacked run: training out of fold, test from the fit on all; model E(5%%) %.3f, geometry_bins_extent %.3f"
      % (p["model"]["E(5%)"], p["geometry_bins_extent"]["E(5%)"]))
PY
