"""M's input preprocessing (the same arithmetic as the engine's detect::prepare_frame): the image resized by
image_scale with a bilinear map whose source pixel is destination / image_scale (float64, border clamped), so the
network camera is exactly diag(s, s, 1) P2 with row 1 shifted by the crop; the bottom crop_rows kept; ImageNet
normalisation; zero padding right/bottom to input_hw."""
import numpy as np


def resize_bilinear(img, s):
    """img [H0, W0, C] float64 -> [round(s H0), round(s W0), C]; source coordinate = destination / s."""
    h0, w0 = img.shape[:2]
    hs, ws = int(round(h0 * s)), int(round(w0 * s))
    y = np.minimum(np.arange(hs) / s, h0 - 1)
    x = np.minimum(np.arange(ws) / s, w0 - 1)
    y0 = np.floor(y).astype(int)
    x0 = np.floor(x).astype(int)
    y1 = np.minimum(y0 + 1, h0 - 1)
    x1 = np.minimum(x0 + 1, w0 - 1)
    wy = (y - y0)[:, None, None]
    wx = (x - x0)[None, :, None]
    top = img[y0][:, x0] * (1 - wx) + img[y0][:, x1] * wx
    bot = img[y1][:, x0] * (1 - wx) + img[y1][:, x1] * wx
    return top * (1 - wy) + bot * wy


def preprocess_bgr(cfg, bgr):
    """8-bit BGR image -> (normalised padded [3, H, W] float32, (H0, W0), crop_y0)."""
    rgb = bgr[:, :, ::-1].astype(np.float64) / 255.0
    h0, w0 = rgb.shape[:2]
    img = resize_bilinear(rgb, cfg.image_scale) if cfg.image_scale != 1.0 else rgb
    y0 = cfg.crop_offset(h0)
    img = img[y0:]
    img = (img - np.array(cfg.img_mean)) / np.array(cfg.img_std)
    h, w = cfg.input_hw
    out = np.zeros((h, w, 3), dtype=np.float64)
    hh, ww = min(h, img.shape[0]), min(w, img.shape[1])
    out[:hh, :ww] = img[:hh, :ww]
    return out.transpose(2, 0, 1).astype(np.float32), (h0, w0), y0


def network_camera(cfg, P2, P3, crop_y0):
    """(P2 of the network input [3, 4] float64, f_u * |baseline| of it)."""
    s = cfg.image_scale
    A = np.array([[s, 0, 0], [0, s, -crop_y0], [0, 0, 1]], dtype=np.float64)
    P2n = A @ np.asarray(P2, dtype=np.float64)
    fub = float(P2n[0, 0]) * abs(P2[0, 3] - P3[0, 3]) / P2[0, 0]
    return P2n, fub


def depth_target(cfg, depth, crop_y0):
    """Original-resolution depth [H0, W0] (metres, <= 0 unknown) -> the network input's [H, W] by nearest source
    pixel (round(x / s), round((y + crop_y0) / s)); -1 where unknown, outside (grid_z[0], grid_z[1]] or padded."""
    h, w = cfg.input_hw
    h0, w0 = depth.shape
    s = cfg.image_scale
    out = np.full((h, w), -1.0, dtype=np.float32)
    ys = np.rint((np.arange(h) + crop_y0) / s).astype(int)
    xs = np.rint(np.arange(w) / s).astype(int)
    hs = int(round(h0 * s)) - crop_y0
    ws = int(round(w0 * s))
    rows = np.arange(h) < hs
    cols = np.arange(w) < ws
    ys, xs = np.minimum(ys, h0 - 1), np.minimum(xs, w0 - 1)
    d = depth[ys[:, None], xs[None, :]]
    ok = rows[:, None] & cols[None, :] & (d > cfg.grid_z[0]) & (d <= cfg.grid_z[1])
    out[ok] = d[ok]
    return out
