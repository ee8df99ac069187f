"""V-S's input voxel: M's geometric volume GV sampled at V's grid points (docs/spec/main_scale.md §14).

GV is [C, Z, Y, X] with voxel centres X = x_min + vx (ix + 0.5), Y = y_max - vy (iy + 0.5), Z = z_max - vz (iz + 0.5)
(rect camera coordinates, metres; Y index 0 is the lowest layer, Z index 0 the farthest). A V grid point P = (X, Y, Z)
is read by trilinear interpolation with zero padding outside M's range, i.e. grid_sample (align_corners=False) at
  n_x = 2 (X - x_min) / (x_max - x_min) - 1,  n_y = 2 (y_max - Y) / (y_max - y_min) - 1,
  n_z = 2 (z_max - Z) / (z_max - z_min) - 1.
The result is laid out as V's voxel [C, N_h, N_w, N_l], point order (i N_w + j) N_l + k (docs/spec/va_model.md §2.2).
"""
import numpy as np
import torch
import torch.nn.functional as F

import snvc_ref_geometry as geo


def gv_grid(m_cfg, points):
    """points [P, 3] rect metres -> [P, 3] grid_sample coordinates (n_x, n_y, n_z) into GV, float64."""
    (x0, x1), (y0, y1), (z0, z1) = m_cfg.grid_x, m_cfg.grid_y, m_cfg.grid_z
    p = np.asarray(points, dtype=np.float64)
    return np.stack([2 * (p[:, 0] - x0) / (x1 - x0) - 1, 2 * (y1 - p[:, 1]) / (y1 - y0) - 1,
                     2 * (z1 - p[:, 2]) / (z1 - z0) - 1], axis=1)


def proposal_gv_grid(m_cfg, box, cfg):
    """The GV coordinates of every grid point of proposal box (V config cfg as a dict), [P, 3] float32."""
    return gv_grid(m_cfg, geo.grid_points(box, cfg)).astype(np.float32)


def sample_gv(gv, grid, cfg):
    """gv [N, C, Z, Y, X], grid [N, P, 3] -> V's input voxel [N, C, N_h, N_w, N_l]."""
    n, c = gv.shape[:2]
    nh, nw, nl = cfg.grid
    g = torch.as_tensor(grid, dtype=gv.dtype).reshape(n, nh, nw, nl, 3)
    return F.grid_sample(gv, g, mode="bilinear", padding_mode="zeros", align_corners=False)
