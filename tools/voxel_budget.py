#!/usr/bin/python3
"""Voxel counts of the multi-resolution design (the paper's "comparison of space requirement"), from the real configs:
a uniform grid over M's range at voxel size D, against M's grid plus N Vernier grids (one per refined object).

usage: /usr/bin/python3 tools/voxel_budget.py [--main S] [--vernier paper] [--out voxels.png] [--json voxels.json]

--main: a main-scale preset (tools/snvc_ref/main_config.py: S = SNVC's 60 m x 60 m x 4 m at 0.2 m, D, tiny);
--vernier: a V-A preset (tools/snvc_ref/config.py: paper = 32 x 128 x 192 over 3.1 x 3.81 x 5.73 m, tiny).
Prints a table; writes a log-log PNG (a uniform grid of cubic voxels vs D as a curve, M + N V as horizontal lines, and a uniform grid
at V's own spacing (3 x 10 x 3 cm for paper) marked) and the numbers as JSON.
"""
import argparse
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from snvc_ref.config import preset as va_preset  # noqa: E402
from snvc_ref.main_config import main_preset  # noqa: E402

INSTANCES = (1, 10, 30)


def budget(main_name, va_name):
    m, v = main_preset(main_name), va_preset(va_name)
    Z, Y, X = m.grid_size()
    size = (m.grid_x[1] - m.grid_x[0], m.grid_y[1] - m.grid_y[0], m.grid_z[1] - m.grid_z[0])
    nh, nw, nl = v.grid
    v_spacing = ((v.x_range[1] - v.x_range[0]) / (nw - 1), (v.y_range[1] - v.y_range[0]) / (nh - 1),
                 (v.z_range[1] - v.z_range[0]) / (nl - 1))
    uniform = lambda d: size[0] * size[1] * size[2] / d ** 3  # noqa: E731
    return dict(main=main_name, vernier=va_name, main_range_m=size, main_voxel_m=list(m.voxel), main_voxels=Z * Y * X,
                vernier_spacing_m=v_spacing, vernier_voxels=nh * nw * nl,
                uniform_at_main_voxel=uniform(m.voxel[0]),
                uniform_at_vernier_spacing=size[0] / v_spacing[0] * size[1] / v_spacing[1] * size[2] / v_spacing[2],
                multi_resolution={str(n): Z * Y * X + n * nh * nw * nl for n in INSTANCES},
                curve=[(d, uniform(d)) for d in np.geomspace(0.02, 0.5, 60)])


def plot(b, path):
    W, H, L, T, R, B = 760, 480, 90, 40, 30, 60
    img = np.full((H, W, 3), 255, np.uint8)
    xs = [d for d, _ in b["curve"]]
    ys = [n for _, n in b["curve"]] + list(b["multi_resolution"].values())
    x0, x1 = math.log10(min(xs)), math.log10(max(xs))
    y0, y1 = math.floor(math.log10(min(ys))) - 0.2, math.ceil(math.log10(max(ys)))

    def px(d, n):
        return (int(L + (math.log10(d) - x0) / (x1 - x0) * (W - L - R)),
                int(H - B - (math.log10(n) - y0) / (y1 - y0) * (H - T - B)))

    for e in range(int(math.ceil(y0)), int(y1) + 1):
        p = px(min(xs), 10 ** e)
        cv2.line(img, (L, p[1]), (W - R, p[1]), (225, 225, 225), 1)
        cv2.putText(img, f"1e{e}", (10, p[1] + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    for d in (0.02, 0.05, 0.1, 0.2, 0.5):
        p = px(d, 10 ** y0)
        cv2.line(img, (p[0], T), (p[0], H - B), (225, 225, 225), 1)
        cv2.putText(img, f"{d:g} m", (p[0] - 14, H - B + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    pts = np.array([px(d, n) for d, n in b["curve"]], np.int32)
    cv2.polylines(img, [pts], False, (200, 60, 30), 2, cv2.LINE_AA)
    colours = [(40, 160, 40), (30, 120, 220), (120, 40, 160)]
    for (n, v), c in zip(b["multi_resolution"].items(), colours):
        y = px(min(xs), v)[1]
        cv2.line(img, (L, y), (W - R, y), c, 1, cv2.LINE_AA)
        cv2.putText(img, f"M + {n} V: {v:,.0f}", (W - R - 190, y - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.42, c, 1,
                    cv2.LINE_AA)
    d = min(b["vernier_spacing_m"])
    p = px(d, b["uniform_at_vernier_spacing"])
    cv2.circle(img, p, 5, (200, 60, 30), -1)
    sp = " x ".join(f"{v * 100:.0f}" for v in b["vernier_spacing_m"])
    cv2.putText(img, f"uniform at V's {sp} cm: {b['uniform_at_vernier_spacing']:.2e}", (p[0] + 8, p[1] + 4),
                cv2.FONT_HERSHEY_SIMPLEX, 0.42, (200, 60, 30), 1, cv2.LINE_AA)
    r = b["main_range_m"]
    cv2.putText(img, f"voxels over M's range {r[0]:g} x {r[1]:g} x {r[2]:g} m ({b['main']}), V = {b['vernier']} "
                "grid", (L, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, "uniform grid voxel size", (W // 2 - 80, H - 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1,
                cv2.LINE_AA)
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise OSError(f"cannot encode {path}")
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(buf.tobytes())
    os.replace(tmp, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--main", default="S")
    ap.add_argument("--vernier", default="paper")
    ap.add_argument("--out", help="PNG to write")
    ap.add_argument("--json", help="JSON to write")
    a = ap.parse_args(argv)
    try:
        b = budget(a.main, a.vernier)
    except (KeyError, ValueError) as e:
        ap.error(str(e))
    print(f"M ({a.main}): {b['main_voxels']:,} voxels of {b['main_voxel_m'][0]:g} m over "
          f"{' x '.join(f'{v:g}' for v in b['main_range_m'])} m")
    print(f"V ({a.vernier}): {b['vernier_voxels']:,} voxels per object, spacing "
          f"{' x '.join(f'{v * 100:.1f}' for v in b['vernier_spacing_m'])} cm (x, y, z)")
    print(f"uniform grid over M's range at {b['main_voxel_m'][0]:g} m: {b['uniform_at_main_voxel']:,.0f}; at V's "
          f"spacing: {b['uniform_at_vernier_spacing']:,.0f}")
    for n, v in b["multi_resolution"].items():
        print(f"M + {n} V: {v:,} ({b['uniform_at_vernier_spacing'] / v:,.0f}x fewer than uniform at V's spacing)")
    if a.out:
        plot(b, a.out)
        print("wrote", a.out)
    if a.json:
        with open(a.json + ".tmp", "w") as f:
            json.dump({k: v for k, v in b.items() if k != "curve"}, f, indent=1)
        os.replace(a.json + ".tmp", a.json)
        print("wrote", a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
