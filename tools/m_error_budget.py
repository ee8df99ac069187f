#!/usr/bin/python3
"""The error budget of the main scale M (issue: "a Vernier scale finer than M"): how far M's boxes are from the
ground truth, per axis, by the ground truth's depth and by M's score, on held-out frames. A Vernier scale V can
only help where its own precision floor is below these residuals.

Matching: per frame, M's boxes in descending score order each take the nearest still unmatched ground-truth Car
within --radius metres (BEV centre distance); unmatched boxes are false positives and not counted. Residuals are
signed, in the camera frame: dx = x_M - x_gt (lateral), dz = z_M - z_gt (depth), dry = rotation_y_M - rotation_y_gt
wrapped to [-pi/2, pi/2) (a box turned by pi is the same box to the BEV IoU). Printed per group: boxes, median
|dx|, |dz|, BEV centre error (and its 90th percentile), the share within 0.25 m, median |dry|, and the robust sigma
of dx and dz (1.4826 x the median absolute deviation), which is what ESA noise for V's training should use.

usage: /usr/bin/python3 tools/m_error_budget.py --gt DIR/label_2 --det OUT/m [--split FILE] [--radius 3]
       [--top K] [--json FILE]
"""
import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_train.kitti import DataError, read_labels, read_split  # noqa: E402

DEPTH_BINS = ((0, 10), (10, 20), (20, 30), (30, 40), (40, math.inf))
SCORE_BINS = ((0.9, 1.01), (0.7, 0.9), (0.5, 0.7), (0.3, 0.5), (0.0, 0.3))


def wrap_half_pi(a):
    return (a + math.pi / 2) % math.pi - math.pi / 2


def residuals(gt_dir, det_dir, ids, radius, top=None):
    """Rows (gt z, score, rank in its frame, dx, dz, dry) of every detection matched to a ground-truth Car."""
    rows = []
    for fid in ids:
        gts = [g for g in read_labels(os.path.join(gt_dir, fid + ".txt")) if g["type"] == "Car"]
        dets = [d for d in read_labels(os.path.join(det_dir, fid + ".txt")) if d["type"] == "Car"]
        dets.sort(key=lambda d: -d.get("score", 0.0))
        if top is not None:
            dets = dets[:top]
        free = list(range(len(gts)))
        for rank, d in enumerate(dets):
            if not free:
                break
            dist = [math.hypot(d["x"] - gts[j]["x"], d["z"] - gts[j]["z"]) for j in free]
            k = int(np.argmin(dist))
            if dist[k] > radius:
                continue
            g = gts[free.pop(k)]
            rows.append((g["z"], d.get("score", 1.0), rank, d["x"] - g["x"], d["z"] - g["z"],
                         wrap_half_pi(d["ry"] - g["ry"])))
    return np.array(rows, dtype=np.float64).reshape(-1, 6)


def summarise(r):
    """Group statistics of residual rows (see the module doc)."""
    dx, dz, dry = r[:, 3], r[:, 4], r[:, 5]
    c = np.hypot(dx, dz)
    mad = lambda v: float(1.4826 * np.median(np.abs(v - np.median(v))))  # noqa: E731
    return dict(boxes=int(len(r)), median_abs_dx=float(np.median(np.abs(dx))), median_abs_dz=float(np.median(np.abs(dz))),
                median_centre=float(np.median(c)), p90_centre=float(np.percentile(c, 90)),
                within_025=float(np.mean(c < 0.25)), median_abs_dry_deg=float(math.degrees(np.median(np.abs(dry)))),
                sigma_dx=mad(dx), sigma_dz=mad(dz), mean_dz=float(np.mean(dz)))


def groups(r):
    out = [(f"depth {lo}-{hi} m".replace("inf", "∞"), (r[:, 0] >= lo) & (r[:, 0] < hi)) for lo, hi in DEPTH_BINS]
    out += [(f"score {lo:.1f}-{min(hi, 1.0):.1f}", (r[:, 1] >= lo) & (r[:, 1] < hi)) for lo, hi in SCORE_BINS]
    out += [("top 5 of each frame", r[:, 2] < 5), ("all", np.ones(len(r), bool))]
    return [(name, summarise(r[m])) for name, m in out if m.any()]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gt", required=True, help="ground-truth label folder")
    ap.add_argument("--det", required=True, help="M's boxes (snvc detect without --refine), with scores")
    ap.add_argument("--split", help="frame ids (default: every <id>.txt of --det)")
    ap.add_argument("--radius", type=float, default=3.0, help="match radius in metres (default 3)")
    ap.add_argument("--top", type=int, help="only the K best-scored boxes of each frame")
    ap.add_argument("--json", help="also write the table as JSON")
    a = ap.parse_args(argv)
    if a.radius <= 0 or (a.top is not None and a.top < 1):
        ap.error("--radius must be > 0 and --top >= 1")
    try:
        ids = read_split(a.split) if a.split else sorted(f[:-4] for f in os.listdir(a.det) if f.endswith(".txt"))
        r = residuals(a.gt, a.det, ids, a.radius, a.top)
    except (DataError, OSError) as e:
        print(f"m_error_budget: error: {e}", file=sys.stderr)
        return 1
    if not len(r):
        print(f"m_error_budget: error: no detection within {a.radius:g} m of a Car in {len(ids)} frames",
              file=sys.stderr)
        return 1
    table = groups(r)
    print(f"{len(r)} of M's boxes matched to a Car within {a.radius:g} m, {len(ids)} frames")
    print("| group | boxes | median abs(dx) | median abs(dz) | median centre error | p90 | within 0.25 m | "
          "median abs(dry) | sigma dx / dz (MAD) | mean dz |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, s in table:
        print(f"| {name} | {s['boxes']} | {s['median_abs_dx']:.3f} m | {s['median_abs_dz']:.3f} m | "
              f"{s['median_centre']:.3f} m | {s['p90_centre']:.3f} m | {100 * s['within_025']:.0f}% | "
              f"{s['median_abs_dry_deg']:.2f}° | {s['sigma_dx']:.3f} / {s['sigma_dz']:.3f} m | {s['mean_dz']:+.3f} m |")
    if a.json:
        tmp = a.json + f".tmp.{os.getpid()}"
        with open(tmp, "w") as f:
            json.dump(dict(frames=len(ids), radius=a.radius, top=a.top, groups=dict(table)), f, indent=1)
        os.replace(tmp, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
