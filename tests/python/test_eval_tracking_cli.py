"""snvc eval --tracking end to end: its JSON equals TrackEval's numbers on the committed fixture
(tests/eval/fixtures/tracking), its usage and input errors; and, where TrackEval is installed, the fixture script
reproduces the committed expected.json."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SNVC = os.path.join(os.environ.get("SNVC_BUILD_DIR", os.path.join(REPO, "build")), "snvc")
FIX = os.path.join(REPO, "tests", "eval", "fixtures", "tracking")


def run(*args):
    return subprocess.run([SNVC, "eval", "--tracking", *args], capture_output=True, text=True)


@unittest.skipUnless(os.path.exists(SNVC), f"needs the snvc program ({SNVC})")
class Cli(unittest.TestCase):
    def test_json_equals_trackeval_on_the_fixture(self):
        with open(os.path.join(FIX, "expected.json")) as f:
            expected = json.load(f)["trackers"]
        with tempfile.TemporaryDirectory() as d:
            for tracker, e in expected.items():
                out = os.path.join(d, tracker + ".json")
                r = run("--gt", os.path.join(FIX, "gt"), "--det", os.path.join(FIX, "trackers", tracker, "data"),
                        "--json", out)
                self.assertEqual(r.returncode, 0, r.stderr)
                self.assertIn("HOTA", r.stdout)
                with open(out) as f:
                    got = json.load(f)
                self.assertEqual(got["format"], "snvc-tracking-eval")
                for k, v in e.items():
                    self.assertAlmostEqual(got[k], v, delta=1e-12, msg=f"{tracker} {k}")

    def test_usage_and_input_errors(self):
        self.assertEqual(run("--gt", FIX).returncode, 2)
        self.assertEqual(run("--gt", os.path.join(FIX, "gt"), "--det", FIX, "--similarity", "4d").returncode, 2)
        self.assertEqual(run("--gt", os.path.join(FIX, "gt"), "--det", FIX, "--bogus").returncode, 2)
        r = run("--gt", os.path.join(FIX, "gt"), "--det", os.path.join(FIX, "nowhere"))
        self.assertEqual(r.returncode, 1)
        self.assertIn("nowhere: folder not found", r.stderr)
        r = run("--gt", os.path.join(FIX, "gt"), "--det", os.path.join(FIX, "trackers", "noisy", "data"),
                "--sequences", "0001,0042")
        self.assertEqual(r.returncode, 1)
        self.assertIn("sequence 0042 is not in the seqmap", r.stderr)
        r = run("--gt", os.path.join(FIX, "gt"), "--det", os.path.join(FIX, "trackers", "noisy", "data"),
                "--sequences", "0001", "--similarity", "3d")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("1 sequence, 40 frames, 3D box IoU", r.stdout)


class Fixture(unittest.TestCase):
    def test_the_script_reproduces_the_committed_fixture(self):
        try:
            import trackeval  # noqa: F401
        except ImportError:
            self.skipTest("TrackEval is not installed (pip install trackeval in a venv; see the script's doc)")
        sys.path.insert(0, os.path.join(REPO, "tools"))
        import make_tracking_fixtures as M
        with tempfile.TemporaryDirectory() as d:
            self.assertEqual(M.main(["--out", d]), 0)
            with open(os.path.join(d, "expected.json")) as f, open(os.path.join(FIX, "expected.json")) as g:
                new, old = json.load(f)["trackers"], json.load(g)["trackers"]
            # numpy's sums may take another order on another CPU (SIMD width): equal to 1e-12, not bit for bit.
            self.assertEqual(new.keys(), old.keys())
            for tracker in new:
                self.assertEqual(new[tracker].keys(), old[tracker].keys())
                for k, v in new[tracker].items():
                    self.assertAlmostEqual(v, old[tracker][k], delta=1e-12, msg=f"{tracker} {k}")
            for sub in ("gt/label_02/0000.txt", "trackers/noisy/data/0001.txt"):
                with open(os.path.join(d, sub)) as f, open(os.path.join(FIX, sub)) as g:
                    self.assertEqual(f.read(), g.read())


if __name__ == "__main__":
    unittest.main()
