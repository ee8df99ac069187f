"""The Python module snvc (python/, built into $SNVC_BUILD_DIR/python): the same boxes as the snvc folder commands
on the bundled sample with the shipped weights, every image layout giving the same result, errors as snvc.Error
naming the cause, evaluate() equal to `snvc eval --json`, and the GIL released while a network runs."""
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("SNVC_BUILD_DIR", os.path.join(REPO, "build"))
sys.path.insert(0, os.path.join(BUILD, "python"))
try:
    import snvc  # noqa: E402
except ImportError as e:  # the suite must not pass without the module: CI installs pybind11-dev and python3-dev
    raise ImportError(f"snvc's Python module is not built in {BUILD}/python ({e}); apt-get install pybind11-dev "
                      "python3-dev and rebuild") from e
import cv2  # noqa: E402

SAMPLE = os.path.join(REPO, "tests", "data", "sample", "training")
SNVC = os.path.join(BUILD, "snvc")


def read_rgb(path):
    return np.ascontiguousarray(cv2.imread(path)[:, :, ::-1])


def frame(fid="000000"):
    left = read_rgb(os.path.join(SAMPLE, "image_2", fid + ".png"))
    right = read_rgb(os.path.join(SAMPLE, "image_3", fid + ".png"))
    calib = snvc.read_calib(os.path.join(SAMPLE, "calib", fid + ".txt"))
    boxes = [b for b in snvc.read_labels(os.path.join(SAMPLE, "label_2", fid + ".txt")) if b["type"] == "Car"]
    for b in boxes:  # proposals: the cars moved 0.3 m in x and -0.4 m in z
        x, y, z = b["location"]
        b["location"] = (x + 0.3, y, z - 0.4)
        b["score"] = 0.9
    return left, right, calib, boxes


def run_snvc(*args):
    r = subprocess.run([SNVC, *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"snvc {' '.join(args)} exited {r.returncode}: {r.stderr[-2000:]}")
    return r


class RefinerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.left, cls.right, cls.calib, cls.boxes = frame()
        cls.refiner = snvc.Refiner(snvc.shipped_weights("va"), batch=2)
        cls.out = cls.refiner.refine(cls.left, cls.right, cls.calib, cls.boxes)

    def test_refines_like_snvc_refine(self):
        with tempfile.TemporaryDirectory() as d:
            os.makedirs(os.path.join(d, "p"))
            with open(os.path.join(d, "p", "000000.txt"), "w") as f:
                f.write("".join(snvc.format_label(b) + "\n" for b in self.boxes))
            rounded = snvc.read_labels(os.path.join(d, "p", "000000.txt"))  # the file's 2 decimals
            mine = self.refiner.refine(self.left, self.right, self.calib, rounded)
            run_snvc("refine", "--data", SAMPLE, "--proposals", os.path.join(d, "p"), "--out", os.path.join(d, "o"),
                     "--weights", snvc.shipped_weights("va"))
            cli = snvc.read_labels(os.path.join(d, "o", "000000.txt"))
        self.assertEqual(len(cli), len(mine))
        self.assertGreater(sum(m["status"] == "refined" for m in mine), 0)
        for c, m in zip(cli, mine):
            for k in (0, 2):
                self.assertAlmostEqual(c["location"][k], m["location"][k], delta=5e-7)  # snvc refine: 6 decimals
            self.assertAlmostEqual(c["rotation_y"], m["rotation_y"], delta=5e-7)
            self.assertAlmostEqual(c["alpha"], m["alpha"], delta=5e-7)
            self.assertEqual(len(m["part_confidence"]), 9)

    def test_layouts_give_the_same_boxes(self):
        h, w, _ = self.left.shape
        padded = [np.zeros((h, w + 7, 3), np.uint8) for _ in range(2)]  # rows padded: a strided view, no copy
        padded[0][:, :w] = self.left
        padded[1][:, :w] = self.right
        layouts = {
            "bgr": (self.left[:, :, ::-1].copy(), self.right[:, :, ::-1].copy(), "bgr"),
            "padded rows": (padded[0][:, :w], padded[1][:, :w], "rgb"),
            "fortran order": (np.asfortranarray(self.left), np.asfortranarray(self.right), "rgb"),
        }
        for name, (l, r, ch) in layouts.items():
            with self.subTest(name):
                got = self.refiner.refine(l, r, self.calib, self.boxes, channels=ch)
                self.assertEqual([g["location"] for g in got], [o["location"] for o in self.out])
                self.assertEqual([g["rotation_y"] for g in got], [o["rotation_y"] for o in self.out])
        calib = {"P2": self.calib["P2"], "P3": self.calib["P3"].tolist()}  # a dict of the two projections will do
        got = self.refiner.refine(self.left, self.right, calib, self.boxes)
        self.assertEqual([g["location"] for g in got], [o["location"] for o in self.out])

    def test_a_box_it_cannot_see(self):
        behind = dict(self.boxes[0], location=(1.0, 1.6, -5.0))
        got = self.refiner.refine(self.left, self.right, self.calib, [behind])
        self.assertEqual(got[0]["status"], "not seen")
        self.assertIn("behind", got[0]["why"])
        self.assertEqual(got[0]["location"], (1.0, 1.6, -5.0))

    def test_errors_name_their_cause(self):
        cases = {
            "needs dtype uint8": lambda: self.refiner.refine(self.left.astype(np.float32), self.right, self.calib,
                                                             self.boxes),
            "needs shape (H, W, 3)": lambda: self.refiner.refine(self.left[:, :, 0], self.right, self.calib,
                                                                 self.boxes),
            "differ in size": lambda: self.refiner.refine(self.left[:100], self.right, self.calib, self.boxes),
            "no 'P3'": lambda: self.refiner.refine(self.left, self.right, {"P2": self.calib["P2"]}, self.boxes),
            "box 1: no 'location'": lambda: self.refiner.refine(
                self.left, self.right, self.calib, [self.boxes[0], {"dimensions": (1, 2, 3), "rotation_y": 0}]),
            "box 0: h, w and l must be positive": lambda: self.refiner.refine(
                self.left, self.right, self.calib, [dict(self.boxes[0], dimensions=(1.5, 0.0, 4.0))]),
            "channels must be 'rgb' or 'bgr'": lambda: self.refiner.refine(self.left, self.right, self.calib,
                                                                         self.boxes, channels="hsv"),
            "holds the main-scale network M, not a Vernier network": lambda: snvc.Refiner(snvc.shipped_weights("m")),
            "/nonexistent.safetensors": lambda: snvc.Refiner("/nonexistent.safetensors"),
        }
        for text, call in cases.items():
            with self.subTest(text):
                with self.assertRaises(snvc.Error) as cm:
                    call()
                self.assertIn(text, str(cm.exception))
        self.assertTrue(issubclass(snvc.Error, RuntimeError))

    def test_the_gil_is_released_while_the_network_runs(self):
        # While another thread refines (seconds), this thread keeps running Python: with the GIL held it could not.
        done = []
        t = threading.Thread(target=lambda: done.append(
            self.refiner.refine(self.left, self.right, self.calib, self.boxes * 2)))
        t.start()
        ticks = 0
        while t.is_alive():
            ticks += 1
            time.sleep(0.001)
        t.join()
        self.assertEqual(len(done), 1)
        self.assertGreater(ticks, 100)


class VSRefinerTest(unittest.TestCase):
    def test_v_s_refines_from_m_s_volume_like_the_cascade(self):
        left, right, calib, _ = frame()
        m_boxes = snvc.Detector(snvc.shipped_weights("m"), max_boxes=3).detect(left, right, calib)
        cascaded = snvc.Detector(snvc.shipped_weights("m"), max_boxes=3,
                                 refine_weights=snvc.shipped_weights("vs")).detect(left, right, calib)
        vs = snvc.Refiner(snvc.shipped_weights("vs"), main_weights=snvc.shipped_weights("m"))
        refined = vs.refine(left, right, calib, m_boxes)
        self.assertEqual([snvc.format_label(r) for r in refined], [snvc.format_label(c) for c in cascaded])
        with self.assertRaises(snvc.Error) as cm:
            snvc.Refiner(snvc.shipped_weights("vs"))
        self.assertIn("main_weights", str(cm.exception))


class DetectorTest(unittest.TestCase):
    def test_detects_like_snvc_detect_with_the_cascade(self):
        left, right, calib, _ = frame()
        det = snvc.Detector(snvc.shipped_weights("m"), refine_weights=snvc.shipped_weights("va"),
                            refine_budget="top:3", depth_map=True)
        boxes = det.detect(left, right, calib)
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "split.txt"), "w") as f:
                f.write("000000\n")
            run_snvc("detect", "--data", SAMPLE, "--split", os.path.join(d, "split.txt"), "--out",
                     os.path.join(d, "o"), "--weights", snvc.shipped_weights("m"), "--refine", "va",
                     "--refine-weights", snvc.shipped_weights("va"), "--refine-budget", "top:3")
            with open(os.path.join(d, "o", "000000.txt")) as f:
                cli = f.read()
        self.assertEqual("".join(snvc.format_label(b) + "\n" for b in boxes), cli)
        depth = det.last_depth_map()
        self.assertEqual((depth.dtype, depth.shape), (np.dtype(np.uint16), left.shape[:2]))
        self.assertGreater(int(depth.max()), 0)
        s = det.stats
        self.assertEqual(s["frames"], 1)
        self.assertEqual(s["refined"] + s["filtered"] + s["not_seen"], min(3, s["boxes"]))
        with self.assertRaises(snvc.Error) as cm:
            snvc.Detector(snvc.shipped_weights("m"), refine_weights=snvc.shipped_weights("va"), refine_budget="top:0")
        self.assertIn("top:0", str(cm.exception))

    def test_stereo_alignment_cascade_is_snvc_detect_refine_align(self):
        left, right, calib, _ = frame()
        det = snvc.Detector(snvc.shipped_weights("m"), refine_align=True,
                            refine_policy=snvc.shipped_weights("policy-align"))
        boxes = det.detect(left, right, calib)
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "split.txt"), "w") as f:
                f.write("000000\n")
            run_snvc("detect", "--data", SAMPLE, "--split", os.path.join(d, "split.txt"), "--out",
                     os.path.join(d, "o"), "--refine", "align")  # the shipped M and its shipped policy
            with open(os.path.join(d, "o", "000000.txt")) as f:
                cli = f.read()
        self.assertEqual("".join(snvc.format_label(b) + "\n" for b in boxes), cli)
        self.assertGreater(det.stats["refined"], 0)
        with self.assertRaises(snvc.Error) as cm:
            snvc.Detector(snvc.shipped_weights("m"), refine_align=True, refine_weights=snvc.shipped_weights("va"))
        self.assertIn("not both", str(cm.exception))


class EvaluateTest(unittest.TestCase):
    def test_evaluate_is_snvc_eval(self):
        with tempfile.TemporaryDirectory() as d:
            os.makedirs(os.path.join(d, "det"))
            gt = os.path.join(SAMPLE, "label_2")
            for name in sorted(os.listdir(gt)):
                boxes = [b for b in snvc.read_labels(os.path.join(gt, name)) if b["type"] != "DontCare"]
                for i, b in enumerate(boxes):
                    x, y, z = b["location"]
                    b["location"], b["score"] = (x, y, z + 0.5), 0.99 - 0.01 * i
                with open(os.path.join(d, "det", name), "w") as f:
                    f.write("".join(snvc.format_label(b) + "\n" for b in boxes))
            run_snvc("eval", "--gt", gt, "--det", os.path.join(d, "det"), "--json", os.path.join(d, "e.json"))
            with open(os.path.join(d, "e.json")) as f:
                cli = json.load(f)
            mine = snvc.evaluate(gt, os.path.join(d, "det"))
        self.assertEqual(mine, cli)
        self.assertIn("Car", json.dumps(mine))
        with self.assertRaises(snvc.Error):
            snvc.evaluate(gt, "/nonexistent/det")


class ReadmeTest(unittest.TestCase):
    def test_the_readme_example_runs(self):
        # The README's Python block, run as it stands from the repository root.
        with open(os.path.join(REPO, "README.md")) as f:
            text = f.read()
        code = text.split("```python\n", 1)[1].split("```", 1)[0]
        cwd = os.getcwd()
        os.chdir(REPO)
        try:
            scope = {}
            exec(compile(code, "README.md", "exec"), scope)
        finally:
            os.chdir(cwd)
        self.assertIsInstance(scope["boxes"], list)
        self.assertIn("Car", scope["metrics"]["classes"])


if __name__ == "__main__":
    unittest.main()
