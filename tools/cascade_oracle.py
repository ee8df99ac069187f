#!/usr/bin/python3
"""What a Vernier scale V could gain on top of the main scale M, and what a given V does gain: the AP ceilings
of issue "a Vernier scale finer than M", measured with snvc eval on held-out frames.

1. Oracles: M's boxes with some fields replaced by those of the ground-truth Car each box matches (x and z; x, z
   and rotation_y; y and h; h, w and l), everything else (and the scores, so the ranking) kept. What V, which
   refines x, z and rotation_y only, can at best reach. And the ceiling of rescoring alone (a per-box quality
   signal, no box moved): each matched box's score times exp(-(d / tau)^2), d its true BEV centre error, every
   unmatched box's score times 0.01.
2. The precision V needs: M's boxes of the budget (the top K of each frame) with x and z replaced by the ground
   truth's plus Gaussian noise of sigma metres per axis (V's own error, independent of M's), and with M's own
   error in x and z shrunk by a factor k (what a fusion that removes a share of M's error would give).
3. With --v DIR (V's refinement of the budget's boxes, as `snvc refine` or tools/refine_reference.py write it,
   line for line): per depth bin of the ground truth, the median |dx| and |dz| of M and of V, and whether V's
   move (V - M, its median size) follows the correction M's box needs (GT - M): their correlation, the least-squares gain g
   (need = g * move: g = 1 where V moves by the right amount, g >> 1 where it moves in the right direction but far
   too little) and the median error left after the gain.

Matching as tools/m_error_budget.py: per frame, M's boxes in descending score order each take the nearest still
unmatched ground-truth Car within --radius metres (BEV centre distance); an unmatched box keeps its fields. The
noise of part 2 is seeded (--seed), so the table reproduces.

usage: /usr/bin/python3 tools/cascade_oracle.py --gt DIR/label_2 --m OUT/m --split FILE [--v OUT/v_top6]
       [--budget top:6] [--radius 3] [--seed 1] [--snvc build/snvc] [--markdown FILE]
"""
import argparse
import math
import os
import random
import shutil
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import cascade_policy as CP  # noqa: E402
from snvc_train.kitti import DataError, read_labels, read_split  # noqa: E402

X, Y, Z, RY, H, W, L, SCORE, ALPHA = 10, 11, 12, 13, 7, 8, 9, 14, 2  # indices in the 15 numbers after the type
DEPTH_BINS = ((0, 10), (10, 20), (20, 30), (30, math.inf))
SIGMAS = (0.03, 0.05, 0.08, 0.10, 0.15, 0.20)
SHRINKS = (0.25, 0.5, 0.75)


def match(gt_dir, m_dir, ids, radius):
    """-> {id: [(type, m_fields, gt label dict or None)]}, M's boxes in descending score order."""
    frames = {}
    for fid in ids:
        ms = CP.read_lines(os.path.join(m_dir, fid + ".txt"))
        ms.sort(key=lambda r: -r[1][SCORE])
        gts = [g for g in read_labels(os.path.join(gt_dir, fid + ".txt")) if g["type"] == "Car"]
        free = list(range(len(gts)))
        rows = []
        for t, m in ms:
            g = None
            if free:
                dist = [math.hypot(m[X] - gts[j]["x"], m[Z] - gts[j]["z"]) for j in free]
                k = int(np.argmin(dist))
                if dist[k] <= radius:
                    g = gts[free.pop(k)]
            rows.append((t, m, g))
        frames[fid] = rows
    return frames


def near_ry(ry_gt, ry):
    """The ground truth's rotation, or it turned by pi, whichever is nearer to ry (the same box in BEV)."""
    return ry_gt if abs(CP.wrap_pi(ry_gt - ry)) <= math.pi / 2 else CP.wrap_pi(ry_gt + math.pi)


def variant(frames, ids, edit, top, work, a):
    """AP of M's boxes with edit(fields, gt) applied to the matched boxes among each frame's first `top`."""
    det = os.path.join(work, "det")
    shutil.rmtree(det, ignore_errors=True)
    os.makedirs(det)
    for fid in ids:
        out = []
        for i, (t, m, g) in enumerate(frames[fid]):
            f = list(m)
            if g is not None and (top is None or i < top):
                edit(f, g)
                f[ALPHA] = CP.wrap_pi(f[RY] - math.atan2(f[X], f[Z]))
            out.append((t, f))
        out.sort(key=lambda r: -r[1][SCORE])
        with open(os.path.join(det, fid + ".txt"), "w") as fh:
            fh.write("".join(CP.format_line(t, f) + "\n" for t, f in out))
    return CP.evaluate(a.snvc, a.gt, det, ids, work)


def ap_row(name, r):
    d3, bev = r["3d"], r["bev"]
    return (f"| {name} | {d3['easy']:.2f} / {d3['moderate']:.2f} / {d3['hard']:.2f} | "
            f"{bev['easy']:.2f} / {bev['moderate']:.2f} / {bev['hard']:.2f} |")


def vernier_rows(frames, v_dir, ids, budget):
    """(gt z, M dx, M dz, V dx, V dz) of each matched box V refined."""
    rows = []
    for fid in ids:
        ms = frames[fid]
        k = CP.budget_count(budget, len(ms))
        vs = CP.read_lines(os.path.join(v_dir, fid + ".txt")) if k else []
        if len(vs) < k:
            raise DataError(f"{os.path.join(v_dir, fid + '.txt')}: {len(vs)} lines, the budget selects {k} of M's")
        for i in range(k):
            _, m, g = ms[i]
            v = vs[i][1]
            if abs(v[SCORE] - m[SCORE]) > 1e-6 or abs(v[H] - m[H]) > 1e-6:
                raise DataError(f"{os.path.join(v_dir, fid + '.txt')}:{i + 1}: not a refinement of M's line {i + 1} "
                                f"in score order")
            if g is not None:
                rows.append((g["z"], m[X] - g["x"], m[Z] - g["z"], v[X] - g["x"], v[Z] - g["z"]))
    return np.array(rows, dtype=np.float64).reshape(-1, 5)


def gain_stats(need, move):
    """(correlation, least-squares gain g in need = g * move, median |need - g * move|)."""
    if len(need) < 2 or not np.any(move) or np.std(need) == 0 or np.std(move) == 0:
        return float("nan"), float("nan"), float(np.median(np.abs(need))) if len(need) else float("nan")
    g = float(np.sum(need * move) / np.sum(move * move))
    return float(np.corrcoef(need, move)[0, 1]), g, float(np.median(np.abs(need - g * move)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--gt", required=True, help="ground-truth label folder (label_2)")
    ap.add_argument("--m", required=True, help="M's detections (snvc detect --out)")
    ap.add_argument("--split", required=True, help="the held-out frame ids")
    ap.add_argument("--v", help="V's refinement of the budget's boxes (optional: part 3)")
    ap.add_argument("--budget", default="top:6", help="the boxes V refines: all or top:K (default top:6)")
    ap.add_argument("--radius", type=float, default=3.0, help="matching radius in metres (default 3)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the noise in part 2 (default 1)")
    ap.add_argument("--snvc", default=os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                                   "build", "snvc"), help="the snvc program (default build/snvc)")
    ap.add_argument("--markdown", help="also write the tables to this file")
    a = ap.parse_args(argv)
    try:
        ids = read_split(a.split)
        top = None if a.budget == "all" else CP.budget_count(a.budget, 10 ** 9)
        frames = match(a.gt, a.m, ids, a.radius)
        out = []
        say = lambda s: (print(s, flush=True), out.append(s))  # noqa: E731
        with tempfile.TemporaryDirectory() as work:
            say(f"## Oracles: M's boxes with ground-truth fields ({len(ids)} frames, Car, IoU 0.7, R40)\n")
            say("| boxes | AP_3D easy / mod / hard | AP_BEV easy / mod / hard |")
            say("|---|---|---|")

            def put(f, g, keys):
                for k, name in keys:
                    f[k] = g[name]

            def set_xz(f, g):
                put(f, g, ((X, "x"), (Z, "z")))

            def set_xzry(f, g):
                set_xz(f, g)
                f[RY] = near_ry(g["ry"], f[RY])

            say(ap_row("M alone", variant(frames, ids, lambda f, g: None, None, work, a)))
            say(ap_row("x, z from the ground truth (every box)", variant(frames, ids, set_xz, None, work, a)))
            say(ap_row(f"x, z from the ground truth ({a.budget})", variant(frames, ids, set_xz, top, work, a)))
            say(ap_row("x, z, rotation_y from the ground truth (every box)",
                       variant(frames, ids, set_xzry, None, work, a)))
            say(ap_row("y, h from the ground truth (every box)",
                       variant(frames, ids, lambda f, g: put(f, g, ((Y, "y"), (H, "h"))), None, work, a)))
            say(ap_row("h, w, l from the ground truth (every box)",
                       variant(frames, ids, lambda f, g: put(f, g, ((H, "h"), (W, "w"), (L, "l"))), None, work, a)))
            fp_down = {fid: [(t, m if g is not None else m[:SCORE] + [m[SCORE] * 0.01], g) for t, m, g in rows]
                       for fid, rows in frames.items()}
            for tau in (0.3, 0.5):
                def rescore(f, g, tau=tau):
                    f[SCORE] *= math.exp(-(math.hypot(f[X] - g["x"], f[Z] - g["z"]) / tau) ** 2)
                say(ap_row(f"rescored by the true centre error (tau {tau} m), false positives down",
                           variant(fp_down, ids, rescore, None, work, a)))
            say(f"\n## The precision V needs ({a.budget}; M's rotation_y kept)\n")
            say("| V's x and z | AP_3D easy / mod / hard | AP_BEV easy / mod / hard |")
            say("|---|---|---|")
            for s in SIGMAS:
                rnd = random.Random(a.seed)

                def noisy(f, g, s=s, rnd=rnd):
                    f[X], f[Z] = g["x"] + rnd.gauss(0, s), g["z"] + rnd.gauss(0, s)
                say(ap_row(f"ground truth + N(0, {s:.2f} m) per axis", variant(frames, ids, noisy, top, work, a)))
            for k in SHRINKS:
                def shrink(f, g, k=k):
                    f[X], f[Z] = g["x"] + k * (f[X] - g["x"]), g["z"] + k * (f[Z] - g["z"])
                say(ap_row(f"M's x and z error times {k:.2f}", variant(frames, ids, shrink, top, work, a)))
        if a.v:
            r = vernier_rows(frames, a.v, ids, a.budget)
            say(f"\n## V against M on the boxes it refined ({a.v}, {len(r)} matched boxes)\n")
            say("| gt depth | boxes | median abs(dx) M → V | median abs(dz) M → V | median V move x / z | "
                "x: corr, gain, left | z: corr, gain, left |")
            say("|---|---|---|---|---|---|---|")
            for lo, hi in DEPTH_BINS + ((0, math.inf),):
                s = r[(r[:, 0] >= lo) & (r[:, 0] < hi)]
                if not len(s):
                    continue
                cx = gain_stats(-s[:, 1], s[:, 3] - s[:, 1])
                cz = gain_stats(-s[:, 2], s[:, 4] - s[:, 2])
                name = "all" if (lo, hi) == (0, math.inf) else (f"{lo}-{hi} m" if hi < math.inf else f"{lo}+ m")
                say(f"| {name} | {len(s)} | {np.median(abs(s[:, 1])):.3f} → {np.median(abs(s[:, 3])):.3f} m | "
                    f"{np.median(abs(s[:, 2])):.3f} → {np.median(abs(s[:, 4])):.3f} m | "
                    f"{np.median(abs(s[:, 3] - s[:, 1])):.3f} / {np.median(abs(s[:, 4] - s[:, 2])):.3f} m | "
                    f"{cx[0]:.2f}, {cx[1]:.2f}, {cx[2]:.3f} m | {cz[0]:.2f}, {cz[1]:.2f}, {cz[2]:.3f} m |")
        if a.markdown:
            tmp = a.markdown + ".tmp"
            with open(tmp, "w") as fh:
                fh.write("\n".join(out) + "\n")
            os.replace(tmp, a.markdown)
    except (DataError, OSError) as e:
        print(f"cascade_oracle: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
