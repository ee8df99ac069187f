"""tools/track_compare.py reads `snvc track`'s summary line: checked on a real run (the bundled sequence with its
ground truth as the detector, no network), against the file the run wrote."""
import os
import subprocess
import sys
import tempfile
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))

import track_compare as T  # noqa: E402

SNVC = os.path.join(os.environ.get("SNVC_BUILD_DIR", os.path.join(REPO, "build")), "snvc")
SEQ = os.path.join(REPO, "tests", "data", "sample_sequence", "training")


class SummaryLine(unittest.TestCase):
    def test_a_real_summary_parses_to_what_the_run_wrote(self):
        with tempfile.TemporaryDirectory() as d:
            det = os.path.join(d, "det", "0000")
            os.makedirs(det)
            rows = {f: [] for f in range(20)}
            for line in open(os.path.join(SEQ, "label_02", "0000.txt")):
                t = line.split()
                if t[2] == "Car":  # the object format: type, truncation 0, the rest, score 0.9
                    rows[int(t[0])].append(" ".join([t[2], "0"] + t[4:17] + ["0.9"]))
            for f, r in rows.items():
                with open(os.path.join(det, "%06d.txt" % f), "w") as fh:
                    fh.write("".join(x + "\n" for x in r))
            out = os.path.join(d, "out")
            s = T.track_sequence(SNVC, SEQ, out, "0000",
                                 ["--key-every", "5", "--refine", "none", "--detections", os.path.join(d, "det")])
            with open(os.path.join(out, "0000.txt")) as fh:
                written = [x for x in fh if x.strip()]
            self.assertEqual(s["frames"], 20)
            self.assertEqual(s["key_frames"], 4)
            self.assertEqual(s["rows"], len(written))
            self.assertEqual(s["tracks"], 1 + max(int(x.split()[1]) for x in written))
            self.assertFalse(s["m_ran"])
            self.assertEqual(s["v_proposals"], 0)
            # A second call reuses the saved summary instead of running again.
            os.utime(os.path.join(out, "0000.txt"), (1, 1))
            self.assertEqual(T.track_sequence(SNVC, SEQ, out, "0000", ["--this-would-fail"]), s)
            self.assertEqual(os.stat(os.path.join(out, "0000.txt")).st_mtime, 1)

    def test_an_alignment_summary_parses(self):
        # snvc track's default V names itself "alignment" in the summary line.
        line = ("tracked 20 sequences, 2000 frames (17.12 frames/s): 205 tracks, 5081 rows; 583 key frames (detections "
                "read, 0 ms per frame in M), 3561 alignment proposals (231 failed, 11 ms per frame in alignment); 11 ms "
                "per frame in the networks, on llvmpipe (LLVM 15.0.6, 256 bits)")
        s = T.parse_summary(line)
        self.assertEqual((s["key_frames"], s["v_proposals"], s["v_failed"], s["v_ms_per_frame"]), (583, 3561, 231, 11.0))

    def test_other_text_is_refused(self):
        with self.assertRaises(ValueError):
            T.parse_summary("detected 3 boxes in 1 frame")


if __name__ == "__main__":
    unittest.main()
