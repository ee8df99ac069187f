#!/usr/bin/python3
"""Which objects benefit from refinement: BEV centre error and |delta rotation_y| before and after, per depth bin.

usage: /usr/bin/python3 tools/va_report.py --gt DIR/label_2 --split FILE --proposals DIR
       --refined NAME=DIR [--refined NAME=DIR ...] [--plot FILE.png] [--json FILE]
       /usr/bin/python3 tools/va_report.py --compare DIR_A DIR_B --split FILE
       /usr/bin/python3 tools/va_report.py --split FILE --ap NAME=EVAL.json [--ap ...] [--json FILE]

Proposals made by tools/make_proposals.py hold one line per ground-truth Car in file order, and snvc refine keeps
the line order, so line n of a proposal or refined file belongs to the n-th Car of the ground truth (the counts
are checked). Depth bins by the ground truth's z: 0-20, 20-40, 40+ m. Prints a Markdown table (mean / median in
metres and degrees); --plot draws it as a PNG (OpenCV). --compare prints the largest |dx|, |dz|, |d rotation_y|
between two refined folders (e.g. snvc refine vs tools/refine_reference.py) over the split. --ap prints the Car
AP_3D / AP_BEV table (IoU 0.7, R40 and R11, easy / moderate / hard) of `snvc eval --json` results.
"""
import argparse
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

import snvc_ref_geometry as geo  # noqa: E402
from snvc_train.kitti import DataError, read_labels, read_split  # noqa: E402

BINS = ((0.0, 20.0, "0-20 m"), (20.0, 40.0, "20-40 m"), (40.0, math.inf, "40+ m"))


def boxes(path, types=("Car",)):
    if not os.path.exists(path):
        return []
    return [b for b in read_labels(path) if b["type"] in types]


def errors(gt_dir, split, det_dir):
    """-> arrays (gt depth, BEV centre error m, |d ry| rad) over every ground-truth Car of the split."""
    depth, ce, re = [], [], []
    for fid in split:
        gts = boxes(os.path.join(gt_dir, fid + ".txt"))
        dets = boxes(os.path.join(det_dir, fid + ".txt"), ("Car", "Van"))
        if len(gts) != len(dets):
            raise DataError(f"{os.path.join(det_dir, fid + '.txt')}: {len(dets)} boxes for {len(gts)} ground-truth "
                            "cars (expected one proposal per car, in order)")
        for g, d in zip(gts, dets):
            depth.append(g["z"])
            ce.append(math.hypot(d["x"] - g["x"], d["z"] - g["z"]))
            re.append(abs(geo.wrap_pi(d["ry"] - g["ry"])))
    return np.array(depth), np.array(ce), np.array(re)


def table(gt_dir, split, sets):
    """sets: [(name, dir)] -> rows dict[name][bin] = (n, mean_c, median_c, mean_r_deg, median_r_deg)."""
    out = {}
    for name, d in sets:
        depth, ce, re = errors(gt_dir, split, d)
        rows = {}
        for lo, hi, label in BINS + ((0.0, math.inf, "all"),):
            m = (depth >= lo) & (depth < hi)
            if m.any():
                rows[label] = dict(n=int(m.sum()), centre_mean_m=float(ce[m].mean()),
                                   centre_median_m=float(np.median(ce[m])),
                                   ry_mean_deg=math.degrees(float(re[m].mean())),
                                   ry_median_deg=math.degrees(float(np.median(re[m]))))
        out[name] = rows
    return out


def markdown(res):
    lines = ["| boxes | depth | n | BEV centre error mean / median (m) | \\|Δry\\| mean / median (°) |",
             "|---|---|---|---|---|"]
    for name, rows in res.items():
        for label, r in rows.items():
            lines.append(f"| {name} | {label} | {r['n']} | {r['centre_mean_m']:.3f} / {r['centre_median_m']:.3f} | "
                         f"{r['ry_mean_deg']:.2f} / {r['ry_median_deg']:.2f} |")
    return "\n".join(lines)


def plot(res, path):
    """Two grouped bar charts (mean centre error, mean |d ry|) per depth bin, one colour per box set."""
    names = list(res)
    labels = [b[2] for b in BINS]
    colours = [(0, 200, 255), (60, 60, 230), (230, 120, 40), (60, 180, 60), (200, 80, 200), (120, 120, 120)]
    W, H, pad = 520, 360, 50
    img = np.full((H + 60, 2 * W, 3), 255, np.uint8)
    for panel, (key, unit) in enumerate((("centre_mean_m", "m"), ("ry_mean_deg", "deg"))):
        x0 = panel * W
        vals = [[res[n].get(lb, {}).get(key, 0.0) for lb in labels] for n in names]
        vmax = max(max(v) for v in vals) * 1.15 or 1.0
        title = "mean BEV centre error (m)" if panel == 0 else "mean |delta rotation_y| (deg)"
        cv2.putText(img, title, (x0 + pad, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
        base = H - 10
        cv2.line(img, (x0 + pad, base), (x0 + W - 20, base), (0, 0, 0), 1)
        cv2.line(img, (x0 + pad, 45), (x0 + pad, base), (0, 0, 0), 1)
        for t in range(5):
            v = vmax * t / 4
            y = int(base - (base - 45) * t / 4)
            cv2.putText(img, f"{v:.2f}", (x0 + 5, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (80, 80, 80), 1, cv2.LINE_AA)
            cv2.line(img, (x0 + pad, y), (x0 + W - 20, y), (225, 225, 225), 1)
        group = (W - pad - 30) / len(labels)
        bw = group * 0.8 / len(names)
        for gi, lb in enumerate(labels):
            gx = x0 + pad + 10 + gi * group
            for ni in range(len(names)):
                v = vals[ni][gi]
                top = int(base - (base - 45) * v / vmax)
                xa = int(gx + ni * bw)
                cv2.rectangle(img, (xa, top), (int(xa + bw - 2), base), colours[ni % len(colours)], -1)
            cv2.putText(img, lb, (int(gx + group * 0.25), base + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1,
                        cv2.LINE_AA)
    x = 20
    for ni, n in enumerate(names):
        cv2.rectangle(img, (x, H + 30), (x + 14, H + 44), colours[ni % len(colours)], -1)
        cv2.putText(img, n, (x + 20, H + 42), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        x += 30 + 9 * len(n)
    ok, buf = cv2.imencode(".png", img)
    from snvc_ref.safetensors_io import atomic_write_bytes
    atomic_write_bytes(path, [buf.tobytes()])


def ap_rows(evals):
    """evals: [(name, snvc eval --json file)] -> {name: {metric: {recall: {difficulty: AP}}}} for Car."""
    out = {}
    for name, path in evals:
        with open(path) as f:
            m = json.load(f)["classes"]["Car"]["metrics"]
        out[name] = {k: {r: m[k][f"ap_{r}"] for r in ("r40", "r11")} for k in ("3d", "bev")}
    return out


def ap_markdown(aps):
    lines = ["| boxes | AP_3D@0.7 R40 easy / mod / hard | AP_BEV@0.7 R40 | AP_3D@0.7 R11 | AP_BEV@0.7 R11 |",
             "|---|---|---|---|---|"]
    for name, a in aps.items():
        cells = [" / ".join(f"{a[k][r][d]:.2f}" for d in ("easy", "moderate", "hard"))
                 for r in ("r40", "r11") for k in ("3d", "bev")]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def compare(a_dir, b_dir, split):
    worst = dict(x=0.0, z=0.0, ry=0.0)
    n = 0
    for fid in split:
        a = boxes(os.path.join(a_dir, fid + ".txt"), ("Car", "Van"))
        b = boxes(os.path.join(b_dir, fid + ".txt"), ("Car", "Van"))
        if len(a) != len(b):
            raise DataError(f"frame {fid}: {len(a)} boxes in {a_dir}, {len(b)} in {b_dir}")
        for p, q in zip(a, b):
            worst["x"] = max(worst["x"], abs(p["x"] - q["x"]))
            worst["z"] = max(worst["z"], abs(p["z"] - q["z"]))
            worst["ry"] = max(worst["ry"], abs(geo.wrap_pi(p["ry"] - q["ry"])))
            n += 1
    return n, worst


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gt", help="ground-truth label folder")
    ap.add_argument("--split", required=True, help="frame ids")
    ap.add_argument("--proposals", help="proposal folder (make_proposals.py)")
    ap.add_argument("--refined", action="append", default=[], help="NAME=DIR, repeatable")
    ap.add_argument("--plot", help="write the bar charts here (.png)")
    ap.add_argument("--json", help="write the table here")
    ap.add_argument("--compare", nargs=2, metavar=("DIR_A", "DIR_B"))
    ap.add_argument("--ap", action="append", default=[], help="NAME=FILE (snvc eval --json): print the Car AP table")
    a = ap.parse_args(argv)
    try:
        split = read_split(a.split)
        if a.ap:
            pairs = []
            for s in a.ap:
                if "=" not in s:
                    ap.error(f"--ap {s!r}: expected NAME=FILE")
                pairs.append(tuple(s.split("=", 1)))
            aps = ap_rows(pairs)
            print(ap_markdown(aps))
            if a.json:
                from snvc_ref.safetensors_io import atomic_write_bytes
                atomic_write_bytes(a.json, [json.dumps(aps, indent=1).encode()])
            return 0
        if a.compare:
            n, w = compare(a.compare[0], a.compare[1], split)
            print(f"{n} boxes: max |dx| {w['x'] * 1e3:.3f} mm, max |dz| {w['z'] * 1e3:.3f} mm, "
                  f"max |d rotation_y| {w['ry']:.6f} rad")
            return 0
        if not a.gt or not a.proposals:
            ap.error("--gt and --proposals are required (or --compare)")
        sets = [("proposal", a.proposals)]
        for s in a.refined:
            if "=" not in s:
                ap.error(f"--refined {s!r}: expected NAME=DIR")
            sets.append(tuple(s.split("=", 1)))
        res = table(a.gt, split, sets)
        print(markdown(res))
        if a.json:
            from snvc_ref.safetensors_io import atomic_write_bytes
            atomic_write_bytes(a.json, [json.dumps(res, indent=1).encode()])
        if a.plot:
            plot(res, a.plot)
    except (DataError, OSError) as e:
        print(f"va_report: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
