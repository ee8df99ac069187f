"""Training samples: ESA proposals, the network inputs built exactly as at inference, and the targets.

ESA ("error-statistics-agnostic") proposals, paper §3.3 / docs/spec/va_model.md §5.2: every ground-truth car is
perturbed on-line by independent Gaussian noise on [h, w, l, x, y_b, z, ry]; the perturbed box is the proposal, and its
crops and grid come from snvc_ref_geometry, the reference that the C++ geometry is tested against (tests/geometry).

Targets (docs/spec/va_model.md §5.3, with the official label bugs fixed):
  ncf      [K, N_l, N_w] Gaussian part maps, peak 1 at the grid cell *nearest* to the part (the official code floors,
           a bias of up to one cell), sigma in cells, window (6 sigma + 1)^2.
  coords   [K, 2] normalised part coordinates ((x - x_min)/(x_max - x_min), (z - z_min)/(z_max - z_min)) in the
           proposal's local frame, clamped to [0, 1] (the sigmoid's range), K = num_parts (parts in §4.3 order).
  occ      [N_h, N_w, N_l] int8: -1 ignore, 1 = a voxel holding a LiDAR point inside the ground-truth box, 0 = a grid
           point outside the ground-truth box. Voxels are indexed from the grid's own centre (y_b - h/2) by the
           nearest grid point; the official code indexed from the crop cuboid's centre (8 cells too low, clipped).
  left_mask, right_mask  (with --w-mask, not in the paper) int8 [S/4, S/4] per view on the feature map's pixels:
           the LiDAR point nearest to the camera in a pixel decides it, 1 = inside the ground-truth box, 0 = anything
           else, -1 = no point. Supervises which feature pixels show the car (its silhouette: the lateral position
           that the BEV IoU depends on most) densely, through a 1x1 probe that is not part of the network.
"""
import math

import numpy as np
import torch

import snvc_ref_geometry as geo
from snvc_ref.vs_sampling import proposal_gv_grid, sample_gv

from .kitti import Frame, read_calib, read_labels, read_rgb, read_velodyne, velo_to_rect

DEFAULT_NOISE = dict(x=0.3, y=0.0, z=0.3, h=0.05, w=0.05, l=0.05, ry_deg=5.0)
NOISE_KEYS = ("h", "w", "l", "x", "y", "z", "ry_deg")


DEPTH_SCALE_CAP = 6.0


def depth_scale(noise, z):
    """How much the x and z sigmas grow at depth z: 1 + depth_q * z^2, at most DEPTH_SCALE_CAP (1 without depth_q).
    Stereo depth error grows with depth squared; M's residuals do (docs/vernier_error_budget.md)."""
    return min(DEPTH_SCALE_CAP, 1.0 + noise.get("depth_q", 0.0) * z * z)


def perturb(gt, noise, rng):
    """ESA proposal: gt + N(0, sigma^2) per field, sigma from noise (metres; ry in degrees), the x and z sigmas
    times depth_scale(noise, gt z); dims stay >= 0.1 m."""
    p = dict(gt)
    grow = depth_scale(noise, gt["z"])
    for k in ("h", "w", "l", "x", "y", "z"):
        if noise[k] > 0:
            p[k] = gt[k] + rng.normal(0.0, noise[k] * (grow if k in ("x", "z") else 1.0))
    for k in ("h", "w", "l"):
        p[k] = max(p[k], 0.1)
    if noise["ry_deg"] > 0:
        p["ry"] = geo.wrap_pi(gt["ry"] + rng.normal(0.0, math.radians(noise["ry_deg"])))
    return p


def visible(box, cfg, calib):
    """What snvc refine requires of a proposal: the crop cuboid in front of both cameras."""
    for P in (calib["P2"], calib["P3"]):
        _, depth = geo.project(P, geo.box_points(geo.crop_cuboid(box, cfg)))
        if np.any(depth <= 0.1):
            return False
    return True


def network_inputs(box, cfg, left_rgb, right_rgb, calib, affines=None):
    """(left crop [3,S,S], right crop, left grid [P,2], right grid) as float32, the inference construction.
    affines: a list that receives the two views' crop transforms."""
    out = []
    grids = []
    for img, P in ((left_rgb, calib["P2"]), (right_rgb, calib["P3"])):
        vg = geo.view_geometry(box, cfg, P)
        crop = geo.crop_image(img, vg["affine"], cfg["crop"])
        out.append(geo.normalise(crop, cfg["img_mean"], cfg["img_std"]))
        grids.append(geo.grid_coordinates(box, cfg, P, vg["affine"]).astype(np.float32))
        if affines is not None:
            affines.append(vg["affine"])
    return out[0], out[1], grids[0], grids[1]


# HRNet's output: crop pixel x_c lies in feature pixel floor(x_c / 4) (docs/spec/va_model.md §2.5 step 4)
FEATURE_STRIDE = 4


def mask_target(gt, P, M, cfg, lidar_rect):
    """int8 [S/4, S/4]: per feature pixel, the nearest LiDAR point seen through it is inside gt (1), elsewhere (0),
    or there is none (-1)."""
    n = cfg["crop"] // FEATURE_STRIDE
    out = np.full((n, n), -1, np.int8)
    pts = lidar_rect[lidar_rect[:, 2] > 0.5]
    if not len(pts):
        return out
    xc, depth = geo.crop_pixels(P, M, pts)
    col = np.floor(xc[:, 0] / FEATURE_STRIDE).astype(np.int64)
    row = np.floor(xc[:, 1] / FEATURE_STRIDE).astype(np.int64)
    ok = (col >= 0) & (col < n) & (row >= 0) & (row < n)
    if not ok.any():
        return out
    col, row, depth, inside = col[ok], row[ok], depth[ok], inside_box(pts[ok], gt)
    order = np.argsort(-depth)        # far to near: the nearest point of a pixel is written last
    out[row[order], col[order]] = inside[order].astype(np.int8)
    return out


def _to_local(pts, box):
    """Camera points [n, 3] -> the proposal RoI frame (x lateral e_w, y down, z along the length e_l)."""
    return (pts - geo.roi_centre(box)) @ geo.roi_basis(box["ry"])


def _to_object(pts, gt):
    """Camera points [n, 3] -> the box's object frame (x along l, y down from the bottom centre, z along w)."""
    c, s = math.cos(gt["ry"]), math.sin(gt["ry"])
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return (pts - np.array([gt["x"], gt["y"], gt["z"]])) @ R


def inside_box(pts, gt):
    o = _to_object(pts, gt)
    return (np.abs(o[:, 0]) <= gt["l"] / 2) & (o[:, 1] <= 0) & (o[:, 1] >= -gt["h"]) & (np.abs(o[:, 2]) <= gt["w"] / 2)


def spacing(cfg):
    nh, nw, nl = cfg["grid"]
    return ((cfg["x_range"][1] - cfg["x_range"][0]) / (nw - 1), (cfg["y_range"][1] - cfg["y_range"][0]) / (nh - 1),
            (cfg["z_range"][1] - cfg["z_range"][0]) / (nl - 1))


def part_targets(gt, box, cfg, num_parts, sigma):
    """(ncf [K, N_l, N_w] float32, coords [K, 2] float32, local part positions [K, 2] metres)."""
    nh, nw, nl = cfg["grid"]
    dx, _, dz = spacing(cfg)
    (x0, x1), (z0, z1) = cfg["x_range"], cfg["z_range"]
    loc = _to_local(geo.box_points(gt), box)[:num_parts]
    maps = np.zeros((num_parts, nl, nw), np.float32)
    r = 3 * sigma
    kk, jj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    g = np.exp(-(kk ** 2 + jj ** 2) / (2.0 * sigma ** 2)).astype(np.float32)
    for p in range(num_parts):
        j = int(round((loc[p, 0] - x0) / dx))
        k = int(round((loc[p, 2] - z0) / dz))
        ka, kb, ja, jb = max(k - r, 0), min(k + r + 1, nl), max(j - r, 0), min(j + r + 1, nw)
        if ka < kb and ja < jb:
            maps[p, ka:kb, ja:jb] = g[ka - (k - r):kb - (k - r), ja - (j - r):jb - (j - r)]
    q = np.stack([(loc[:, 0] - x0) / (x1 - x0), (loc[:, 2] - z0) / (z1 - z0)], axis=1)
    return maps, np.clip(q, 0.0, 1.0).astype(np.float32), loc[:, [0, 2]]


def occupancy_target(gt, box, cfg, lidar_rect):
    nh, nw, nl = cfg["grid"]
    occ = np.full((nh, nw, nl), -1, np.int8)
    gp = geo.grid_points(box, cfg)
    occ.reshape(-1)[~inside_box(gp, gt)] = 0
    if len(lidar_rect):
        pts = lidar_rect[inside_box(lidar_rect, gt)]
        loc = _to_local(pts, box)
        dx, dy, dz = spacing(cfg)
        j = np.rint((loc[:, 0] - cfg["x_range"][0]) / dx).astype(np.int64)
        i = np.rint((loc[:, 1] - cfg["y_range"][0]) / dy).astype(np.int64)
        k = np.rint((loc[:, 2] - cfg["z_range"][0]) / dz).astype(np.int64)
        ok = (i >= 0) & (i < nh) & (j >= 0) & (j < nw) & (k >= 0) & (k < nl)
        occ[i[ok], j[ok], k[ok]] = 1
    return occ


class InstanceDB:
    """Every trainable ground-truth car of a split: type Car (Van too if asked), truncation < 0.8
    (docs/spec/va_model.md §5.2), depth within depth_range, crop cuboid in front of both cameras."""

    def __init__(self, root, ids, classes=("Car",), depth_range=(2.0, 70.0)):
        self.root = root
        self.items = []
        for fid in ids:
            for lab in read_labels(Frame(root, fid).label):
                if lab["type"] in classes and lab["truncated"] < 0.8 and depth_range[0] <= lab["z"] <= depth_range[1]:
                    self.items.append((fid, lab))

    def __len__(self):
        return len(self.items)


class SampleBuilder:
    """Build sample number s: instance and noise drawn from a generator seeded by (seed, s), so a sample depends only
    on (seed, s): deterministic with any number of workers and across --resume."""

    def __init__(self, db, cfg, noise, seed, sigma=1, with_occupancy=True, gv_cache=None, with_masks=False):
        """gv_cache (a GVCache): build V-S samples, the input voxel sampled from M's GV, instead of V-A's crops
        and grids. with_masks (V-A with LiDAR): also the per-view silhouette targets left_mask, right_mask."""
        self.db, self.cfg, self.noise, self.seed, self.sigma = db, cfg.to_dict(), noise, seed, sigma
        self.config = cfg
        self.num_parts = cfg.num_parts
        self.with_occupancy = with_occupancy
        self.gv_cache = gv_cache
        self.with_masks = with_masks and with_occupancy and gv_cache is None
        self._cache = {}

    def _frame(self, fid):
        if fid not in self._cache:
            if len(self._cache) >= 8:
                self._cache.pop(next(iter(self._cache)))
            fr = Frame(self.db.root, fid)
            calib = read_calib(fr.calib)
            lidar = velo_to_rect(read_velodyne(fr.velodyne), calib) if self.with_occupancy else np.zeros((0, 3))
            self._cache[fid] = (read_rgb(fr.left), read_rgb(fr.right), calib, lidar)
        return self._cache[fid]

    def build(self, s, index=None):
        rng = np.random.default_rng([self.seed, s])
        idx = int(rng.integers(len(self.db))) if index is None else index
        fid, gt = self.db.items[idx]
        left, right, calib, lidar = self._frame(fid)
        for _ in range(100):
            box = perturb(gt, self.noise, rng)
            if visible(box, self.cfg, calib):
                break
        else:
            box = dict(gt)
        ncf, coords, _ = part_targets(gt, box, self.cfg, self.num_parts, self.sigma)
        out = dict(ncf=ncf, coords=coords,
                   proposal=np.array([box[k] for k in ("h", "w", "l", "x", "y", "z", "ry")], np.float64),
                   gt=np.array([gt[k] for k in ("h", "w", "l", "x", "y", "z", "ry")], np.float64))
        if self.gv_cache is not None:
            gv = torch.from_numpy(self.gv_cache.get(fid).astype(np.float32))[None]
            grid = proposal_gv_grid(self.gv_cache.m_cfg, box, self.cfg)[None]
            out["voxel"] = sample_gv(gv, grid, self.config)[0].numpy()
        else:
            affines = []
            lc, rc, lg, rg = network_inputs(box, self.cfg, left, right, calib, affines)
            out.update(left_crop=lc, right_crop=rc, left_grid=lg, right_grid=rg)
            if self.with_masks:
                out["left_mask"] = mask_target(gt, calib["P2"], affines[0], self.cfg, lidar)
                out["right_mask"] = mask_target(gt, calib["P3"], affines[1], self.cfg, lidar)
        if self.with_occupancy:
            out["occ"] = occupancy_target(gt, box, self.cfg, lidar)
        return out
