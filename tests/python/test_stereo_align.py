"""tools/stereo_align.py against an independent renderer: a textured cuboid ray-traced into a rectified stereo pair
(KITTI's focal length and baseline) in front of a textured wall. The box's true position is known, so the aligned
offset along the ray is checked against it, not against the aligner's own output."""
import contextlib
import io
import math
import os
import sys
import tempfile
import unittest

import cv2
import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))

import stereo_align as SA  # noqa: E402

F, CU, CV, BASE = 721.5377, 609.5593, 172.854, 0.54  # KITTI's P2 intrinsics; P3 sits BASE metres to the right
P2 = np.array([[F, 0, CU, 0], [0, F, CV, 0], [0, 0, 1, 0]], dtype=np.float64)
P3 = np.array([[F, 0, CU, -F * BASE], [0, F, CV, 0], [0, 0, 1, 0]], dtype=np.float64)
WIDTH, HEIGHT = 1242, 375


def texture(p):
    """Grey level of a surface point p (N, 3): smooth stripes at several scales, the same seen from either camera."""
    return (128 + 40 * np.sin(7.0 * p[:, 0] + 3.0 * p[:, 1]) + 35 * np.sin(11.0 * p[:, 2] - 5.0 * p[:, 1])
            + 25 * np.sin(17.0 * (p[:, 0] + p[:, 2])))


def render(P, box, wall_z=60.0, ss=2):
    """Ray-trace the cuboid box (x, y, z, h, w, l, ry; y = bottom) and a wall at depth wall_z seen by camera P,
    ss x ss samples per pixel. -> float32 grey image."""
    x, y, z, h, w, l, ry = box
    c, s = math.cos(ry), math.sin(ry)
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    centre = np.array([x, y - h / 2, z])
    half = np.array([l / 2, h / 2, w / 2])
    C = -np.linalg.solve(P[:, :3], P[:, 3])
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    U, V = np.meshgrid((np.arange(WIDTH)[:, None] + offs).ravel(), (np.arange(HEIGHT)[:, None] + offs).ravel())
    rays = np.stack([U.ravel(), V.ravel(), np.ones(U.size)], 1) @ np.linalg.inv(P[:, :3]).T
    o = (C - centre) @ R  # ray origin and directions in the object frame
    d = rays @ R
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-half - o) / d, (half - o) / d
    tn = np.nanmax(np.minimum(t1, t2), axis=1)
    tf = np.nanmin(np.maximum(t1, t2), axis=1)
    hit_box = (tn <= tf) & (tn > 0)
    t_wall = (wall_z - C[2]) / rays[:, 2]
    t = np.where(hit_box, tn, t_wall)
    pts = C + t[:, None] * rays
    grey = np.where(hit_box, texture((pts - centre) @ R), 100 + 60 * np.sin(0.9 * pts[:, 0]) * np.cos(1.3 * pts[:, 1]))
    return grey.reshape(HEIGHT, ss, WIDTH, ss).mean(axis=(1, 3)).astype(np.float32)


def along_ray(box, lam):
    centre = np.array([box[0], box[1] - box[3] / 2, box[2]])
    u = centre / np.linalg.norm(centre)  # P2's centre is the origin
    return (box[0] + lam * u[0], box[1], box[2] + lam * u[2]) + tuple(box[3:])


class Geometry(unittest.TestCase):
    def test_points_lie_on_the_visible_faces_within_the_band(self):
        box = (2.0, 1.6, 12.0, 1.5, 1.7, 4.0, 0.6)
        pts = SA.visible_face_points(box, P2, band=(0.15, 0.55))
        self.assertGreater(len(pts), 500)
        c, s = math.cos(box[6]), math.sin(box[6])
        R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        q = (pts - np.array([box[0], box[1] - box[3] / 2, box[2]])) @ R
        on_end = np.isclose(np.abs(q[:, 0]), box[5] / 2, atol=1e-6)
        on_side = np.isclose(np.abs(q[:, 2]), box[4] / 2, atol=1e-6)
        self.assertTrue(np.all(on_end | on_side))
        self.assertTrue(np.all(q[:, 1] <= box[3] / 2 - 0.15 * box[3] + 1e-9))
        self.assertTrue(np.all(q[:, 1] >= box[3] / 2 - 0.55 * box[3] - 1e-9))
        # only faces whose normal points to the camera: the end and the side nearer to the origin
        self.assertEqual(len({round(v, 6) for v in q[on_end, 0]}), 1)
        self.assertEqual(len({round(v, 6) for v in q[on_side, 2]}), 1)
        world = pts[on_end][0]
        self.assertLess(np.linalg.norm(world), np.linalg.norm(np.array(box[:3]) - [0, box[3] / 2, 0]) + 0.1)


class Alignment(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.cases = []
        for box in ((1.5, 1.65, 9.0, 1.5, 1.7, 4.0, 1.45), (-3.0, 1.65, 15.0, 1.5, 1.7, 4.2, 0.7)):
            cls.cases.append((box, render(P2, box), render(P3, box)))

    def test_recovers_the_true_depth_from_a_displaced_box(self):
        # observed within 2 mm; 0.01 m is still far below M's residuals (0.16-0.22 m along the ray below 20 m)
        for box, left, right in self.cases:
            for e in (-0.45, 0.3, 0.6):
                lam, u = SA.align_along_ray(along_ray(box, e), P2, P3, left, right)
                self.assertAlmostEqual(e + lam, 0.0, delta=0.01, msg=f"box {box}, displaced {e} m")

    def test_a_box_in_place_stays(self):
        for box, left, right in self.cases:
            lam, _ = SA.align_along_ray(box, P2, P3, left, right)
            self.assertLess(abs(lam), 0.01)

    def test_a_box_outside_the_image_is_left_alone(self):
        box, left, right = self.cases[0]
        lam, _ = SA.align_along_ray((40.0, 1.65, 5.0, 1.5, 1.7, 4.0, 0.0), P2, P3, left, right)
        self.assertEqual(lam, 0.0)


class Occlusion(unittest.TestCase):
    def test_hidden_by_and_may_occlude(self):
        occ = (0.0, 1.65, 10.0, 1.5, 1.7, 4.0, 0.0)  # x -2..2, z 9.15..10.85, y 0.15..1.65
        C = np.zeros(3)
        pts = np.array([[0, 1.0, 20], [5.0, 1.0, 20], [0, 1.0, 8], [0, 1.0, 9.3], [0, 1.0, 9.6], [0, -2.0, 20]])
        self.assertEqual(list(SA.hidden_by(C, pts, occ)), [True, False, False, False, True, False])
        turned = (0.0, 1.65, 10.0, 1.5, 1.7, 4.0, math.pi / 2)  # x -0.85..0.85, z 8..12
        self.assertEqual(list(SA.hidden_by(C, np.array([[3.0, 1.0, 20]]), turned)), [False])
        self.assertEqual(list(SA.hidden_by(C, np.array([[3.0, 1.0, 20]]), occ)), [True])
        self.assertFalse(SA.may_occlude(occ, occ))
        self.assertFalse(SA.may_occlude((1.0, 1.65, 12.5, 1.5, 1.7, 4.0, 0.0), occ))
        self.assertTrue(SA.may_occlude((0.0, 1.65, 25.0, 1.5, 1.7, 4.0, 0.0), occ))

    def test_a_box_behind_a_nearer_detection_keeps_its_place_and_loses_score(self):
        car = (1.5, 1.65, 9.0, 1.5, 1.7, 4.0, 1.45)
        behind = (3.3, 1.65, 20.0, 1.5, 1.7, 4.0, 0.0)  # inside the car's shadow in both views
        left, right = render(P2, car), render(P3, car)
        out = SA.refine_lines([line(along_ray(car, 0.3), 0.9), line(behind, 0.5)], P2, P3, left, right,
                              (0.15, 0.55))
        a, b = [[float(t) for t in ln.split()[1:]] for ln in out]
        self.assertAlmostEqual(math.hypot(a[SA.X] - car[0], a[SA.Z] - car[2]), 0.0, delta=0.01)
        self.assertEqual(a[SA.SCORE], 0.9)
        self.assertEqual((b[SA.X], b[SA.Z]), (3.3, 20.0))
        self.assertAlmostEqual(b[SA.SCORE], 0.5 * SA.HIDDEN_SCORE_FACTOR)
        alone = SA.refine_lines([line(behind, 0.5)], P2, P3, left, right, (0.15, 0.55))  # nothing hides it
        self.assertEqual(float(alone[0].split()[16 - 1]), 0.5)


def line(box, score):
    x, y, z, h, w, l, ry = box
    alpha = ry - math.atan2(x, z)
    return f"Car -1.00 -1 {alpha:.2f} 0.00 0.00 100.00 100.00 {h:.2f} {w:.2f} {l:.2f} {x:.2f} {y:.2f} {z:.2f} " \
           f"{ry:.2f} {score:.4f}"


class CommandLine(unittest.TestCase):
    def frame(self, d, box):
        for sub in ("calib", "image_2", "image_3", "m"):
            os.makedirs(os.path.join(d, sub), exist_ok=True)
        cv2.imwrite(os.path.join(d, "image_2", "000000.png"), np.clip(render(P2, box), 0, 255).astype(np.uint8))
        cv2.imwrite(os.path.join(d, "image_3", "000000.png"), np.clip(render(P3, box), 0, 255).astype(np.uint8))
        with open(os.path.join(d, "calib", "000000.txt"), "w") as f:
            for key, P in (("P0", P2), ("P1", P3), ("P2", P2), ("P3", P3)):
                f.write(key + ": " + " ".join(f"{v:.12e}" for v in P.ravel()) + "\n")
            f.write("R0_rect: 1 0 0 0 1 0 0 0 1\nTr_velo_to_cam: 0 -1 0 0 0 0 -1 0 1 0 0 0\n")

    def run_main(self, argv):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = SA.main(argv)
            except SystemExit as e:
                rc = e.code
        return rc, err.getvalue()

    def test_writes_the_budget_with_only_x_z_alpha_moved(self):
        box = (1.5, 1.65, 9.0, 1.5, 1.7, 4.0, 1.45)
        with tempfile.TemporaryDirectory() as d:
            self.frame(d, box)
            with open(os.path.join(d, "m", "000000.txt"), "w") as f:  # lower score first: the tool sorts
                f.write(line((-6.0, 1.6, 30.0, 1.5, 1.6, 3.9, 0.1), 0.2) + "\n" + line(along_ray(box, 0.4), 0.9) + "\n"
                        + line((6.0, 1.6, 25.0, 1.5, 1.6, 3.9, 0.1), 0.1) + "\n")
            rc, err = self.run_main(["--data", d, "--proposals", os.path.join(d, "m"), "--out",
                                     os.path.join(d, "v"), "--budget", "top:2"])
            self.assertEqual(rc, 0, err)
            with open(os.path.join(d, "v", "000000.txt")) as f:
                got = [ln.split() for ln in f.read().splitlines()]
            self.assertEqual(len(got), 2)
            self.assertEqual(float(got[0][15]), 0.9)
            m = line(along_ray(box, 0.4), 0.9).split()
            for j in (1, 2, 4, 5, 6, 7, 8, 9, 10, 12, 14, 15):
                self.assertAlmostEqual(float(got[0][j]), float(m[j]), places=6)
            self.assertAlmostEqual(math.hypot(float(got[0][11]) - box[0], float(got[0][13]) - box[2]), 0.0, delta=0.03)
            ry, x, z = float(got[0][14]), float(got[0][11]), float(got[0][13])
            self.assertAlmostEqual(float(got[0][3]), ry - math.atan2(x, z), places=5)

    def test_a_missing_image_is_an_error_before_any_output(self):
        box = (1.5, 1.65, 9.0, 1.5, 1.7, 4.0, 1.45)
        with tempfile.TemporaryDirectory() as d:
            self.frame(d, box)
            with open(os.path.join(d, "m", "000000.txt"), "w") as f:
                f.write(line(box, 0.9) + "\n")
            with open(os.path.join(d, "m", "000001.txt"), "w") as f:
                f.write(line(box, 0.9) + "\n")
            rc, err = self.run_main(["--data", d, "--proposals", os.path.join(d, "m"), "--out", os.path.join(d, "v")])
            self.assertEqual(rc, 1)
            self.assertIn(os.path.join(d, "calib", "000001.txt"), err)
            self.assertFalse(os.path.exists(os.path.join(d, "v")))

    def test_bad_usage(self):
        with tempfile.TemporaryDirectory() as d:
            for argv in (["--data", d], ["--data", d, "--floor", "--band", "0.6,0.2"],
                         ["--data", d, "--floor", "--budget", "top"]):
                rc, _ = self.run_main(argv)
                self.assertEqual(rc, 2, argv)


if __name__ == "__main__":
    unittest.main()
