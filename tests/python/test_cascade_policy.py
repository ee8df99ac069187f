"""tools/cascade_policy.py: the policy arithmetic on the cases tests/detect/test_cascade_policy.cpp checks in the
engine (results by hand from the formulas), the check that V's files refine M's, and the calibration on a
hand-made world where V is right exactly where M is wrong (beyond 20 m): the search must find that."""
import contextlib
import io
import math
import os
import sys
import tempfile
import types
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))

import cascade_policy as CP  # noqa: E402
from snvc_train.kitti import DataError  # noqa: E402

SNVC = os.path.join(os.environ.get("SNVC_BUILD_DIR", os.path.join(REPO, "build")), "snvc")


def fields(x, z, ry, score):
    """The 15 numbers after the type of a detection line (alpha recomputed as the engine does)."""
    return [0.0, 0, CP.wrap_pi(ry - math.atan2(x, z)), 100, 150, 200, 250, 1.5, 1.6, 3.9, x, 1.6, z, ry, score]


def line(x, z, ry, score=None):
    s = f"Car 0.00 0 {CP.wrap_pi(ry - math.atan2(x, z)):.2f} 100.00 150.00 200.00 250.00 1.50 1.60 3.90 {x:.2f} " \
        f"1.60 {z:.2f} {ry:.2f}"
    return s + (f" {score:.4f}" if score is not None else "")


class Arithmetic(unittest.TestCase):
    def test_blend_by_score_and_depth(self):
        p = CP.policy_dict(0.4, 20.0, 0.0, 0.5, 0.0)
        o = CP.apply(p, "Car", fields(1.0, 10.0, 0.5, 0.8), fields(1.2, 10.4, 0.7, 0.8))
        self.assertEqual((o[10], o[12], o[13]), (1.0, 10.0, 0.5))             # certain: M's box
        o = CP.apply(p, "Car", fields(1.0, 10.0, 0.5, 0.3), fields(1.2, 10.4, 0.7, 0.3))
        self.assertAlmostEqual(o[10], 1.1, places=12)                         # uncertain by score: half
        self.assertAlmostEqual(o[12], 10.2, places=12)
        self.assertAlmostEqual(o[13], 0.6, places=12)
        self.assertAlmostEqual(o[2], 0.6 - math.atan2(1.1, 10.2), places=12)
        o = CP.apply(p, "Car", fields(1.0, 25.0, 0.5, 0.9), fields(1.2, 26.0, 0.5, 0.9))
        self.assertAlmostEqual(o[12], 25.5, places=12)                        # uncertain by depth
        self.assertEqual(o[14], 0.9)

    def test_rotation_blends_across_pi_and_rescoring(self):
        o = CP.apply(CP.policy_dict(0, 1e9, 0.5, 0.5, 0), "Car", fields(0, 10, math.pi - 0.1, 0.5),
                     fields(0, 10, -math.pi + 0.1, 0.5))
        self.assertAlmostEqual(abs(o[13]), math.pi, places=12)
        o = CP.apply(CP.policy_dict(0, 1e9, 1, 1, 0.2), "Car", fields(1.0, 10.0, 0.5, 0.6),
                     fields(1.12, 10.16, 0.5, 0.6))
        self.assertAlmostEqual(o[14], 0.6 * math.exp(-1.0), places=12)       # d = 0.2 m = tau
        self.assertEqual(CP.apply(CP.policy_dict(0, 1e9, 1, 1, 0.2), "Car", fields(1, 10, 0.5, 0.6), None)[14], 0.6)

    def test_wrap_pi_reduces_huge_angles(self):
        self.assertAlmostEqual(CP.wrap_pi(1e30), math.remainder(1e30, 2 * math.pi), places=9)
        self.assertAlmostEqual(CP.wrap_pi(3 * math.pi + 0.5), -math.pi + 0.5, places=12)


class Files(unittest.TestCase):
    def test_v_must_refine_m(self):
        with tempfile.TemporaryDirectory() as d:
            for sub in ("m", "v"):
                os.makedirs(os.path.join(d, sub))
            with open(os.path.join(d, "m", "000000.txt"), "w") as f:
                f.write(line(1.0, 10.0, 0.5, 0.9) + "\n" + line(3.0, 30.0, 0.5, 0.4) + "\n")
            with open(os.path.join(d, "v", "000000.txt"), "w") as f:
                f.write(line(1.1, 10.3, 0.6, 0.9) + "\n")
            frames = CP.load(os.path.join(d, "m"), os.path.join(d, "v"), ["000000"], "top:1")
            self.assertIsNone(frames["000000"][1][2])                        # outside the budget
            with self.assertRaisesRegex(DataError, "1 lines, the budget selects 2"):
                CP.load(os.path.join(d, "m"), os.path.join(d, "v"), ["000000"], "top:2")
            with open(os.path.join(d, "v", "000000.txt"), "w") as f:
                f.write(line(1.1, 10.3, 0.6, 0.8) + "\n")                    # another score: another box
            with self.assertRaisesRegex(DataError, r"000000.txt:1: not a refinement"):
                CP.load(os.path.join(d, "m"), os.path.join(d, "v"), ["000000"], "top:1")
            with self.assertRaisesRegex(DataError, "'top:K' only"):
                CP.budget_count("beyond:20", 3)


@unittest.skipUnless(os.path.exists(SNVC), f"needs the snvc program ({SNVC})")
class Calibration(unittest.TestCase):
    def test_the_search_trusts_v_where_it_is_right(self):
        # 24 frames (48 cars: the devkit's 40 recall steps need >= 40 cars to reach 100), each with a near car (z 10)
        # and a far one (z 30). M: near exact, far 1.0 m too deep. V: near 1.0 m off, far exact. Every AP is then
        # highest with M's box near and V's box far.
        with tempfile.TemporaryDirectory() as d:
            for sub in ("gt", "m", "v"):
                os.makedirs(os.path.join(d, sub))
            ids = [f"{i:06d}" for i in range(24)]
            for i, fid in enumerate(ids):
                xn, xf = -2.0 + 0.1 * i, 3.0 - 0.1 * i
                with open(os.path.join(d, "gt", fid + ".txt"), "w") as f:
                    f.write(line(xn, 10.0, 0.3) + "\n" + line(xf, 30.0, 1.2) + "\n")
                with open(os.path.join(d, "m", fid + ".txt"), "w") as f:
                    f.write(line(xn, 10.0, 0.3, 0.9) + "\n" + line(xf, 31.0, 1.2, 0.8) + "\n")
                with open(os.path.join(d, "v", fid + ".txt"), "w") as f:
                    f.write(line(xn, 11.0, 0.3, 0.9) + "\n" + line(xf, 30.0, 1.2, 0.8) + "\n")
            frames = CP.load(os.path.join(d, "m"), os.path.join(d, "v"), ids, "top:2")
            a = types.SimpleNamespace(eval=SNVC, gt=os.path.join(d, "gt"))
            work = os.path.join(d, "work")
            os.makedirs(work)
            p, ap = CP.fit(frames, ids, a, work, lambda s: None, grid_score=(0.0,), grid_depth=(20.0, 1e9),
                           grid_blend=(0.0, 1.0), grid_tau=(0.0,))
            self.assertEqual((p["depth_beyond"], p["blend_certain"], p["blend_uncertain"]), (20.0, 0.0, 1.0))
            self.assertGreater(ap, 99.0)
            out = os.path.join(d, "policy.json")
            self.assertEqual(CP.main(["--gt", os.path.join(d, "gt"), "--m", os.path.join(d, "m"), "--v",
                                      os.path.join(d, "v"), "--split", self._split(d, ids), "--budget", "top:2",
                                      "--folds", "1", "--eval", SNVC, "--out", out, "--v-name", "a V in words",
                                      "--hidden-score", "0.5"]), 0)
            import json
            with open(out) as f:
                doc = json.load(f)
            self.assertEqual(doc["format"], "snvc-cascade-policy")
            self.assertEqual((doc["blend_certain"], doc["blend_uncertain"]), (0.0, 1.0))
            self.assertLessEqual(doc["depth_beyond"], 25.0)
            self.assertEqual(doc["calibration"]["v"], "a V in words")
            self.assertEqual(doc["hidden_score"], 0.5)  # written as given
            with self.assertRaises(SystemExit) as e, contextlib.redirect_stderr(io.StringIO()):
                CP.main(["--gt", d, "--m", d, "--v", d, "--split", self._split(d, ids), "--hidden-score", "2"])
            self.assertEqual(e.exception.code, 2)

    @staticmethod
    def _split(d, ids):
        p = os.path.join(d, "split.txt")
        with open(p, "w") as f:
            f.write("".join(i + "\n" for i in ids))
        return p


if __name__ == "__main__":
    unittest.main()
