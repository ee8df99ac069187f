"""KITTI object-layout reading for training: labels, calibration, velodyne scans, images.

Label boxes are dicts h, w, l, x, y, z, ry in the rectified left-camera frame (y = bottom centre, metres, radians),
the convention of snvc_ref_geometry. Errors name the file and line.
"""
import os

import cv2
import numpy as np


class DataError(ValueError):
    """Malformed or missing dataset file; the message names it."""


LABEL_FIELDS = 15


def read_labels(path):
    """-> list of dicts (type, truncated, occluded, alpha, bbox, h, w, l, x, y, z, ry[, score])."""
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise DataError(f"{path}: cannot read labels: {e.strerror}") from None
    out = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        p = line.split()
        if len(p) not in (15, 16):
            raise DataError(f"{path}:{n}: expected 15 or 16 fields, got {len(p)}")
        try:
            v = [float(x) for x in p[1:]]
        except ValueError:
            raise DataError(f"{path}:{n}: a numeric field is not a number") from None
        if not all(np.isfinite(v)):
            raise DataError(f"{path}:{n}: non-finite value")
        d = dict(type=p[0], truncated=v[0], occluded=int(v[1]), alpha=v[2], bbox=v[3:7], h=v[7], w=v[8], l=v[9],
                 x=v[10], y=v[11], z=v[12], ry=v[13], line=n)
        if len(v) == 15:
            d["score"] = v[14]
        out.append(d)
    return out


def read_calib(path):
    """-> dict P2, P3 (3x4), R0_rect (3x3), Tr_velo_to_cam (3x4), float64."""
    want = {"P2": 12, "P3": 12, "R0_rect": 9, "Tr_velo_to_cam": 12}
    got = {}
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise DataError(f"{path}: cannot read calibration: {e.strerror}") from None
    for n, line in enumerate(lines, 1):
        if ":" not in line:
            continue
        key, rest = line.split(":", 1)
        if key in want:
            try:
                vals = np.array([float(x) for x in rest.split()], dtype=np.float64)
            except ValueError:
                raise DataError(f"{path}:{n}: {key} has a non-numeric value") from None
            if vals.size != want[key] or not np.all(np.isfinite(vals)):
                raise DataError(f"{path}:{n}: {key} needs {want[key]} finite numbers, got {vals.size}")
            got[key] = vals.reshape(3, 3) if key == "R0_rect" else vals.reshape(3, 4)
    missing = [k for k in want if k not in got]
    if missing:
        raise DataError(f"{path}: missing {', '.join(missing)}")
    return got


def read_velodyne(path):
    """-> [n, 4] float32 (x, y, z, reflectance) in the velodyne frame."""
    try:
        raw = np.fromfile(path, dtype=np.float32)
    except OSError as e:
        raise DataError(f"{path}: cannot read velodyne scan: {e.strerror}") from None
    if raw.size % 4 != 0:
        raise DataError(f"{path}: size {raw.size * 4} bytes is not a multiple of 16 (x, y, z, r float32)")
    pts = raw.reshape(-1, 4)
    if not np.all(np.isfinite(pts)):
        raise DataError(f"{path}: non-finite point")
    return pts


def velo_to_rect(pts, calib):
    """velodyne points [n, >=3] -> rectified camera frame [n, 3]: R0_rect (Tr_velo_to_cam [x y z 1])."""
    hom = np.concatenate([pts[:, :3].astype(np.float64), np.ones((len(pts), 1))], axis=1)
    return (calib["R0_rect"] @ (calib["Tr_velo_to_cam"] @ hom.T)).T


def read_rgb(path):
    """8-bit RGB image as the official code reads it (BGR with orientation ignored, converted to RGB)."""
    img = cv2.imread(path, cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION)
    if img is None:
        raise DataError(f"{path}: missing or unreadable image")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def read_split(path):
    try:
        with open(path) as f:
            ids = [s.strip() for s in f.read().split()]
    except OSError as e:
        raise DataError(f"{path}: cannot read split file: {e.strerror}") from None
    for s in ids:
        if not s.isdigit():
            raise DataError(f"{path}: frame id {s!r} is not a number")
    return [s.zfill(6) for s in ids]


class Frame:
    """Paths of one frame in a KITTI split folder (image_2, image_3, calib, label_2, velodyne)."""

    def __init__(self, root, fid):
        self.id = fid
        self.left = os.path.join(root, "image_2", fid + ".png")
        self.right = os.path.join(root, "image_3", fid + ".png")
        self.calib = os.path.join(root, "calib", fid + ".txt")
        self.label = os.path.join(root, "label_2", fid + ".txt")
        self.velodyne = os.path.join(root, "velodyne", fid + ".bin")
