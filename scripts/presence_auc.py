#!/usr/bin/env python3
"""Do a place run's class scores tell which objects a room holds?

    presence_auc.py RUN_DIR [RUN_DIR ...] [--stats sc,top10,max]

For every class and every per-room statistic of its context probabilities in
RUN_DIR/test_room_features.csv (ctx.<class>.<stat>: sc, cov50, cov70, cov90, top10,
top100, max, mean; place.train's features), the area under the ROC curve of that
statistic separating the test rooms that hold the class from those that do not, with
presence read from RUN_DIR/presence_places.json (the ground-truth-presence method's Sc,
1 when a room holds the class). 0.5 is chance; the knowledge base on true presence is
what a statistic of AUC 1 would give. Ties count one half. A class every room holds, or
none, has no AUC (printed as -). The last row is each statistic's mean over the classes
with one. Standard library only. Exit 2 on bad input.
"""
import argparse
import csv
import json
import sys


def fail(msg):
    print(f"presence_auc: {msg}", file=sys.stderr)
    sys.exit(2)


def auc(pos, neg):
    if not pos or not neg:
        return None
    s = 0.0
    for a in pos:
        for b in neg:
            s += 1.0 if a > b else 0.5 if a == b else 0.0
    return s / (len(pos) * len(neg))


def load(run):
    try:
        with open(f"{run}/presence_places.json") as f:
            rooms = json.load(f)["rooms"]
        with open(f"{run}/test_room_features.csv", newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, ValueError, KeyError) as e:
        fail(f"{run}: {e}")
    if not rows:
        fail(f"{run}/test_room_features.csv: no rooms")
    return rooms, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--stats", default="sc,top10,max", help="comma-separated statistics (columns ctx.<class>.<stat>)")
    a = ap.parse_args()
    stats = [s for s in a.stats.split(",") if s]
    for run in a.runs:
        rooms, rows = load(run)
        classes = sorted({k.split(".")[1] for k in rows[0] if k.startswith("ctx.") and k.count(".") == 2})
        if not classes:
            fail(f"{run}/test_room_features.csv: no ctx.<class>.<stat> columns")
        for s in stats:
            if f"ctx.{classes[0]}.{s}" not in rows[0]:
                fail(f"{run}: no statistic '{s}' (columns ctx.<class>.{s})")
        print(f"{run}: {len(rows)} rooms")
        print("class".ljust(14) + "rooms with".rjust(11) + "".join(s.rjust(8) for s in stats))
        sums = {s: [] for s in stats}
        for c in classes:
            name = c.replace("_", " ")
            pos = {s: [] for s in stats}
            neg = {s: [] for s in stats}
            for r in rows:
                room = rooms.get(r["scene"])
                if room is None:
                    fail(f"{run}: room '{r['scene']}' is not in presence_places.json")
                held = room["Sc"].get(name)
                if held is None:
                    fail(f"{run}: presence_places.json has no class '{name}' for room '{r['scene']}'")
                for s in stats:
                    (pos if held > 0.5 else neg)[s].append(float(r[f"ctx.{c}.{s}"]))
            line = c.ljust(14) + str(len(pos[stats[0]])).rjust(11)
            for s in stats:
                v = auc(pos[s], neg[s])
                line += ("-" if v is None else f"{v:.2f}").rjust(8)
                if v is not None:
                    sums[s].append(v)
            print(line)
        print("mean".ljust(25) + "".join((f"{sum(v) / len(v):.2f}" if v else "-").rjust(8) for v in sums.values()))


if __name__ == "__main__":
    main()
