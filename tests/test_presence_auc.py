#!/usr/bin/env python3
"""scripts/presence_auc.py on a hand-made run folder (ctest)."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "..", "scripts", "presence_auc.py")


def run(*args):
    p = subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


class PresenceAuc(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = self.tmp.name
        # Four rooms. The sink is in r0 and r1: its max separates them perfectly (AUC 1),
        # its sc inverts them (AUC 0), its top10 ties everywhere (0.5). Every room holds a
        # trash bin, so it has no AUC.
        feats = [("r0", 0.1, 0.5, 0.9), ("r1", 0.2, 0.5, 0.8), ("r2", 0.3, 0.5, 0.2), ("r3", 0.4, 0.5, 0.1)]
        with open(os.path.join(self.d, "test_room_features.csv"), "w") as f:
            f.write("scene,place,ctx.sink.sc,ctx.sink.top10,ctx.sink.max,ctx.trash_bin.sc,ctx.trash_bin.top10,ctx.trash_bin.max\n")
            for room, sc, top, mx in feats:
                f.write(f"{room},kitchen,{sc},{top},{mx},0.5,0.5,0.5\n")
        rooms = {r: {"Sc": {"sink": 1.0 if r in ("r0", "r1") else 0.0, "trash bin": 1.0}} for r, *_ in feats}
        with open(os.path.join(self.d, "presence_places.json"), "w") as f:
            json.dump({"rooms": rooms}, f)

    def tearDown(self):
        self.tmp.cleanup()

    def test_auc_per_statistic_and_a_class_every_room_holds(self):
        rc, out = run(self.d)
        self.assertEqual(rc, 0, out)
        lines = {l.split()[0]: l.split() for l in out.splitlines()[2:]}
        self.assertEqual(lines["sink"], ["sink", "2", "0.00", "0.50", "1.00"])
        self.assertEqual(lines["trash_bin"], ["trash_bin", "4", "-", "-", "-"])
        self.assertEqual(lines["mean"], ["mean", "0.00", "0.50", "1.00"])

    def test_bad_input_is_refused(self):
        rc, out = run(self.d, "--stats", "cov42")
        self.assertEqual(rc, 2)
        self.assertIn("no statistic 'cov42'", out)
        rc, out = run(os.path.join(self.d, "none"))
        self.assertEqual(rc, 2)
        self.assertIn("presence_places.json", out)


if __name__ == "__main__":
    unittest.main()
