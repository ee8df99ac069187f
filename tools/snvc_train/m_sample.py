"""Training samples of the main-scale network M (docs/spec/main_scale.md §13): a stereo frame as the network sees
it (tools/snvc_ref/main_preprocess.py, the engine's arithmetic), its depth target and its anchor targets.

Depth: the left view's depth map (snvc-synth --depth writes depth_2/<id>.png, 16-bit, metres * 256, 0 = none),
else a sparse one from the LiDAR scan (points in front of the camera, nearest point per pixel), mapped to the
network input by the nearest source pixel; -1 = ignored (unknown, outside (grid_z[0], grid_z[1]], padding).

Anchors (docs/spec/main_scale.md §8, §13.2): one per BEV cell (row i = Z index, far first; column j = X index), heading
a = 0..A-1 (2 pi a / A) and class c, at (x_j, anchor_y[c], z_i) with the class's anchor size. For each ground-truth
car (types Car and Van, truncation < 0.98; class "Car" of the config), d = the mean BEV distance between the anchor's
and the box's corresponding bottom corners (clamped at 5 m); the k = floor(w l / (vx vz) / 4) anchors with the
smallest d < 5 m are positive for it, and an anchor positive for several boxes takes the nearer box (boxes are
processed far to near). The centerness target of a positive is exp(-(d - d_min)), d_min the smallest d of its box.
"""
import math
import os

import cv2
import numpy as np

from snvc_ref.main_postprocess import corners3d
from snvc_ref.main_preprocess import depth_target, network_camera, preprocess_bgr

from .kitti import Frame, read_calib, read_labels, read_velodyne, velo_to_rect

POSITIVE_TYPES = ("Car", "Van")


def bottom_corners(x, z, w, l, ry):
    """BEV corners [..., 4, 2] (x, z) in the order (l/2, w/2), (l/2, -w/2), (-l/2, -w/2), (-l/2, w/2)."""
    c, s = np.cos(ry), np.sin(ry)
    xo = np.array([l / 2, l / 2, -l / 2, -l / 2])
    zo = np.array([w / 2, -w / 2, -w / 2, w / 2])
    c, s = np.asarray(c)[..., None], np.asarray(s)[..., None]
    return np.stack([np.asarray(x)[..., None] + c * xo + s * zo, np.asarray(z)[..., None] - s * xo + c * zo], -1)


class AnchorSet:
    """The anchors of a config: centres xs [X], zs [Z], headings [A], bottom corners per class [K][Z, X, A, 4, 2]."""

    def __init__(self, cfg):
        self.cfg = cfg
        xs, _, zs = cfg.voxel_centres()
        self.xs, self.zs = np.array(xs), np.array(zs)
        A = cfg.num_headings
        self.headings = np.array([2 * math.pi * a / A for a in range(A)])
        Zg, Xg, Ag = np.meshgrid(self.zs, self.xs, self.headings, indexing="ij")
        self.corners = []
        for (h, w, l) in cfg.anchor_sizes:
            self.corners.append(bottom_corners(Xg, Zg, w, l, Ag))

    def assign(self, boxes, cls_index):
        """boxes: dicts (x, y [bottom], z, h, w, l, ry) of class cls_index. Returns (labels [A*K, Z, X] float32 0/1,
        positives: int array [P, 4] of (c, a, i, j), target corners [P, 8, 3] float32 relative to each anchor point,
        centerness targets [P] float32)."""
        cfg = self.cfg
        Z, X, A, K = len(self.zs), len(self.xs), cfg.num_headings, cfg.num_classes
        owner = -np.ones((Z, X, A), dtype=np.int64)
        ctr = np.zeros((Z, X, A), dtype=np.float64)
        order = sorted(range(len(boxes)), key=lambda b: -boxes[b]["z"])   # far to near: the nearer box wins
        for b in order:
            g = boxes[b]
            gc = bottom_corners(g["x"], g["z"], g["w"], g["l"], g["ry"])  # [4, 2]
            d = np.linalg.norm(self.corners[cls_index] - gc, axis=-1).mean(-1)  # [Z, X, A]
            d = np.minimum(d, 5.0)
            k = int(math.floor(g["w"] * g["l"] / (cfg.voxel[0] * cfg.voxel[2]) / 4))
            flat = d.ravel()
            cand = np.nonzero(flat < 5.0)[0]
            if k < 1 or len(cand) == 0:
                continue
            top = cand[np.argsort(flat[cand], kind="stable")[:k]]
            dmin = flat[top].min()
            owner.ravel()[top] = b
            ctr.ravel()[top] = np.exp(-(flat[top] - dmin))
        labels = np.zeros((A * K, Z, X), dtype=np.float32)
        pos = np.argwhere(owner >= 0)  # (i, j, a)
        targets = np.zeros((len(pos), 8, 3), dtype=np.float32)
        cts = np.zeros(len(pos), dtype=np.float32)
        ay = cfg.anchor_y[cls_index]
        for n, (i, j, a) in enumerate(pos):
            g = boxes[owner[i, j, a]]
            labels[a * K + cls_index, i, j] = 1.0
            corners = corners3d(g["x"], g["y"] - g["h"] / 2, g["z"], g["h"], g["w"], g["l"], g["ry"])
            targets[n] = corners - np.array([self.xs[j], ay, self.zs[i]])
            cts[n] = ctr[i, j, a]
        positives = np.array([(cls_index, a, i, j) for (i, j, a) in pos], dtype=np.int64).reshape(-1, 4)
        return labels, positives, targets, cts


def sparse_depth(lidar_rect, P2, h0, w0):
    """Depth [H0, W0] from LiDAR points (rect frame): z of the nearest point per pixel, 0 elsewhere."""
    pts = lidar_rect[lidar_rect[:, 2] > 2.0]
    uvw = (P2 @ np.concatenate([pts, np.ones((len(pts), 1))], 1).T).T
    u = np.rint(uvw[:, 0] / uvw[:, 2]).astype(int)
    v = np.rint(uvw[:, 1] / uvw[:, 2]).astype(int)
    ok = (u >= 0) & (u < w0) & (v >= 0) & (v < h0)
    u, v, z = u[ok], v[ok], pts[ok, 2]
    out = np.zeros((h0, w0), dtype=np.float64)
    order = np.argsort(-z)  # far first, so the nearest point is written last
    out[v[order], u[order]] = z[order]
    return out


class FrameSampleBuilder:
    """Sample s = frame ids[s % len(ids)]: deterministic, any number of workers."""

    def __init__(self, root, ids, cfg):
        self.root, self.ids, self.cfg = root, list(ids), cfg
        self.anchors = AnchorSet(cfg)
        if "Car" not in cfg.class_names:
            raise ValueError("the config has no class 'Car' to train")
        self.car = cfg.class_names.index("Car")

    def build(self, s):
        cfg = self.cfg
        fid = self.ids[s % len(self.ids)]
        fr = Frame(self.root, fid)
        left = cv2.imread(fr.left, cv2.IMREAD_COLOR)
        right = cv2.imread(fr.right, cv2.IMREAD_COLOR)
        if left is None or right is None:
            raise FileNotFoundError(f"frame {fid}: cannot read {fr.left if left is None else fr.right}")
        calib = read_calib(fr.calib)
        lt, (h0, w0), y0 = preprocess_bgr(cfg, left)
        rt, _, _ = preprocess_bgr(cfg, right)
        P2n, fub = network_camera(cfg, calib["P2"], calib["P3"], y0)
        dpath = fr.left.replace("image_2", "depth_2")
        dimg = cv2.imread(dpath, cv2.IMREAD_UNCHANGED) if os.path.exists(dpath) else None
        if dimg is not None:
            depth = dimg.astype(np.float64) / 256.0
        else:
            depth = sparse_depth(velo_to_rect(read_velodyne(fr.velodyne), calib), calib["P2"], h0, w0)
        boxes = [b for b in read_labels(fr.label) if b["type"] in POSITIVE_TYPES and b["truncated"] < 0.98]
        labels, pos, tgt, ctr = self.anchors.assign(boxes, self.car)
        return dict(left=lt, right=rt, P2=P2n.astype(np.float32), fub=np.float32(fub),
                    depth=depth_target(cfg, depth, y0), cls=labels, pos=pos, corners=tgt, centerness=ctr,
                    id=fid)
