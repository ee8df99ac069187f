"""tools/m_error_budget.py on hand-made label folders: one-to-one matching in score order, signed residuals,
rotation modulo pi, groups by depth and score, errors for missing folders."""
import math
import os
import sys
import tempfile
import unittest

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))

import m_error_budget as eb  # noqa: E402


def line(x, z, ry, score=None):
    s = f"Car 0.00 0 0.00 0 0 10 10 1.50 1.60 3.90 {x:.2f} 1.60 {z:.2f} {ry:.2f}"
    return s + (f" {score:.4f}" if score is not None else "")


class ErrorBudget(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        d = self.d = self.tmp.name
        for sub in ("gt", "m"):
            os.makedirs(os.path.join(d, sub))
        with open(os.path.join(d, "gt", "000000.txt"), "w") as f:
            f.write("\n".join([line(0.0, 8.0, 0.1), line(5.0, 25.0, 1.5), line(-4.0, 35.0, 0.0)]) + "\n")
        # A far false positive (score 0.99) matches nothing; the 0.95 box takes the car at z = 8; the 0.40 box is
        # nearer that car but it is taken and the others are > 3 m away, so it is unmatched; the 0.80 box is turned
        # by pi (the same box to the BEV IoU, so dry ~ 0).
        m = [line(0.20, 8.30, 0.10, 0.95), line(0.10, 8.10, 0.10, 0.40), line(5.00, 24.50, 1.5 - math.pi, 0.80),
             line(30.0, 60.0, 0.0, 0.99)]
        with open(os.path.join(d, "m", "000000.txt"), "w") as f:
            f.write("\n".join(m) + "\n")

    def tearDown(self):
        self.tmp.cleanup()

    def test_matching_and_residuals(self):
        r = eb.residuals(os.path.join(self.d, "gt"), os.path.join(self.d, "m"), ["000000"], 3.0)
        self.assertEqual(r.shape, (2, 6))
        # (gt z, score, rank, dx, dz, dry); rank counts every box of the frame in score order (the 0.99 one is 0)
        np.testing.assert_allclose(r[0], [8.0, 0.95, 1, 0.2, 0.3, 0.0], atol=1e-6)
        np.testing.assert_allclose(r[1], [25.0, 0.8, 2, 0.0, -0.5, 0.0], atol=2e-3)   # pi-turned: dry ~ 0
        s = eb.summarise(r)
        self.assertEqual(s["boxes"], 2)
        self.assertAlmostEqual(s["median_abs_dz"], 0.4, places=6)
        self.assertAlmostEqual(s["within_025"], 0.0)
        names = [n for n, _ in eb.groups(r)]
        self.assertEqual(names, ["depth 0-10 m", "depth 20-30 m", "score 0.9-1.0", "score 0.7-0.9",
                                 "top 5 of each frame", "all"])
        r1 = eb.residuals(os.path.join(self.d, "gt"), os.path.join(self.d, "m"), ["000000"], 3.0, top=2)
        self.assertEqual(len(r1), 1)   # the 0.99 false positive and the 0.95 box

    def test_cli(self):
        out = os.path.join(self.d, "b.json")
        self.assertEqual(eb.main(["--gt", os.path.join(self.d, "gt"), "--det", os.path.join(self.d, "m"),
                                  "--json", out]), 0)
        self.assertTrue(os.path.exists(out))
        self.assertEqual(eb.main(["--gt", os.path.join(self.d, "nope"), "--det", os.path.join(self.d, "m")]), 1)
        self.assertEqual(eb.main(["--gt", os.path.join(self.d, "gt"), "--det", os.path.join(self.d, "m"),
                                  "--radius", "0.01"]), 1)


if __name__ == "__main__":
    unittest.main()
