#!/usr/bin/env python3
"""Which object classes would tell NYU's scene types apart, if their presence were known?

    kb_class_selection.py [--data ../shared/data] [--classes a,b,...] [--places p,q,...] [--k 8]
                          [--exclude-frames 1-18]

Reads the NYU40 per-frame class lists (kb/nyu40_frame_classes.csv) and asks, for a set of
classes, how well naive Bayes on their presence *and* absence (Laplace-smoothed
p(present | scene type), uniform prior over the places) names each frame's scene type,
every frame left out of the counts it is scored with. It prints the mean recall over the
places (balanced accuracy: bedrooms are a third of the frames) and plain accuracy, first
for the classes given, then for a greedy forward selection among them.

This is the knowledge base alone, an upper bound on what place.score's presence_nb can do
with those classes on NYU frames: perfect context models could not do better than
perfect presence. The frames in ../shared/data/nyu (1 and 9) are left out by default, as
place.kb leaves them out of its statistics. Standard library only.
"""
import argparse
import collections
import csv
import math
import os

# NYU40 names -> the names ctx3d's graphs use (graphs/labels/classes.csv for these).
SYNONYMS = {"refridgerator": "refrigerator", "bookshelf": "shelf", "shelves": "shelf", "television": "monitor"}
PLACES = {"dining_area": "dining_room", "dining room": "dining_room", "living room": "living_room"}
# Classes scene.synthesize makes that NYU40 also labels.
SHARED = ("desk,chair,table,counter,sink,toilet,cabinet,shelf,books,refrigerator,whiteboard,towel,mirror,door,"
          "sofa,monitor,bathtub")


def frames_of(data, places, exclude):
    names = {}
    with open(os.path.join(data, "nyu", "classes40.txt")) as f:
        for line in f:
            i, n = line.split(None, 1)
            names[int(i)] = n.strip()
    out = []
    with open(os.path.join(data, "kb", "nyu40_frame_classes.csv")) as f:
        for r in csv.DictReader(f):
            frame, place = int(r["frame"]), PLACES.get(r["scene_type"], r["scene_type"])
            if frame in exclude or place not in places:
                continue
            present = {SYNONYMS.get(names[int(c)], names[int(c)]) for c in r["class_ids"].split()}
            out.append((place, present))
    return out


def scores(frames, places, classes):
    """Leave-one-frame-out balanced and plain accuracy of presence naive Bayes."""
    n = collections.Counter(p for p, _ in frames)
    k = {p: collections.Counter() for p in places}
    for p, present in frames:
        for c in classes:
            k[p][c] += c in present
    right = collections.Counter()
    for truth, present in frames:
        best = None
        for p in places:
            nn = n[p] - (p == truth)
            if nn <= 0:
                continue
            s = 0.0
            for c in classes:
                q = (k[p][c] - (p == truth and c in present) + 1) / (nn + 2)
                s += math.log(q if c in present else 1 - q)
            if best is None or s > best[0]:
                best = (s, p)
        right[truth] += best[1] == truth
    balanced = sum(right[p] / n[p] for p in places if n[p]) / sum(1 for p in places if n[p])
    return balanced, sum(right.values()) / len(frames)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--data", default=os.path.join(here, "..", "..", "shared", "data"))
    ap.add_argument("--classes", default=SHARED)
    ap.add_argument("--places", default="bathroom,bedroom,classroom,dining_room,kitchen,living_room,office")
    ap.add_argument("--k", type=int, default=8, help="classes to select greedily")
    ap.add_argument("--exclude-frames", default="1-18", help="a-b: frames left out (the shared NYU frames among them)")
    a = ap.parse_args()
    lo, hi = (int(x) for x in a.exclude_frames.split("-"))
    places = a.places.split(",")
    classes = [c.strip() for c in a.classes.split(",") if c.strip()]
    frames = frames_of(a.data, set(places), set(range(lo, hi + 1)))
    print(f"{len(frames)} frames: " + ", ".join(f"{p} {c}" for p, c in collections.Counter(p for p, _ in frames).most_common()))
    b, acc = scores(frames, places, classes)
    print(f"all {len(classes)} classes given: balanced {b:.3f}, accuracy {acc:.3f}")
    chosen = []
    for step in range(min(a.k, len(classes))):
        b, c = max((scores(frames, places, chosen + [c])[0], c) for c in classes if c not in chosen)
        chosen.append(c)
        print(f"{step + 1}: {','.join(chosen)}  balanced {b:.3f}, accuracy {scores(frames, places, chosen)[1]:.3f}")


if __name__ == "__main__":
    main()
