#!/usr/bin/env python3
"""Two runs' models on the same test scenes, paired: which ranks the objects' context better.

    paired_runs.py A/metrics.json B/metrics.json [--metric "E(5%)"] [--bootstrap 10000] [--seed 1]

Each file is an evaluate.context metrics.json (its "scenes" section holds every scene's
E(5%), AUROC, ... of the model). The two runs must have evaluated the same scenes (the
same rooms, the same candidates: a feature-block or classifier ablation, not a different
test set). Over the scenes with positives in both, it prints the scene-mean of the metric
for A and B, the mean difference B - A with a 95% bootstrap interval (scenes resampled
with replacement, the same resamples for both: a paired interval), and how many scenes
each wins. The pooled metrics rank every candidate of every scene together and cannot be
recomputed from per-scene values; this is the scene-mean (the thesis's per-cloud ranking).
Standard library only. Exit 2 on bad input.
"""
import argparse
import json
import random
import sys


def per_scene(path, metric):
    try:
        with open(path) as f:
            m = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"paired_runs: {path}: {e}")
    scenes = m.get("scenes")
    if not isinstance(scenes, dict) or not scenes:
        print(f"paired_runs: {path}: no 'scenes' section (an evaluate.context metrics.json?)", file=sys.stderr)
        sys.exit(2)
    out = {}
    for scene, s in scenes.items():
        v = s.get(metric)
        if s.get("positives", 0) > 0 and isinstance(v, (int, float)):
            out[scene] = (float(v), float(s.get("candidates", 0)))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--metric", default="E(5%)")
    ap.add_argument("--bootstrap", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    a, b = per_scene(args.a, args.metric), per_scene(args.b, args.metric)
    if set(a) != set(b):
        only = sorted(set(a) ^ set(b))
        print(f"paired_runs: the runs scored different scenes with positives (e.g. {only[:3]}): not a paired comparison",
              file=sys.stderr)
        sys.exit(2)
    for s in a:
        if a[s][1] != b[s][1]:
            print(f"paired_runs: scene {s}: {a[s][1]:.0f} candidates in A, {b[s][1]:.0f} in B: not the same candidates",
                  file=sys.stderr)
            sys.exit(2)
    scenes = sorted(a)
    n = len(scenes)
    if n < 2:
        print("paired_runs: fewer than 2 scenes with positives", file=sys.stderr)
        sys.exit(2)
    d = [b[s][0] - a[s][0] for s in scenes]
    mean = lambda xs: sum(xs) / len(xs)
    rng = random.Random(args.seed)
    boots = sorted(mean([d[rng.randrange(n)] for _ in range(n)]) for _ in range(args.bootstrap))
    lo, hi = boots[int(0.025 * len(boots))], boots[min(len(boots) - 1, int(0.975 * len(boots)))]
    wins_b = sum(x > 0 for x in d)
    wins_a = sum(x < 0 for x in d)
    print(f"{n} scenes with positives; scene-mean {args.metric}: A {mean([a[s][0] for s in scenes]):.3f}, "
          f"B {mean([b[s][0] for s in scenes]):.3f}")
    print(f"B - A: {mean(d):+.3f} [{lo:+.3f}, {hi:+.3f}] (paired bootstrap over scenes, {args.bootstrap} resamples); "
          f"B better in {wins_b} scenes, A in {wins_a}, equal in {n - wins_a - wins_b}")
    verdict = "B above A" if lo > 0 else "B below A" if hi < 0 else "no significant difference (the interval spans 0)"
    print(f"verdict: {verdict}")


if __name__ == "__main__":
    main()
