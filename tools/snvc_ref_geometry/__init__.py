"""Reference implementation (NumPy + OpenCV) of the official SNVC V-A pre- and post-processing.

Written from docs/spec/va_model.md §0, §2, §4 and Appendix A, following the official code path of
`tools/inference_agnostic.py` (Nicholasli1995/SNVC) step by step: the crop affine is built the repo's way
(`kpts2cs` + `get_affine_transform(absolute=True)` through `cv2.getAffineTransform` on float32 points; the closed form
is kept for comparison); the registration is the repo's SVD Kabsch fit with unweighted centroids followed by the registration of
the canonical box to the transformed points (`ry = -theta`). Used by `make_fixtures.py` to write the fixtures the C++
tests in tests/geometry and tests/refine compare against.
"""
import math

import cv2
import numpy as np

# ------------------------------------------------------------------------------------------------------------------
# Geometry (§0, §2.2-§2.5)


def roi_centre(box):
    """box = dict(h, w, l, x, y, z, ry), y the KITTI bottom centre."""
    return np.array([box["x"], box["y"] - box["h"] / 2.0, box["z"]], dtype=np.float64)


def roi_basis(ry):
    """B(ry) = R_y(ry + pi/2) (`_get_basis`)."""
    a = ry + math.pi / 2
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def box_points(box):
    """`construct_box_3d` / `get_cam_cord`: the 9 points (centre + 8 corners, §4.3 order) in camera coordinates."""
    h, w, l = box["h"], box["w"], box["l"]
    x = [0, l / 2, l / 2, l / 2, l / 2, -l / 2, -l / 2, -l / 2, -l / 2]
    y = [-h / 2, -h, 0, -h, 0, -h, 0, -h, 0]
    z = [0, w / 2, w / 2, -w / 2, -w / 2, w / 2, w / 2, -w / 2, -w / 2]
    pts = np.array([x, y, z], dtype=np.float64)
    c, s = math.cos(box["ry"]), math.sin(box["ry"])
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return (R @ pts).T + np.array([box["x"], box["y"], box["z"]])


def crop_cuboid(box, cfg):
    c = roi_centre(box)
    H, W, L = cfg["grid_range"]
    return dict(h=H, w=W, l=L, x=c[0], y=c[1] + H / 2.0, z=c[2], ry=box["ry"])


def grid_points(box, cfg):
    """All grid points [P, 3], flat index (i*N_w + j)*N_l + k (§2.2)."""
    nh, nw, nl = cfg["grid"]
    xs = np.linspace(cfg["x_range"][0], cfg["x_range"][1], nw)
    ys = np.linspace(cfg["y_range"][0], cfg["y_range"][1], nh)
    zs = np.linspace(cfg["z_range"][0], cfg["z_range"][1], nl)
    Y, X, Z = np.meshgrid(ys, xs, zs, indexing="ij")
    loc = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=0)  # local (x, y, z)
    return (roi_basis(box["ry"]) @ loc).T + roi_centre(box)


def project(P, pts):
    """[u', v', w'] = P [X, 1]: returns (uv [n, 2], depth [n])."""
    hom = np.concatenate([pts, np.ones((len(pts), 1))], axis=1) @ np.asarray(P, dtype=np.float64).T
    return hom[:, :2] / hom[:, 2:3], hom[:, 2]


def kpts2cs(uv, aspect_ratio=1.0, enlarge=1.1):
    """Centre and (absolute) size of the crop box of the projected points (`kpts2cs`)."""
    u_min, v_min = uv.min(axis=0)
    u_max, v_max = uv.max(axis=0)
    centre = np.array([(u_min + u_max) / 2.0, (v_min + v_max) / 2.0])
    sw, sh = enlarge * (u_max - u_min), enlarge * (v_max - v_min)
    if sh / sw > aspect_ratio:
        sw = sh / aspect_ratio
    else:
        sh = sw * aspect_ratio
    return centre, np.array([sw, sh])


def _get_3rd_point(a, b):
    d = a - b
    return b + np.array([-d[1], d[0]], dtype=np.float32)


def affine_official(centre, size, out_w, out_h):
    """`get_affine_transform(center, scale, rot=0, output_size, absolute=True)` the repo's way (float32 points)."""
    src_w = size[0]
    src_dir = np.array([0.0, src_w * -0.5])  # rotation 0
    dst_dir = np.array([0.0, out_w * -0.5], np.float32)
    src = np.zeros((3, 2), np.float32)
    dst = np.zeros((3, 2), np.float32)
    src[0, :] = centre
    src[1, :] = centre + src_dir
    dst[0, :] = [out_w * 0.5, out_h * 0.5]
    dst[1, :] = dst[0, :] + dst_dir
    src[2, :] = _get_3rd_point(src[0, :], src[1, :])
    dst[2, :] = _get_3rd_point(dst[0, :], dst[1, :])
    return cv2.getAffineTransform(np.float32(src), np.float32(dst))


def affine_closed_form(centre, size, out_w, out_h):
    """The same transform in closed form (§2.4 step 4): [[a, 0, W/2 - a cu], [0, a, H/2 - a cv]], a = W / sw."""
    a = out_w / size[0]
    return np.array([[a, 0, out_w / 2.0 - a * centre[0]], [0, a, out_h / 2.0 - a * centre[1]]])


def view_geometry(box, cfg, P):
    """Per view: projected crop-cuboid points, depths, the crop affine (built the official way, `affine`: what the
    crops, grids and labels use, in the engine too) and its closed form (`affine_closed_form`, for comparison)."""
    uv, depth = project(P, box_points(crop_cuboid(box, cfg)))
    S = cfg["crop"]
    centre, size = kpts2cs(uv, aspect_ratio=1.0)
    return dict(uv=uv, depth=depth, affine=affine_official(centre, size, S, S),
                affine_closed_form=affine_closed_form(centre, size, S, S))


def crop_pixels(P, M, pts):
    """Camera points [n, 3] -> (crop pixel coordinates [n, 2] = M (u, v, 1), depth [n]) (§2.5 steps 1-2)."""
    uv, depth = project(P, pts)
    return uv @ M[:, :2].T + M[:, 2], depth


def grid_coordinates(box, cfg, P, M):
    """grid_sample coordinates [P, 2] of every grid point: M (u, v, 1) / S * 2 - 1 (§2.5)."""
    xc, _ = crop_pixels(P, M, grid_points(box, cfg))
    S = cfg["crop"]
    return xc / S * 2 - 1


def crop_image(img_rgb, M, size):
    return cv2.warpAffine(img_rgb, M, (size, size), flags=cv2.INTER_LINEAR)


def normalise(crop_rgb, mean, std):
    """ToTensor + Normalize in float32: CHW."""
    x = crop_rgb.astype(np.float32) / np.float32(255.0)
    x = (x - np.asarray(mean, np.float32)) / np.asarray(std, np.float32)
    return np.ascontiguousarray(x.transpose(2, 0, 1))


# ------------------------------------------------------------------------------------------------------------------
# Post-processing (§4)


def compute_rigid_transform(X, Y, W=None):
    """The repo's Kabsch fit: X, Y [2, n]; centroids unweighted, weights only in H; reflection fix."""
    mean_X = X.mean(axis=1, keepdims=True)
    mean_Y = Y.mean(axis=1, keepdims=True)
    Xm, Ym = X - mean_X, Y - mean_Y
    H = Xm @ Ym.T if W is None else Xm @ np.diag(W) @ Ym.T
    U, _, Vt = np.linalg.svd(H)
    R = Vt.T @ U.T
    if np.linalg.det(R) < 0:
        Vt[-1, :] *= -1
        R = Vt.T @ U.T
    t = mean_Y - R @ mean_X
    return R, t


def canonical_bev(w, l):
    x = [0, l / 2, l / 2, l / 2, l / 2, -l / 2, -l / 2, -l / 2, -l / 2]
    z = [0, w / 2, w / 2, -w / 2, -w / 2, w / 2, w / 2, -w / 2, -w / 2]
    return np.array([x, z], dtype=np.float64)


def wrap_pi(a):
    while a > math.pi:
        a -= 2 * math.pi
    while a < -math.pi:
        a += 2 * math.pi
    return a


def alpha_of(x, z, ry):
    return wrap_pi(ry - math.atan2(-z, x) - math.pi / 2)


def refine(box, cfg, ncf, coords, parts="all"):
    """`ncf_to_update_2d` + `register_BEV` for one proposal. ncf [9, N_l, N_w] raw, coords [9, 2] (q_x, q_z).

    Returns dict(kept, x, z, ry, alpha, conf) with x, z, ry rounded to float32 as the repo stores them.
    """
    ncf = np.asarray(ncf, np.float32)
    coords = np.asarray(coords, np.float64)
    kept = bool(np.all(ncf >= -1) and np.all(ncf <= 2))
    conf = ncf.reshape(9, -1).max(axis=1).astype(np.float64)
    x, z, ry = box["x"], box["z"], box["ry"]
    if kept:
        (x0, x1), (z0, z1) = cfg["x_range"], cfg["z_range"]
        xp = x0 + coords[:, 0] * (x1 - x0)
        zp = z0 + coords[:, 1] * (z1 - z0)
        s, c = math.sin(ry), math.cos(ry)
        dst = np.stack([box["x"] + xp * -s + zp * c, box["z"] + xp * -c + zp * -s], axis=0)  # [2, 9]
        if parts == "center":
            x, z = dst[0, 0], dst[1, 0]
        else:
            src = box_points(box)[:, [0, 2]].T  # [2, 9]
            R, t = compute_rigid_transform(src, dst, conf)
            T = R @ src + t
            R2, _ = compute_rigid_transform(canonical_bev(box["w"], box["l"]), T)
            theta = math.atan2(R2[1, 0], R2[0, 0])
            x, z, ry = T[0, 0], T[1, 0], -theta
        x, z, ry = float(np.float32(x)), float(np.float32(z)), float(np.float32(ry))
    return dict(kept=kept, x=x, z=z, ry=ry, alpha=alpha_of(x, z, ry), conf=conf.tolist())
