#!/usr/bin/env python3
"""Variants of place.score method=calibrated's combination, re-scored from a run of
graphs/place_classify.xml: the standardised class scores z (calibrated_val_places.json:
the validation rooms standardised over themselves; calibrated_places.json: the test rooms)
and the knowledge base (kb.csv). A variant is to be chosen on the validation column; the
test column is for reporting the chosen one once.

  python3 scripts/place_calibrated_variants.py RUN_FOLDER
"""
import collections
import json
import math
import sys


def read_kb(path):
    w, q = collections.defaultdict(dict), collections.defaultdict(dict)
    for line in open(path):
        if line.startswith("#") or line.startswith("object,"):
            continue
        obj, place, weight, _source, likelihood = line.rstrip("\n").split(",")[:5]
        w[obj][place] = float(weight)
        q[obj][place] = float(likelihood)
    return w, q


def main(run):
    w, q = read_kb(f"{run}/kb.csv")
    places = sorted({p for o in w for p in w[o]})

    def centred(table, f, p):  # the class's weight for p minus its mean over the places
        return table[f][p] - sum(table[f].values()) / len(places)

    def logit(f, p):
        x = min(0.99, max(0.01, q[f][p]))
        return math.log(x / (1 - x))

    logit_table = {f: {p: logit(f, p) for p in places} for f in q}
    variants = {
        "centred p(place|object) (method=calibrated)": (lambda f, p: centred(w, f, p), False, True),
        "  the same, normalised per place": (lambda f, p: centred(w, f, p), True, True),
        "  the same, no pairs": (lambda f, p: centred(w, f, p), False, False),
        "  the same, no pairs, normalised": (lambda f, p: centred(w, f, p), True, False),
        "centred p(object|place)": (lambda f, p: centred(q, f, p), False, True),
        "  the same, no pairs ": (lambda f, p: centred(q, f, p), False, False),
        "centred logit p(object|place)": (lambda f, p: centred(logit_table, f, p), False, True),
        "  the same, no pairs  ": (lambda f, p: centred(logit_table, f, p), False, False),
    }
    print(f"{'variant':46s} {'validation':>10s} {'test':>6s}")
    for name, (weight, normalise, pairs) in variants.items():
        acc = []
        for split in ("calibrated_val", "calibrated"):
            rooms = json.load(open(f"{run}/{split}_places.json"))["rooms"]
            right = 0
            for r in rooms.values():
                z = {f: v for f, v in r["z"].items() if pairs or "&" not in f}
                score = {}
                for p in places:
                    s = sum(weight(f, p) * v for f, v in z.items())
                    total = sum(abs(weight(f, p)) for f in z)
                    score[p] = s / total if normalise and total else s
                right += max(places, key=lambda p: score[p]) == r["true_place"]
            acc.append(right / len(rooms))
        print(f"{name:46s} {acc[0]:10.2f} {acc[1]:6.2f}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "runs/place")
