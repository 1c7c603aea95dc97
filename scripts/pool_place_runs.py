#!/usr/bin/env python3
"""Two place methods paired on the rooms of several place_classify runs, pooled.

    pool_place_runs.py METHOD REFERENCE RUN_DIR [RUN_DIR ...] [--suffix _removed]
                       [--reference-runs RUN_DIR ...] [--bootstrap 20000] [--seed 1]

place.compare pairs methods within one run; fresh test sets come from separate runs
(--set synth_test.first=...), so a pooled test needs their rooms together. Each run
folder holds <method><suffix>_places.csv (scene, true_place, predicted_place, ...);
--suffix _removed takes the cut rooms (learned_removed_places.csv). A room (scene id) may
appear in one run only: the same room twice would count its evidence twice.
--reference-runs reads REFERENCE from other runs, one per RUN_DIR in the same order, on
the same rooms: two variants of the graph (say training_set=mine against the default),
the same method or another, paired room by room.

Prints the rooms, both accuracies, the difference METHOD - REFERENCE with a percentile
95% interval from a paired bootstrap over rooms (the same resample for both), b (rooms
only METHOD names right), c (only REFERENCE) and the exact two-sided McNemar p.
Standard library only. Exit 2 on bad input.
"""
import argparse
import csv
import random
import sys
from math import comb


def fail(msg):
    print(f"pool_place_runs: {msg}", file=sys.stderr)
    sys.exit(2)


def right_per_room(run, name):
    path = f"{run}/{name}_places.csv"
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    if not rows or not {"scene", "true_place", "predicted_place"} <= set(rows[0]):
        fail(f"{path}: no rows with scene, true_place, predicted_place (a place.classify or place.score file?)")
    out = {}
    for r in rows:
        if r["scene"] in out:
            fail(f"{path}: room '{r['scene']}' twice")
        out[r["scene"]] = r["true_place"] == r["predicted_place"]
    return out


def mcnemar_exact(b, c):
    m = b + c
    if m == 0:
        return 1.0
    return min(1.0, 2 * sum(comb(m, i) for i in range(min(b, c) + 1)) / 2 ** m)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("method")
    ap.add_argument("reference")
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--suffix", default="", help="'_removed' for the cut rooms")
    ap.add_argument("--reference-runs", nargs="+", default=None,
                    help="read REFERENCE from these runs (one per run, same order, same rooms)")
    ap.add_argument("--bootstrap", type=int, default=20000)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    if a.bootstrap < 100:
        fail("--bootstrap must be at least 100")
    if a.reference_runs is not None and len(a.reference_runs) != len(a.runs):
        fail(f"--reference-runs names {len(a.reference_runs)} runs for {len(a.runs)}: give one per run, in the same order")
    if a.reference_runs is None and a.method == a.reference:
        fail(f"{a.method} against itself in the same runs: give --reference-runs for another variant")
    refs = a.reference_runs or a.runs
    A, B, origin = {}, {}, {}
    for run, ref in zip(a.runs, refs):
        ra = right_per_room(run, a.method + a.suffix)
        rb = right_per_room(ref, a.reference + a.suffix)
        if set(ra) != set(rb):
            where = run if ref == run else f"{run} and {ref}"
            fail(f"{where}: {a.method} and {a.reference} scored different rooms")
        for s in ra:
            if s in origin:
                fail(f"room '{s}' is in both {origin[s]} and {run}: pool disjoint test sets only")
            origin[s] = run
        A.update(ra)
        B.update(rb)
    rooms = sorted(A)
    n = len(rooms)
    d = [int(A[s]) - int(B[s]) for s in rooms]
    b = sum(x > 0 for x in d)
    c = sum(x < 0 for x in d)
    rng = random.Random(a.seed)
    means = sorted(sum(d[rng.randrange(n)] for _ in range(n)) / n for _ in range(a.bootstrap))
    lo, hi = means[int(0.025 * a.bootstrap)], means[int(0.975 * a.bootstrap)]
    acc_a = sum(A.values()) / n
    acc_b = sum(B.values()) / n
    ref = a.reference + a.suffix + (" (reference runs)" if a.reference_runs else "")
    print(f"rooms {n} from {len(a.runs)} runs")
    print(f"{a.method}{a.suffix} {acc_a:.3f}  {ref} {acc_b:.3f}")
    print(f"difference {acc_a - acc_b:+.3f} [{lo:+.3f}, {hi:+.3f}] (paired percentile bootstrap, "
          f"{a.bootstrap} resamples, seed {a.seed})")
    print(f"b {b} (only {a.method}{a.suffix} right), c {c} (only {ref} right), exact McNemar p {mcnemar_exact(b, c):.3g}")


if __name__ == "__main__":
    main()
