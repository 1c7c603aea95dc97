#!/usr/bin/env python3
"""scripts/pool_place_runs.py on hand-made run folders (ctest)."""
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "..", "scripts", "pool_place_runs.py")


def run(*args):
    p = subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def write_places(d, name, rows):
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name + "_places.csv"), "w") as f:
        f.write("scene,true_place,predicted_place,p.office\n")
        for scene, true, pred in rows:
            f.write(f"{scene},{true},{pred},0.5\n")


class Pool(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.a = os.path.join(self.tmp.name, "a")
        self.b = os.path.join(self.tmp.name, "b")
        # Run a: 4 rooms; learned right on all, geometry on the first only.
        write_places(self.a, "learned", [(f"r{i}", "office", "office") for i in range(4)])
        write_places(self.a, "geometry", [("r0", "office", "office")] + [(f"r{i}", "office", "kitchen") for i in (1, 2, 3)])
        # Run b: 4 other rooms; geometry right on all, learned on two.
        write_places(self.b, "learned", [("s0", "bathroom", "bathroom"), ("s1", "bathroom", "bathroom"),
                                         ("s2", "bathroom", "office"), ("s3", "bathroom", "office")])
        write_places(self.b, "geometry", [(f"s{i}", "bathroom", "bathroom") for i in range(4)])

    def tearDown(self):
        self.tmp.cleanup()

    def test_pooled_counts_accuracy_and_mcnemar(self):
        rc, out = run("learned", "geometry", self.a, self.b, "--bootstrap", "2000")
        self.assertEqual(rc, 0, out)
        self.assertIn("rooms 8 from 2 runs", out)
        self.assertIn("learned 0.750  geometry 0.625", out)
        self.assertIn("difference +0.125 [", out)
        # b = 3 (r1-r3), c = 2 (s2, s3): exact two-sided p = 2 * (1 + 5 + 10) / 32 = 1.
        self.assertIn("b 3 (only learned right), c 2 (only geometry right), exact McNemar p 1", out)

    def test_one_sided_rooms_give_a_small_p(self):
        rc, out = run("learned", "geometry", self.a)  # b = 3, c = 0: p = 2 / 8
        self.assertEqual(rc, 0, out)
        self.assertIn("exact McNemar p 0.25", out)
        # Differences 0, 1, 1, 1: every resample's mean lies in [0, 1], and the interval
        # holds the observed +0.75.
        lo, hi = (float(x) for x in out.split("[")[1].split("]")[0].split(","))
        self.assertTrue(0 <= lo <= 0.75 <= hi <= 1, out)

    def test_the_same_room_in_two_runs_is_refused(self):
        rc, out = run("learned", "geometry", self.a, self.a)
        self.assertEqual(rc, 2)
        self.assertIn("room 'r0' is in both", out)

    def test_missing_file_and_mismatched_rooms_are_refused(self):
        rc, out = run("learned", "geometry", self.a, os.path.join(self.tmp.name, "none"))
        self.assertEqual(rc, 2)
        self.assertIn("learned_places.csv", out)
        write_places(self.b, "combined", [("s0", "bathroom", "bathroom")])
        rc, out = run("combined", "geometry", self.b)
        self.assertEqual(rc, 2)
        self.assertIn("scored different rooms", out)

    def test_reference_from_other_runs_pairs_two_variants_room_by_room(self):
        # A variant of run a: learned wrong on r0 only. Against a's learned: b = 0, c = 1.
        v = os.path.join(self.tmp.name, "variant")
        write_places(v, "learned", [("r0", "office", "kitchen")] + [(f"r{i}", "office", "office") for i in (1, 2, 3)])
        rc, out = run("learned", "learned", v, "--reference-runs", self.a, "--bootstrap", "2000")
        self.assertEqual(rc, 0, out)
        self.assertIn("learned 0.750  learned (reference runs) 1.000", out)
        self.assertIn("b 0 (only learned right), c 1 (only learned (reference runs) right)", out)
        rc, out = run("learned", "learned", v)
        self.assertEqual(rc, 2)
        self.assertIn("--reference-runs", out)
        rc, out = run("learned", "learned", v, self.b, "--reference-runs", self.a)
        self.assertEqual(rc, 2)
        self.assertIn("one per run", out)
        rc, out = run("learned", "learned", v, "--reference-runs", self.b)
        self.assertEqual(rc, 2)
        self.assertIn("scored different rooms", out)


if __name__ == "__main__":
    unittest.main()
