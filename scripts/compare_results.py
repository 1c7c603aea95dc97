#!/usr/bin/env python3
"""Collect the metrics of finished ctx3d runs and compare them with a recorded table.

    compare_results.py collect RESULTS_DIR RUN [RUN ...] [-o FILE]
    compare_results.py compare RECORDED.json NEW.json [--tolerance 1e-9]

The table is JSON: {run: {metric: value}}. A run's metrics are every metric its nodes
reported in manifest.json ("node.metric" for a node that ran once, "node[scene].metric"
per scene) and every number in the run folder's *metrics.json files
("file.json:path.to.value"). Nothing is listed by name, so metrics that stages add or
rename show up by themselves (as a difference, until the table is recorded again).

compare: a value is unchanged when |new - recorded| <= tolerance * max(1, |recorded|),
i.e. absolute below 1 and relative above (counts run to hundreds of thousands). A metric
or run present on one side only is a difference too. Exit 0 when nothing changed, 1 when
something did (each difference on its own line: run, metric, recorded and new value), 2
on bad input. Standard library only, so it runs wherever python3 does.
"""
import argparse
import json
import math
import os
import sys

DEFAULT_TOLERANCE = 1e-9


def _is_value(v):
    # JSON numbers, and null (how a NaN is written); bools are not measurements.
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _flatten(prefix, value, out):
    if isinstance(value, dict):
        for k in sorted(value):
            _flatten(f"{prefix}.{k}" if prefix else str(k), value[k], out)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _flatten(f"{prefix}[{i}]", v, out)
    elif _is_value(value):
        out[prefix] = value


def _is_timing(name):
    # Times a stage measures itself (synthesis seconds, training seconds) vary from run to
    # run on the same inputs; they are measurements of the machine, not results.
    last = name.rsplit(".", 1)[-1]
    return last in ("seconds", "time") or last.endswith("_s") or last.endswith("_seconds")


def run_metrics(run_dir):
    """Every metric of one finished run folder, as {name: value}."""
    manifest_path = os.path.join(run_dir, "manifest.json")
    try:
        with open(manifest_path) as f:
            manifest = json.load(f)
    except (OSError, ValueError) as e:
        raise SystemExit(f"compare_results: cannot read {manifest_path}: {e}")
    if manifest.get("status") != "complete":
        raise SystemExit(f"compare_results: {run_dir} is not a complete run (status {manifest.get('status')!r})")
    out = {}
    for node in manifest.get("nodes", []):
        for key, metrics in sorted((node.get("metrics") or {}).items()):
            for name, v in sorted(metrics.items()):
                if _is_value(v) and not _is_timing(name):
                    out[f"{node['id']}.{name}" if key == "_" else f"{node['id']}[{key}].{name}"] = v
    files = []
    for root, _, names in os.walk(run_dir):
        files += [os.path.join(root, n) for n in names if n.endswith("metrics.json")]
    for path in sorted(files):
        rel = os.path.relpath(path, run_dir)
        try:
            with open(path) as f:
                data = json.load(f)
        except (OSError, ValueError) as e:
            raise SystemExit(f"compare_results: cannot read {path}: {e}")
        flat = {}
        _flatten("", data, flat)
        for k, v in flat.items():
            out[f"{rel}:{k}"] = v
    return out


def collect(results_dir, runs):
    return {run: run_metrics(os.path.join(results_dir, run)) for run in runs}


def _same(old, new, tolerance):
    if old is None or new is None:
        return old is None and new is None
    if math.isinf(old) or math.isinf(new):
        return old == new
    return abs(new - old) <= tolerance * max(1.0, abs(old))


def compare(recorded, new, tolerance=DEFAULT_TOLERANCE):
    """The differences, one line each (empty when nothing changed), and the count compared."""
    lines, compared = [], 0
    for run in sorted(set(recorded) | set(new)):
        if run not in new:
            lines.append(f"{run}: recorded, but not in this run")
            continue
        if run not in recorded:
            lines.append(f"{run}: not recorded (run scripts/results.sh --record)")
            continue
        old_m, new_m = recorded[run], new[run]
        for name in sorted(set(old_m) | set(new_m)):
            if name not in new_m:
                lines.append(f"{run}: {name}: recorded {old_m[name]!r}, now missing")
            elif name not in old_m:
                lines.append(f"{run}: {name}: not recorded, now {new_m[name]!r}")
            else:
                compared += 1
                a, b = old_m[name], new_m[name]
                if not _same(a, b, tolerance):
                    diff = "" if a is None or b is None else f" (difference {b - a:+.3g})"
                    lines.append(f"{run}: {name}: recorded {a!r}, now {b!r}{diff}")
    return lines, compared


def _load(path):
    try:
        with open(path) as f:
            table = json.load(f)
    except (OSError, ValueError) as e:
        raise SystemExit(f"compare_results: cannot read {path}: {e}")
    if not isinstance(table, dict) or not all(isinstance(v, dict) for v in table.values()):
        raise SystemExit(f"compare_results: {path} is not a table {{run: {{metric: value}}}}")
    return table


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("collect", help="write the metrics of finished runs as a table")
    c.add_argument("results_dir")
    c.add_argument("runs", nargs="+")
    c.add_argument("-o", "--output", help="file to write (default: standard output)")
    k = sub.add_parser("compare", help="compare a new table with a recorded one")
    k.add_argument("recorded")
    k.add_argument("new")
    k.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE)
    a = p.parse_args(argv)
    try:
        if a.command == "collect":
            text = json.dumps(collect(a.results_dir, a.runs), indent=1, sort_keys=True) + "\n"
            if a.output:
                with open(a.output, "w") as f:
                    f.write(text)
            else:
                sys.stdout.write(text)
            return 0
        lines, compared = compare(_load(a.recorded), _load(a.new), a.tolerance)
    except SystemExit as e:
        print(e, file=sys.stderr)
        return 2
    for line in lines:
        print(line)
    if lines:
        print(f"compare_results: {len(lines)} difference(s) from {a.recorded} (tolerance {a.tolerance:g})")
        return 1
    print(f"compare_results: {compared} metrics unchanged (tolerance {a.tolerance:g})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
