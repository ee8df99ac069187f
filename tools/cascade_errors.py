#!/usr/bin/python3
"""Which of M's boxes the cascade's V moved closer to the ground truth: per refined box (a box whose x, z or
rotation_y differs between the two folders; boxes paired by type, size and y, nearest first), the BEV centre error and
|Δ rotation_y| (modulo π) against the nearest ground-truth Car within --radius metres, before and after; grouped
by the ground truth's depth and by how far M's box was off.

usage: /usr/bin/python3 tools/cascade_errors.py --gt DIR/label_2 --before OUT/m --after OUT/m_vs_top5
       [--split FILE] [--radius 3]
"""
import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_train.kitti import DataError, read_labels, read_split  # noqa: E402


def ry_error(a, b):
    e = abs((a - b + math.pi) % (2 * math.pi) - math.pi)
    return min(e, math.pi - e)


def matched(a, b, where):
    """Pairs (M's box, the same box after the cascade). A policy that lowers scores re-sorts the file, so the
    boxes are paired by what V does not change (type, h, w, l, y), nearest BEV centres first."""
    key = lambda o: (o["type"], o["h"], o["w"], o["l"], o["y"])  # noqa: E731
    cand = sorted((math.hypot(d["x"] - r["x"], d["z"] - r["z"]), i, j) for i, d in enumerate(a)
                  for j, r in enumerate(b) if key(d) == key(r))
    ia, jb, out = set(), set(), []
    for _, i, j in cand:
        if i not in ia and j not in jb:
            ia.add(i), jb.add(j)
            out.append((a[i], b[j]))
    if len(out) != len(a):
        raise DataError(f"{where}: {len(a) - len(out)} boxes are not a refinement of M's (size or type differ)")
    return out


def pairs(gt_dir, before, after, ids, radius):
    """Rows (gt z, centre error before, after, |dry| before, after) of every refined box near a car."""
    rows = []
    for fid in ids:
        gts = [g for g in read_labels(os.path.join(gt_dir, fid + ".txt")) if g["type"] == "Car"]
        a = read_labels(os.path.join(before, fid + ".txt"))
        b = read_labels(os.path.join(after, fid + ".txt"))
        if len(a) != len(b):
            raise DataError(f"frame {fid}: {len(a)} boxes in {before}, {len(b)} in {after}")
        for d, r in matched(a, b, os.path.join(after, fid + ".txt")):
            if (d["x"], d["z"], d["ry"]) == (r["x"], r["z"], r["ry"]) or not gts:
                continue
            dist = [math.hypot(d["x"] - g["x"], d["z"] - g["z"]) for g in gts]
            j = int(np.argmin(dist))
            if dist[j] > radius:
                continue
            g = gts[j]
            rows.append((g["z"], dist[j], math.hypot(r["x"] - g["x"], r["z"] - g["z"]), ry_error(d["ry"], g["ry"]),
                         ry_error(r["ry"], g["ry"])))
    return np.array(rows).reshape(-1, 5)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gt", required=True)
    ap.add_argument("--before", required=True, help="M's boxes (snvc detect without --refine)")
    ap.add_argument("--after", required=True, help="the same frames with --refine")
    ap.add_argument("--split", help="frame ids (default: every <id>.txt of --before)")
    ap.add_argument("--radius", type=float, default=3.0, help="match radius in metres (default 3)")
    a = ap.parse_args(argv)
    try:
        ids = read_split(a.split) if a.split else sorted(f[:-4] for f in os.listdir(a.before) if f.endswith(".txt"))
        r = pairs(a.gt, a.before, a.after, ids, a.radius)
    except (DataError, OSError) as e:
        print(f"cascade_errors: error: {e}", file=sys.stderr)
        return 1
    print(f"{len(r)} refined boxes within {a.radius:g} m of a car")
    print("| group | boxes | centre error before → after (m) | median | closer | abs(Δry) before → after (°) |")
    print("|---|---|---|---|---|---|")
    groups = [(f"depth {lo}-{hi} m", (r[:, 0] >= lo) & (r[:, 0] < hi)) for lo, hi in ((0, 20), (20, 40), (40, 1e9))]
    groups += [(f"M off by {lo}-{hi} m", (r[:, 1] >= lo) & (r[:, 1] < hi)) for lo, hi in ((0, 0.25), (0.25, 0.5),
                                                                                           (0.5, 1e9))]
    groups.append(("all", np.ones(len(r), bool)))
    for name, m in groups:
        if not m.any():
            continue
        g = r[m]
        print(f"| {name.replace('1000000000.0', '∞')} | {m.sum()} | {g[:, 1].mean():.3f} → {g[:, 2].mean():.3f} | "
              f"{np.median(g[:, 1]):.3f} → {np.median(g[:, 2]):.3f} | {100 * np.mean(g[:, 2] < g[:, 1]):.0f}% | "
              f"{math.degrees(g[:, 3].mean()):.2f} → {math.degrees(g[:, 4].mean()):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
