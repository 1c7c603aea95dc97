#!/usr/bin/env python3
"""scripts/compare_results.py on hand-made tables and a hand-made run folder (ctest)."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "..", "scripts", "compare_results.py")
RECORDED = os.path.join(HERE, "results", "recorded.json")
CHANGED = os.path.join(HERE, "results", "changed.json")


def run(*args):
    p = subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


class Compare(unittest.TestCase):
    def write(self, d, name, table):
        path = os.path.join(d, name)
        with open(path, "w") as f:
            json.dump(table, f)
        return path

    def test_identical_tables_pass(self):
        rc, out = run("compare", RECORDED, RECORDED)
        self.assertEqual(rc, 0, out)
        self.assertIn("5 metrics unchanged", out)

    def test_a_changed_value_fails_naming_run_metric_and_both_values(self):
        rc, out = run("compare", RECORDED, CHANGED)
        self.assertEqual(rc, 1, out)
        self.assertIn("tabletop: evaluate.model.E(5%): recorded 0.424, now 0.425", out)
        # Within 1e-9 (absolute below 1, relative above): not a difference.
        self.assertNotIn("AUROC", out)
        self.assertNotIn("evaluate.candidates", out)
        self.assertIn("1 difference(s)", out)

    def test_tolerance_is_absolute_below_one_and_relative_above(self):
        with tempfile.TemporaryDirectory() as d:
            old = self.write(d, "old.json", {"r": {"small": 0.5, "big": 1e6}})
            within = self.write(d, "within.json", {"r": {"small": 0.5 + 9e-10, "big": 1e6 + 9e-4}})
            beyond = self.write(d, "beyond.json", {"r": {"small": 0.5 + 2e-9, "big": 1e6 + 2e-3}})
            self.assertEqual(run("compare", old, within)[0], 0)
            rc, out = run("compare", old, beyond)
            self.assertEqual(rc, 1)
            self.assertIn("r: small:", out)
            self.assertIn("r: big:", out)

    def test_missing_and_new_metrics_and_runs_are_differences(self):
        with tempfile.TemporaryDirectory() as d:
            old = self.write(d, "old.json", {"a": {"x": 1, "gone": 2}, "b": {"y": 1}})
            new = self.write(d, "new.json", {"a": {"x": 1, "added": 3}, "c": {"y": 1}})
            rc, out = run("compare", old, new)
            self.assertEqual(rc, 1)
            self.assertIn("a: gone: recorded 2, now missing", out)
            self.assertIn("a: added: not recorded, now 3", out)
            self.assertIn("b: recorded, but not in this run", out)
            self.assertIn("c: not recorded", out)
            # null (a NaN) against a number is a change too.
            nul = self.write(d, "nul.json", {"a": {"x": None, "gone": 2}, "b": {"y": 1}})
            rc, out = run("compare", old, nul)
            self.assertEqual(rc, 1)
            self.assertIn("a: x: recorded 1, now None", out)

    def test_collect_reads_manifest_metrics_and_metrics_files(self):
        with tempfile.TemporaryDirectory() as d:
            run_dir = os.path.join(d, "demo")
            os.makedirs(os.path.join(run_dir, "v01"))
            manifest = {"status": "complete", "nodes": [
                {"id": "evaluate", "metrics": {"_": {"model.E(5%)": 0.5, "scenes": 3}}},
                {"id": "read", "metrics": {"s0": {"points": 100}}},
                {"id": "train", "metrics": {}}]}
            self.write(run_dir, "manifest.json", manifest)
            self.write(run_dir, "metrics.json", {"pooled": {"model": {"AUROC": 0.9, "name": "x"}}, "list": [1, 2]})
            self.write(os.path.join(run_dir, "v01"), "validation_metrics.json", {"AP": None})
            out = os.path.join(d, "table.json")
            rc, text = run("collect", d, "demo", "-o", out)
            self.assertEqual(rc, 0, text)
            with open(out) as f:
                table = json.load(f)
            self.assertEqual(table, {"demo": {
                "evaluate.model.E(5%)": 0.5, "evaluate.scenes": 3, "read[s0].points": 100,
                "metrics.json:pooled.model.AUROC": 0.9, "metrics.json:list[0]": 1, "metrics.json:list[1]": 2,
                os.path.join("v01", "validation_metrics.json") + ":AP": None}})
            self.assertEqual(run("compare", out, out)[0], 0)
            # A failed run is refused, never compared.
            manifest["status"] = "failed"
            self.write(run_dir, "manifest.json", manifest)
            rc, text = run("collect", d, "demo")
            self.assertEqual(rc, 2)
            self.assertIn("not a complete run", text)


if __name__ == "__main__":
    unittest.main()
