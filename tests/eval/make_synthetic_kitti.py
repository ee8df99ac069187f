#!/usr/bin/env python3
"""Writes a synthetic KITTI-like evaluation set: OUT/gt/<id>.txt (label_2 layout), OUT/det/<id>.txt (with
scores) and OUT/val.txt. Used to time `snvc eval` and to compare it with other KITTI evaluators.

Ground truth: Car, Van, Truck, Pedestrian, Person_sitting, Cyclist, Misc and DontCare objects with 3D boxes
in front of a KITTI-like camera, 2D boxes from their projection (clipped to 1242 x 375), random occlusion
and truncation. Detections: noisy copies of most objects (sometimes with the wrong class), random false
positives, some small (below 25 / 40 px) and some inside DontCare areas; exactly --dets per frame.
Numbers are written with KITTI's 2 decimals (scores with 4), so ties and exact-threshold cases occur.

usage: make_synthetic_kitti.py OUT [--frames 3769] [--dets 20] [--seed 1] [--random-fp N] [--noise 1]
       [--drop-det-files 5]
"""
import argparse
import math
import os
import random

FX, CX, CY = 721.5377, 609.5593, 172.854
W_IMG, H_IMG = 1242, 375
DIMS = {  # mean h, w, l
    "Car": (1.53, 1.63, 3.88), "Van": (2.2, 1.9, 5.1), "Truck": (3.2, 2.6, 10.0),
    "Pedestrian": (1.76, 0.66, 0.84), "Person_sitting": (1.27, 0.59, 0.8), "Cyclist": (1.74, 0.6, 1.76),
    "Misc": (1.9, 1.5, 3.6),
}
GT_CLASSES = ["Car"] * 10 + ["Van"] * 2 + ["Truck", "Misc"] + ["Pedestrian"] * 4 + ["Person_sitting"] + ["Cyclist"] * 2


def project_box(h, w, l, x, y, z, ry):
    c, s = math.cos(ry), math.sin(ry)
    us, vs = [], []
    for dl in (l / 2, -l / 2):
        for dw in (w / 2, -w / 2):
            for dh in (0.0, -h):
                px = x + c * dl + s * dw
                pz = z - s * dl + c * dw
                py = y + dh
                if pz < 0.1:
                    return None
                us.append(FX * px / pz + CX)
                vs.append(FX * py / pz + CY)
    x1, y1, x2, y2 = max(0.0, min(us)), max(0.0, min(vs)), min(W_IMG - 1.0, max(us)), min(H_IMG - 1.0, max(vs))
    if x2 - x1 < 2 or y2 - y1 < 2:
        return None
    full = (max(us) - min(us)) * (max(vs) - min(vs))
    trunc = 1.0 - (x2 - x1) * (y2 - y1) / full if full > 0 else 1.0
    return (x1, y1, x2, y2), max(0.0, min(1.0, trunc))


def line(t, trunc, occ, alpha, b, h, w, l, x, y, z, ry, score=None):
    s = "%s %.2f %d %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f %.2f" % (
        t, trunc, occ, alpha, b[0], b[1], b[2], b[3], h, w, l, x, y, z, ry)
    if score is not None:
        s += " %.4f" % score
    return s + "\n"


def random_object(rng, cls):
    mh, mw, ml = DIMS[cls]
    h, w, l = mh * rng.uniform(0.9, 1.1), mw * rng.uniform(0.9, 1.1), ml * rng.uniform(0.9, 1.1)
    z = rng.uniform(4, 70)
    x = rng.uniform(-0.6, 0.6) * z + rng.uniform(-3, 3)
    y = 1.65 + rng.uniform(-0.2, 0.2)
    ry = rng.uniform(-math.pi, math.pi)
    return [h, w, l, x, y, z, ry]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--frames", type=int, default=3769)
    ap.add_argument("--dets", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--random-fp", type=int, default=-1,
                    help="random false positives per frame (default: as many as fill --dets)")
    ap.add_argument("--noise", type=float, default=1.0, help="scale of the detection noise")
    ap.add_argument("--drop-det-files", type=int, default=5, help="frames left without a detection file")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    os.makedirs(os.path.join(a.out, "gt"), exist_ok=True)
    os.makedirs(os.path.join(a.out, "det"), exist_ok=True)
    ids = []
    for f in range(a.frames):
        fid = "%06d" % (2 * f + 1)
        ids.append(fid)
        gts, dets = [], []
        for _ in range(rng.randint(0, 14)):
            cls = rng.choice(GT_CLASSES)
            box = random_object(rng, cls)
            p = project_box(*box)
            if p is None:
                continue
            b, trunc = p
            occ = rng.choice([0, 0, 0, 1, 1, 2, 3])
            alpha = box[6] - math.atan2(box[3], box[5])
            gts.append((cls, trunc, occ, alpha, b, box))
        n_dc = rng.randint(0, 3)
        gt_lines = [line(g[0], g[1], g[2], g[3], g[4], *g[5]) for g in gts]
        dcs = []
        for _ in range(n_dc):
            x1, y1 = rng.uniform(0, W_IMG - 60), rng.uniform(100, 250)
            b = (x1, y1, x1 + rng.uniform(10, 60), y1 + rng.uniform(8, 40))
            dcs.append(b)
            gt_lines.append(line("DontCare", -1, -1, -10, b, -1, -1, -1, -1000, -1000, -1000, -10))
        rng.shuffle(gt_lines)
        # Detections: noisy copies of ground truth, then false positives, up to a.dets.
        for g in gts:
            if len(dets) >= a.dets or rng.random() < 0.15:
                continue
            cls = g[0]
            if cls == "Van" and rng.random() < 0.5:
                cls = "Car"
            elif cls == "Person_sitting" and rng.random() < 0.5:
                cls = "Pedestrian"
            elif cls in ("Truck", "Misc"):
                cls = rng.choice(["Car", "Van", "Misc"])
            elif rng.random() < 0.05:
                cls = rng.choice(["Car", "Pedestrian", "Cyclist"])
            h, w, l, x, y, z, ry = g[5]
            sig = rng.choice([0.02, 0.05, 0.1, 0.3]) * a.noise
            box = [h * (1 + rng.gauss(0, sig / 2)), w * (1 + rng.gauss(0, sig / 2)), l * (1 + rng.gauss(0, sig / 2)),
                   x + rng.gauss(0, sig * 2), y + rng.gauss(0, sig), z + rng.gauss(0, sig * 3),
                   ry + rng.gauss(0, sig * 2) + (math.pi if rng.random() < 0.05 else 0)]
            p = project_box(*box)
            if p is None:
                continue
            alpha = box[6] - math.atan2(box[3], box[5])
            dets.append(line(cls, 0, 0, alpha, p[0], *box, score=rng.uniform(0.3, 1.0) if sig < 0.3 else rng.random()))
        for b in dcs:
            if len(dets) < a.dets and rng.random() < 0.3:
                cls = rng.choice(["Car", "Pedestrian", "Cyclist"])
                dets.append(line(cls, 0, 0, 0.5, (b[0] + 1, b[1] + 1, b[2] - 1, b[3] + 30), *random_object(rng, cls),
                                 score=rng.random()))
        n_fp = 0
        while len(dets) < a.dets and (a.random_fp < 0 or n_fp < a.random_fp):
            n_fp += 1
            cls = rng.choice(["Car"] * 4 + ["Pedestrian", "Cyclist", "Van"])
            box = random_object(rng, cls)
            p = project_box(*box)
            if p is None:
                continue
            alpha = box[6] - math.atan2(box[3], box[5])
            dets.append(line(cls, 0, 0, alpha, p[0], *box, score=rng.random() * 0.8))
        rng.shuffle(dets)
        with open(os.path.join(a.out, "gt", fid + ".txt"), "w") as fh:
            fh.writelines(gt_lines)
        if f >= a.drop_det_files:
            with open(os.path.join(a.out, "det", fid + ".txt"), "w") as fh:
                fh.writelines(dets)
    with open(os.path.join(a.out, "val.txt"), "w") as fh:
        fh.write("\n".join(ids) + "\n")


if __name__ == "__main__":
    main()
