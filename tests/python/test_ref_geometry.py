"""tools/snvc_ref_geometry: the committed geometry fixtures reproduce, and the reference agrees with the official
constructions it stands in for (docs/spec/va_model.md §2.4, §2.5, §4.4)."""
import math
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch

import snvc_ref_geometry as g

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIXTURES = os.path.join(REPO, "tests", "geometry", "fixtures")
TOOL = os.path.join(REPO, "tools", "snvc_ref_geometry", "make_fixtures.py")
P2 = np.array([[720.0, 0.0, 610.0, 44.0], [0.0, 720.0, 175.0, 0.2], [0.0, 0.0, 1.0, 0.003]])
CFG = dict(crop=512, grid=[4, 6, 8], x_range=[-1.905, 1.905], y_range=[-1.55, 1.55], z_range=[-2.865, 2.865],
           grid_range=[3.1, 3.81, 5.73])


def random_box(rng):
    return dict(h=rng.uniform(1.3, 1.9), w=rng.uniform(1.4, 1.95), l=rng.uniform(3.2, 4.9), x=rng.uniform(-15, 15),
                y=rng.uniform(1.0, 2.4), z=rng.uniform(6, 60), ry=rng.uniform(-math.pi, math.pi))


class TestFixtures(unittest.TestCase):
    def test_committed_fixtures_reproduce(self):
        with tempfile.TemporaryDirectory() as d:
            subprocess.run([sys.executable, TOOL, "--out", d], check=True, capture_output=True)
            for name in ("geometry.json", "crop.json", "postprocess.json", "crop_source.png"):
                with open(os.path.join(d, name), "rb") as a, open(os.path.join(FIXTURES, name), "rb") as b:
                    self.assertEqual(a.read(), b.read(), f"{name} is stale: rerun {TOOL}")


class TestAgainstOfficialConstructions(unittest.TestCase):
    def test_closed_form_affine_equals_get_affine_transform(self):
        rng = np.random.default_rng(1)
        worst = 0.0
        for _ in range(200):
            uv = g.view_geometry(random_box(rng), CFG, P2)
            M, Mo = uv["affine_closed_form"], uv["affine"]
            pts = np.concatenate([uv["uv"], np.ones((9, 1))], axis=1)
            worst = max(worst, np.abs(pts @ M.T - pts @ Mo.T).max())
        self.assertLess(worst, 2e-3)  # crop pixels (float32 points in cv2.getAffineTransform)

    def test_closed_form_rotation_equals_svd_registration(self):
        rng = np.random.default_rng(2)
        for _ in range(300):
            box = random_box(rng)
            src = g.box_points(box)[:, [0, 2]].T
            dst = src + rng.normal(0, 0.3, size=(2, 9))
            w = rng.uniform(-0.5, 2.0, size=9)
            R, t = g.compute_rigid_transform(src, dst, w)
            Xm, Ym = src - src.mean(1, keepdims=True), dst - dst.mean(1, keepdims=True)
            H = Xm @ np.diag(w) @ Ym.T
            phi = math.atan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1])
            self.assertAlmostEqual(math.atan2(R[1, 0], R[0, 0]), phi, places=9)
            np.testing.assert_allclose(R @ src.mean(1) + t.ravel(), dst.mean(1), atol=1e-9)  # unweighted centre

    def test_grid_coordinates_follow_grid_sample_align_corners_false(self):
        # A feature map whose value is its own column index: grid_sample returns the feature-pixel coordinate
        # x_f = x_c * W_f / S - 0.5 of every grid point inside the map (docs/spec/va_model.md §2.5 step 4).
        rng = np.random.default_rng(3)
        box = random_box(rng)
        v = g.view_geometry(box, CFG, P2)
        grid = g.grid_coordinates(box, CFG, P2, v["affine"])
        S, Wf = CFG["crop"], CFG["crop"] // 4
        feat = torch.arange(Wf, dtype=torch.float64).repeat(Wf, 1)[None, None]
        t = torch.from_numpy(grid).reshape(1, 1, -1, 2)
        out = torch.nn.functional.grid_sample(feat, t, mode="bilinear", padding_mode="zeros",
                                              align_corners=False).ravel().numpy()
        xc = (grid[:, 0] + 1) / 2 * S
        xf = xc * Wf / S - 0.5
        inside = (xf > 0) & (xf < Wf - 1) & ((grid[:, 1] + 1) / 2 * Wf - 0.5 > 0) & ((grid[:, 1] + 1) / 2 * Wf - 0.5 < Wf - 1)
        self.assertGreater(inside.sum(), 100)
        np.testing.assert_allclose(out[inside], xf[inside], atol=1e-9)


if __name__ == "__main__":
    unittest.main()
