"""tools/cascade_errors.py on hand-made label folders: only refined lines count, each against its nearest car,
grouped by depth and by M's error; mismatched folders are an error naming the frame."""
import os
import sys
import tempfile
import unittest

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))

import cascade_errors  # noqa: E402


def line(x, z, ry, score=None, length=3.90):
    s = f"Car 0.00 0 0.00 0 0 10 10 1.50 1.60 {length:.2f} {x:.2f} 1.60 {z:.2f} {ry:.2f}"
    return s + (f" {score:.4f}" if score is not None else "")


def write_frame(d, m, v):
    """Frame 000000 in d/gt (a car at 10 m and one at 30 m), d/m (lines m) and d/v (lines v)."""
    for sub, lines in (("gt", [line(0.0, 10.0, 0.1), line(5.0, 30.0, 1.5)]), ("m", m), ("v", v)):
        os.makedirs(os.path.join(d, sub), exist_ok=True)
        with open(os.path.join(d, sub, "000000.txt"), "w") as f:
            f.write("\n".join(lines) + "\n")


class CascadeErrors(unittest.TestCase):
    def test_refined_boxes_against_their_nearest_car(self):
        with tempfile.TemporaryDirectory() as d:
            m = [line(0.5, 10.0, 0.1, 0.9), line(5.0, 30.2, 1.5, 0.8), line(20.0, 60.0, 0.0, 0.1)]
            v = [line(0.1, 10.0, 0.1, 0.9), line(5.0, 30.2, 1.5, 0.8), line(21.0, 60.0, 0.0, 0.1)]
            write_frame(d, m, v)
            r = cascade_errors.pairs(os.path.join(d, "gt"), os.path.join(d, "m"), os.path.join(d, "v"), ["000000"], 3)
            # Line 2 is unchanged, line 3 is far from every car: only line 1 counts.
            self.assertEqual(r.shape, (1, 5))
            np.testing.assert_allclose(r[0, :3], [10.0, 0.5, 0.1], atol=1e-9)
            self.assertEqual(cascade_errors.main(["--gt", os.path.join(d, "gt"), "--before", os.path.join(d, "m"),
                                                  "--after", os.path.join(d, "v")]), 0)
            with open(os.path.join(d, "v", "000000.txt"), "w") as f:
                f.write(v[0] + "\n")
            self.assertEqual(cascade_errors.main(["--gt", os.path.join(d, "gt"), "--before", os.path.join(d, "m"),
                                                  "--after", os.path.join(d, "v")]), 1)

    def test_a_re_sorted_file_pairs_by_size_and_nearest_centre(self):
        # A policy that lowers a score re-sorts the file: the refined box is still paired with its own M box, not
        # with the line that took its place.
        with tempfile.TemporaryDirectory() as d:
            m = [line(0.0, 10.4, 0.1, 0.9), line(5.0, 30.0, 1.5, 0.8), line(5.0, 31.0, 1.5, 0.7, length=4.1)]
            v = [line(5.0, 30.0, 1.5, 0.8), line(5.0, 31.0, 1.5, 0.7, length=4.1), line(0.0, 10.1, 0.1, 0.45)]
            write_frame(d, m, v)
            r = cascade_errors.pairs(os.path.join(d, "gt"), os.path.join(d, "m"), os.path.join(d, "v"), ["000000"], 3)
            self.assertEqual(r.shape, (1, 5))
            np.testing.assert_allclose(r[0, :3], [10.0, 0.4, 0.1], atol=1e-9)
            with open(os.path.join(d, "v", "000000.txt"), "w") as f:  # a size V does not change, changed
                f.write("\n".join(v[:2] + [line(0.0, 10.1, 0.1, 0.45, length=3.5)]) + "\n")
            with self.assertRaisesRegex(cascade_errors.DataError, "not a refinement"):
                cascade_errors.pairs(os.path.join(d, "gt"), os.path.join(d, "m"), os.path.join(d, "v"), ["000000"], 3)


if __name__ == "__main__":
    unittest.main()
