"""tools/cascade_oracle.py on a hand-made world: M's boxes are off in x or z by known amounts and V moves each
exactly half-way to the ground truth, so the oracles, the gain (2) and its correlation (1) are known by hand."""
import os
import sys
import tempfile
import types
import unittest

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))

import cascade_oracle as O  # noqa: E402
from test_cascade_policy import line  # noqa: E402

SNVC = os.path.join(os.environ.get("SNVC_BUILD_DIR", os.path.join(REPO, "build")), "snvc")


def world(d, n=24):
    """n frames, each a near car (z 10, M 0.5 + 0.02 i m too deep) and a far one (z 30, M 0.4 + 0.02 i m to the
    right); V half-way. Exact in the files' 2 decimals."""
    for sub in ("gt", "m", "v"):
        os.makedirs(os.path.join(d, sub))
    ids = [f"{i:06d}" for i in range(n)]
    for i, fid in enumerate(ids):
        xn, xf = -2.0 + 0.1 * i, 3.0 - 0.1 * i
        dz, dx = 0.5 + 0.02 * i, 0.4 + 0.02 * i
        with open(os.path.join(d, "gt", fid + ".txt"), "w") as f:
            f.write(line(xn, 10.0, 0.3) + "\n" + line(xf, 30.0, 1.2) + "\n")
        with open(os.path.join(d, "m", fid + ".txt"), "w") as f:
            f.write(line(xn, 10.0 + dz, 0.3, 0.9) + "\n" + line(xf + dx, 30.0, 1.2, 0.8) + "\n")
        with open(os.path.join(d, "v", fid + ".txt"), "w") as f:
            f.write(line(xn, 10.0 + dz / 2, 0.3, 0.9) + "\n" + line(xf + dx / 2, 30.0, 1.2, 0.8) + "\n")
    with open(os.path.join(d, "split.txt"), "w") as f:
        f.write("".join(i + "\n" for i in ids))
    return ids


class Statistics(unittest.TestCase):
    def test_gain_of_a_half_way_move_is_two(self):
        need = np.array([0.5, 0.7, -0.2, 1.1])
        c, g, left = O.gain_stats(need, need / 2)
        self.assertAlmostEqual(c, 1.0, places=12)
        self.assertAlmostEqual(g, 2.0, places=12)
        self.assertAlmostEqual(left, 0.0, places=12)
        c, g, left = O.gain_stats(need, np.zeros(4))  # V never moves: no gain defined, M's error left
        self.assertTrue(np.isnan(g))
        self.assertAlmostEqual(left, 0.6, places=12)

    def test_matching_and_v_rows(self):
        with tempfile.TemporaryDirectory() as d:
            ids = world(d, 3)
            fr = O.match(os.path.join(d, "gt"), os.path.join(d, "m"), ids, 3.0)
            self.assertTrue(all(g is not None for rows in fr.values() for _, _, g in rows))
            r = O.vernier_rows(fr, os.path.join(d, "v"), ids, "top:2")
            self.assertEqual(r.shape, (6, 5))
            np.testing.assert_allclose(r[:, 3:], r[:, 1:3] / 2, atol=1e-9)  # V's error is half of M's
            # A V file with a line missing is an error naming it.
            with open(os.path.join(d, "v", ids[1] + ".txt")) as f:
                first = f.readline()
            with open(os.path.join(d, "v", ids[1] + ".txt"), "w") as f:
                f.write(first)
            with self.assertRaisesRegex(O.DataError, ids[1] + r"\.txt: 1 lines, the budget selects 2"):
                O.vernier_rows(fr, os.path.join(d, "v"), ids, "top:2")


@unittest.skipUnless(os.path.exists(SNVC), f"needs the snvc program ({SNVC})")
class Ceilings(unittest.TestCase):
    def test_oracles_and_the_report(self):
        with tempfile.TemporaryDirectory() as d:
            ids = world(d)
            a = types.SimpleNamespace(snvc=SNVC, gt=os.path.join(d, "gt"))
            fr = O.match(a.gt, os.path.join(d, "m"), ids, 3.0)
            work = os.path.join(d, "work")
            os.makedirs(work)
            m = O.variant(fr, ids, lambda f, g: None, None, work, a)["3d"]["moderate"]
            xz = O.variant(fr, ids, lambda f, g: f.__setitem__(O.X, g["x"]) or f.__setitem__(O.Z, g["z"]), None,
                           work, a)["3d"]["moderate"]
            self.assertLess(m, 50.0)   # every box 0.4-0.96 m off
            self.assertGreater(xz, 99.0)  # the ground truth's boxes but for the rounding of the files
            md = os.path.join(d, "oracle.md")
            self.assertEqual(O.main(["--gt", a.gt, "--m", os.path.join(d, "m"), "--split", os.path.join(d, "split.txt"),
                                     "--v", os.path.join(d, "v"), "--budget", "top:2", "--snvc", SNVC,
                                     "--markdown", md]), 0)
            with open(md) as f:
                text = f.read()
            self.assertIn("| x, z from the ground truth (top:2) |", text)
            # The near cars (10-20 m) need z only, the far ones (30+ m) x only; V's move is half of it: gain 2.
            near = (r"\| 10-20 m \| 24 \| 0\.000 → 0\.000 m \| [0-9.]+ → [0-9.]+ m \| 0\.000 / [0-9.]+ m \| "
                    r"nan, nan, 0\.000 m \| 1\.00, 2\.00, 0\.000 m \|")
            far = (r"\| 30\+ m \| 24 \| [0-9.]+ → [0-9.]+ m \| 0\.000 → 0\.000 m \| [0-9.]+ / 0\.000 m \| "
                   r"1\.00, 2\.00, 0\.000 m \| nan, nan, 0\.000 m \|")
            self.assertRegex(text, near)
            self.assertRegex(text, far)
            self.assertEqual(O.main(["--gt", a.gt, "--m", os.path.join(d, "nowhere"), "--split",
                                     os.path.join(d, "split.txt"), "--snvc", SNVC]), 1)


if __name__ == "__main__":
    unittest.main()
