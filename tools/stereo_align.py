#!/usr/bin/python3
"""A Vernier-scale candidate without a network: photometric stereo alignment of M's boxes along the viewing ray.

Issue "a Vernier scale finer than M" asks for a V whose precision floor is below M's residuals. M's error is almost
all depth along the viewing ray (docs/vernier_error_budget.md), and depth is what stereo measures directly: a
point on the car's surface at depth Z appears f·b/Z pixels further left in the right image. This tool moves each
box along the ray through its centre and keeps the offset where the left and the right image agree best on the
box's visible faces (the dense alignment of Stereo R-CNN, Li et al., CVPR 2019), at full image resolution and to
a fraction of a pixel of disparity.

Per box (KITTI camera frame, x right, y down, z forward, metres; box y = bottom centre, ry about -y):
- the visible vertical faces of the cuboid (outward normal towards the left camera's centre) are sampled where the
  left camera's pixel rays hit them, every --stride px, within heights --band (fractions of h above the bottom:
  0.15-0.55 keeps the body and leaves out the wheels' gaps and the narrower cabin) and the inner 80 % of each
  face's width (the body's rounded corners show background);
- for each offset lam in [-search, +search] (step --step m) the points move by lam along the unit ray u from the
  left camera's centre to the box centre, are projected with P2 and P3, and the cost is the mean absolute
  difference of the bilinearly sampled grey levels (0-255); points outside either image do not count, an offset
  where fewer than 30 % remain is not a candidate;
- points that another of the frame's detections (score >= 0.2) hides in the left or the right view are left out
  (the segment from the camera's centre to the point enters that box more than 0.3 m before the point; a box
  whose centre lies within half the sum of both longest sides is the same car, not an occluder); a box left with
  fewer than 20 points that had enough is not aligned and its score is halved (most often a false detection
  behind a nearer car);
- the minimum among |lam| <= 0.4 + 0.06 z (z the box's depth; about twice M's depth error there, so a better
  match metres away cannot pull a box M had right; --floor searches all of it) is refined by a parabola through
  it and its neighbours; x and z move by lam·u (y, the size, the rotation and the score stay M's, as V's
  refinements do); alpha is recomputed.

Outputs are V refinement files: one per frame, the first K lines of M's file (the budget, highest score first) in
M's order, so tools/cascade_policy.py and tools/cascade_oracle.py take them as --v.

usage:
  /usr/bin/python3 tools/stereo_align.py --data DIR/training --proposals OUT/m --out OUT/align_top6
      [--split FILE] [--budget top:6|all]
  /usr/bin/python3 tools/stereo_align.py --data DIR/training --floor [--split FILE] [--frames N] [--seed 1]
      the precision floor: ground-truth Cars displaced along the ray by N(0, (0.3 + 0.02 z) m), aligned, the
      median error left per depth bin and occlusion level
Exit status 0, 1 on a data error, 2 on bad usage.
"""
import argparse
import math
import os
import sys

import cv2
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_train.kitti import DataError, read_calib, read_labels, read_split  # noqa: E402
from cascade_policy import budget_count  # noqa: E402

X, Y, Z, RY, H, W, L, SCORE, ALPHA = 10, 11, 12, 13, 7, 8, 9, 14, 2  # indices in the 15 numbers after the type
MAX_POINTS_PER_FACE = 40000
WINDOW = (0.4, 0.06)  # candidates |offset| <= 0.4 + 0.06 z m: ~2x M's depth error at z (as the engine's default)
OCCLUDER_MIN_SCORE, OCCLUDER_CLEAR = 0.2, 0.3  # detections that can hide others; metres before a point let through
HIDDEN_SCORE_FACTOR = 0.5  # the score of a box the occluders hide (fewer than MIN_POINTS left of enough)
MIN_POINTS = 20  # fewer visible points: the box is not aligned
MAX_POINTS = 2500  # per box: a near car's faces at 2 px would give up to ~50,000 points; a coarser grid then


def project(P, pts):
    """(N, 3) camera-frame points -> pixel u, v through the 3x4 projection P."""
    q = pts @ P[:, :3].T + P[:, 3]
    return q[:, 0] / q[:, 2], q[:, 1] / q[:, 2]


def bilinear(img, u, v):
    """Grey levels at (u, v) (pixel centres at integers) and whether each lies inside the image."""
    h, w = img.shape
    inside = (u >= 0) & (v >= 0) & (u < w - 1) & (v < h - 1)
    u = np.clip(u, 0, w - 1.001)
    v = np.clip(v, 0, h - 1.001)
    u0, v0 = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    fu, fv = u - u0, v - v0
    top = img[v0, u0] * (1 - fu) + img[v0, u0 + 1] * fu
    bottom = img[v0 + 1, u0] * (1 - fu) + img[v0 + 1, u0 + 1] * fu
    return top * (1 - fv) + bottom * fv, inside


def camera_centre(P):
    return -np.linalg.solve(P[:, :3], P[:, 3])


def visible_face_points(box, P, band=(0.15, 0.55), margin=0.1, stride=2.0, max_points=None):
    """Points where camera P's pixel rays (every `stride` px) hit the visible vertical faces of `box` (x, y, z, h, w,
    l, ry), within heights `band` and the faces' inner (1 - 2 margin) width; more than max_points (default
    MAX_POINTS, 0: no limit) -> the grid once more at stride * sqrt(N / max_points). -> (N, 3)."""
    cap = MAX_POINTS if max_points is None else max_points
    pts = face_grid_points(box, P, band, margin, stride)
    if cap and len(pts) > cap:
        pts = face_grid_points(box, P, band, margin, stride * math.sqrt(len(pts) / cap))
    return pts


def face_grid_points(box, P, band, margin, stride):
    x, y, z, h, w, l, ry = box
    c, s = math.cos(ry), math.sin(ry)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # object -> camera; object x along l, z along w
    centre = np.array([x, y - h / 2, z])
    C = camera_centre(P)
    Kinv = np.linalg.inv(P[:, :3])
    y_lo, y_hi = h / 2 - band[1] * h, h / 2 - band[0] * h  # object-frame y (down) of the band's top and bottom
    out = []
    for axis, half, other in ((0, l / 2, w / 2), (2, w / 2, l / 2)):
        across = 2 - axis
        for sign in (1.0, -1.0):
            n_obj = np.zeros(3)
            n_obj[axis] = sign
            normal = R @ n_obj
            face_centre = R @ (n_obj * half) + centre
            if normal @ (C - face_centre) <= 0:
                continue
            extent = other * (1 - 2 * margin)
            corners = []
            for a in (-extent, extent):
                for yy in (y_lo, y_hi):
                    q = n_obj * half
                    q[across], q[1] = a, yy
                    corners.append(R @ q + centre)
            corners = np.array(corners)
            if np.any(corners @ P[2, :3] + P[2, 3] <= 0.1):  # a corner behind the camera: no image box
                continue
            cu, cv = project(P, corners)
            us = np.arange(math.floor(cu.min()), math.ceil(cu.max()) + 1, stride)
            vs = np.arange(math.floor(cv.min()), math.ceil(cv.max()) + 1, stride)
            if len(us) * len(vs) > MAX_POINTS_PER_FACE:  # a face filling the image: a coarser grid, same extent
                k = math.sqrt(len(us) * len(vs) / MAX_POINTS_PER_FACE)
                us = np.linspace(cu.min(), cu.max(), max(2, int(len(us) / k)))
                vs = np.linspace(cv.min(), cv.max(), max(2, int(len(vs) / k)))
            U, V = np.meshgrid(us, vs)
            rays = np.stack([U.ravel(), V.ravel(), np.ones(U.size)], 1) @ Kinv.T
            denom = rays @ normal
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (normal @ (face_centre - C)) / denom
            hit = C + t[:, None] * rays
            q = (hit - centre) @ R  # back to the object frame
            keep = (t > 0) & (np.abs(q[:, across]) <= extent) & (q[:, 1] >= y_lo) & (q[:, 1] <= y_hi)
            out.append(hit[keep])
    return np.concatenate(out) if out else np.zeros((0, 3))


def hidden_by(C, pts, box, clear=OCCLUDER_CLEAR):
    """Which of pts (N, 3) the cuboid box hides from camera centre C: the segment C -> point enters it more than
    `clear` metres before the point (slab test in the box's frame)."""
    x, y, z, h, w, l, ry = box
    c, s = math.cos(ry), math.sin(ry)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    o = (C - np.array([x, y - h / 2, z])) @ R
    d = (pts - C) @ R
    length = np.linalg.norm(d, axis=1)
    half = np.array([l / 2, h / 2, w / 2])
    tn = np.zeros(len(pts))
    tf = 1 - clear / np.maximum(length, 1e-9)
    out = np.zeros(len(pts), bool)  # a slab the segment runs parallel to and outside of
    for a in range(3):
        par = np.abs(d[:, a]) < 1e-12
        out |= par & (abs(o[a]) > half[a])
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = np.where(par, -np.inf, (-half[a] - o[a]) / d[:, a])
            t2 = np.where(par, np.inf, (half[a] - o[a]) / d[:, a])
        tn = np.maximum(tn, np.minimum(t1, t2))
        tf = np.minimum(tf, np.maximum(t1, t2))
    return (length > clear) & ~out & (tn <= tf)


def may_occlude(occluder, box):
    """False when the BEV centres are closer than half the sum of the longest sides (the same car, or another
    hypothesis of it: cars do not overlap)."""
    return math.hypot(occluder[0] - box[0], occluder[2] - box[2]) > (max(occluder[4], occluder[5]) +
                                                                     max(box[4], box[5])) / 2


def unhidden_points(box, P2, P3, band, occluders):
    """-> (the visible face points no occluder hides in either view, how many there were before the occluders)."""
    pts = visible_face_points(box, P2, band)
    unmasked = len(pts)
    for occ in occluders:
        if len(pts) and may_occlude(occ, box):
            pts = pts[~(hidden_by(camera_centre(P2), pts, occ) | hidden_by(camera_centre(P3), pts, occ))]
    return pts, unmasked


def cost_curve(box, P2, P3, left, right, band=(0.15, 0.55), search=2.0, step=0.02, occluders=(), pts=None):
    """-> (offsets, costs, u): the mean absolute grey-level difference of the box's visible-face points between
    the two images for each offset (metres) along the unit ray u (left camera centre -> box centre); inf where
    fewer than 30 % of the points fall inside both images, all inf when the box shows fewer than 20 points. pts: the
    box's points when already sampled (unhidden_points), else sampled here with `occluders`."""
    centre = np.array([box[0], box[1] - box[3] / 2, box[2]])
    C = camera_centre(P2)
    u = (centre - C) / np.linalg.norm(centre - C)
    lams = np.arange(-search, search + step / 2, step)
    costs = np.full(len(lams), np.inf)
    if pts is None:
        pts, _ = unhidden_points(box, P2, P3, band, occluders)
    if len(pts) < MIN_POINTS:
        return lams, costs, u
    for i, lam in enumerate(lams):
        p = pts + lam * u
        if np.any(p[:, 2] < 0.5):
            continue
        ul, vl = project(P2, p)
        ur, vr = project(P3, p)
        a, in_a = bilinear(left, ul, vl)
        b, in_b = bilinear(right, ur, vr)
        both = in_a & in_b
        if both.sum() >= 0.3 * len(p):
            costs[i] = np.mean(np.abs(a[both] - b[both]))
    return lams, costs, u


def align_along_ray(box, P2, P3, left, right, band=(0.15, 0.55), search=2.0, step=0.02, window=None,
                    occluders=(), pts=None):
    """-> (lam, u): the offset in metres along the unit ray u (left camera centre -> box centre) that best aligns
    the box's visible faces in the two grey images, among |lam| <= window[0] + window[1] * z (z the box's depth;
    None: all of +-search); lam 0 when no candidate has a cost."""
    lams, costs, u = cost_curve(box, P2, P3, left, right, band, search, step, occluders, pts)
    if window is not None:
        costs = np.where(np.abs(lams) <= window[0] + window[1] * max(box[2], 0.0) + 1e-9, costs, np.inf)
    k = int(np.argmin(costs))
    if not np.isfinite(costs[k]):
        return 0.0, u
    lam = lams[k]
    if 0 < k < len(lams) - 1 and np.isfinite(costs[k - 1]) and np.isfinite(costs[k + 1]):
        curv = costs[k - 1] - 2 * costs[k] + costs[k + 1]
        if curv > 0:
            lam += step * 0.5 * (costs[k - 1] - costs[k + 1]) / curv
    return float(lam), u


def read_grey(path):
    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise DataError(f"{path}: missing or not an image")
    return img.astype(np.float32)


def read_frame(data, fid):
    cal = read_calib(os.path.join(data, "calib", fid + ".txt"))
    left = read_grey(os.path.join(data, "image_2", fid + ".png"))
    right = read_grey(os.path.join(data, "image_3", fid + ".png"))
    if left.shape != right.shape:
        raise DataError(f"{os.path.join(data, 'image_3', fid + '.png')}: {right.shape[1]}x{right.shape[0]}, the "
                        f"left image is {left.shape[1]}x{left.shape[0]}")
    return cal["P2"], cal["P3"], left, right


def box_of(v):
    return (v[X], v[Y], v[Z], v[H], v[W], v[L], v[RY])


def refine_lines(lines, P2, P3, left, right, band, window=WINDOW, frame_lines=None):
    """M's detection lines (highest score first) -> the same lines with x, z (and alpha) aligned. frame_lines: all
    of the frame's detections (default `lines`); those scoring >= OCCLUDER_MIN_SCORE can hide the others' faces."""
    occluders = []
    for text in (lines if frame_lines is None else frame_lines):
        v = [float(t) for t in text.split()[1:]]
        if v[SCORE] >= OCCLUDER_MIN_SCORE:
            occluders.append(box_of(v))
    out = []
    for text in lines:
        p = text.split()
        v = [float(t) for t in p[1:]]
        box = box_of(v)
        pts, unmasked = unhidden_points(box, P2, P3, band, occluders)
        lam, u = align_along_ray(box, P2, P3, left, right, band, window=window, pts=pts)
        if unmasked >= MIN_POINTS > len(pts):  # hidden by nearer detections: most often a false one
            v[SCORE] *= HIDDEN_SCORE_FACTOR
        v[X] += lam * u[0]
        v[Z] += lam * u[2]
        v[ALPHA] = math.atan2(math.sin(v[RY] - math.atan2(v[X], v[Z])), math.cos(v[RY] - math.atan2(v[X], v[Z])))
        out.append(p[0] + " " + " ".join(f"{q:.6f}" for q in v))
    return out


def read_detections(path):
    """The non-empty lines of a detection file, checked (16 fields, finite numbers), highest score first."""
    try:
        with open(path) as f:
            lines = [ln for ln in f.read().splitlines() if ln.strip()]
    except OSError as e:
        raise DataError(f"{path}: cannot read detections: {e.strerror}") from None
    for n, ln in enumerate(lines, 1):
        p = ln.split()
        if len(p) != 16:
            raise DataError(f"{path}:{n}: expected 16 fields (a detection with a score), got {len(p)}")
        try:
            vals = [float(t) for t in p[1:]]
        except ValueError:
            raise DataError(f"{path}:{n}: a numeric field is not a number") from None
        if not all(math.isfinite(t) for t in vals):
            raise DataError(f"{path}:{n}: non-finite value")
    return sorted(lines, key=lambda ln: -float(ln.split()[15]))


def write_atomic(path, lines):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("".join(ln + "\n" for ln in lines))
    os.replace(tmp, path)


def floor(data, ids, seed, band):
    """The precision floor on ground-truth Cars displaced along the ray (all of +-2 m searched; the frame's other
    labelled objects as the occluders); prints the table, returns the rows."""
    rng = np.random.default_rng(seed)
    rows = []
    for fid in ids:
        P2, P3, left, right = read_frame(data, fid)
        labels = [g for g in read_labels(os.path.join(data, "label_2", fid + ".txt")) if g["type"] != "DontCare"]
        others = [(g["x"], g["y"], g["z"], g["h"], g["w"], g["l"], g["ry"]) for g in labels]  # the true occluders
        for g in labels:
            if g["type"] != "Car" or not 2.0 <= g["z"] <= 50.0:
                continue
            centre = np.array([g["x"], g["y"] - g["h"] / 2, g["z"]])
            u = (centre - camera_centre(P2)) / np.linalg.norm(centre - camera_centre(P2))
            e = rng.normal(0.0, 0.3 + 0.02 * g["z"])
            box = (g["x"] + e * u[0], g["y"], g["z"] + e * u[2], g["h"], g["w"], g["l"], g["ry"])
            lam, _ = align_along_ray(box, P2, P3, left, right, band, occluders=others)
            rows.append((g["z"], g["occluded"], abs(e), abs(e + lam)))
    r = np.array(rows).reshape(-1, 4)
    print("| depth | occlusion | boxes | median displacement | median error after alignment | within 0.1 m |")
    print("|---|---|---|---|---|---|")
    for lo, hi in ((0, 10), (10, 20), (20, 30), (30, 50)):
        for occ in (0, 1, 2):
            m = (r[:, 0] >= lo) & (r[:, 0] < hi) & (r[:, 1] == occ)
            if m.any():
                print(f"| {lo}-{hi} m | {occ} | {int(m.sum())} | {np.median(r[m, 2]):.3f} m | "
                      f"{np.median(r[m, 3]):.3f} m | {np.mean(r[m, 3] < 0.1) * 100:.0f}% |")
    return r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="KITTI split folder (image_2, image_3, calib; label_2 for --floor)")
    ap.add_argument("--proposals", help="M's detections (snvc detect --out), one file per frame")
    ap.add_argument("--out", help="output folder for the aligned boxes (created when missing)")
    ap.add_argument("--split", help="frame ids, one per line (default: every file of --proposals or label_2)")
    ap.add_argument("--budget", default="top:6", help="all or top:K: which of a frame's boxes (default top:6)")
    ap.add_argument("--band", default="0.15,0.55", help="heights of the faces used, fractions of h (default 0.15,0.55)")
    ap.add_argument("--floor", action="store_true", help="measure the precision floor on the ground truth instead")
    ap.add_argument("--frames", type=int, default=0, help="with --floor: only the first N frames")
    ap.add_argument("--seed", type=int, default=1, help="with --floor: the displacements' seed (default 1)")
    a = ap.parse_args(argv)
    try:
        band = tuple(float(t) for t in a.band.split(","))
        if len(band) != 2 or not 0.0 <= band[0] < band[1] <= 1.0:
            raise ValueError
    except ValueError:
        ap.error(f"--band '{a.band}': expected two fractions LO,HI with 0 <= LO < HI <= 1")
    if not (a.budget == "all" or (a.budget.startswith("top:") and a.budget[4:].isdigit())):
        ap.error(f"--budget '{a.budget}': expected all or top:K")
    if not a.floor and (not a.proposals or not a.out):
        ap.error("--proposals and --out are required (or --floor)")
    try:
        if a.split:
            ids = read_split(a.split)
        else:
            src = os.path.join(a.data, "label_2") if a.floor else a.proposals
            if not os.path.isdir(src):
                raise DataError(f"{src}: no such folder")
            ids = sorted(f[:-4] for f in os.listdir(src) if f.endswith(".txt"))
        if a.floor:
            floor(a.data, ids[:a.frames] if a.frames else ids, a.seed, band)
            return 0
        jobs = []
        for fid in ids:  # every input checked before the first output
            lines = read_detections(os.path.join(a.proposals, fid + ".txt"))
            for sub, ext in (("calib", ".txt"), ("image_2", ".png"), ("image_3", ".png")):
                if not os.path.isfile(os.path.join(a.data, sub, fid + ext)):
                    raise DataError(f"{os.path.join(a.data, sub, fid + ext)}: missing")
            jobs.append((fid, lines[:budget_count(a.budget, len(lines))], lines))
        os.makedirs(a.out, exist_ok=True)
        boxes = 0
        for n, (fid, lines, frame_lines) in enumerate(jobs, 1):
            P2, P3, left, right = read_frame(a.data, fid)
            write_atomic(os.path.join(a.out, fid + ".txt"),
                         refine_lines(lines, P2, P3, left, right, band, frame_lines=frame_lines))
            boxes += len(lines)
            if n % 50 == 0 or n == len(jobs):
                print(f"stereo_align: {n}/{len(jobs)} frames, {boxes} boxes", flush=True)
    except DataError as e:
        print(f"stereo_align: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
