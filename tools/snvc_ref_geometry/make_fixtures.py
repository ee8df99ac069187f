#!/usr/bin/python3
"""Writes the geometry / post-processing fixtures of tests/geometry/fixtures (deterministic, seed fixed).

  geometry.json     random proposals x two configs: projected crop cuboid, depths, crop affine (the repo's
                    getAffineTransform construction, exact; the closed form for information), grid_sample
                    coordinates per view
  crop.json + crop_source.png   a generated image, projected points, the affines the repo builds from them, the
                    warpAffine crops (uint8) and normalised crops
  postprocess.json  random proposals, random part maps and coordinates: the repo's refined x, z, ry, alpha (all
                    parts, SVD path) and the centre-only ablation; some maps break the filter

usage: /usr/bin/python3 tools/snvc_ref_geometry/make_fixtures.py [--out DIR]
"""
import argparse
import json
import math
import os
import sys

import cv2
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import snvc_ref_geometry as g  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# KITTI-like colour-camera projections (made up, realistic magnitudes: fx 720, baseline 0.54 m).
P2 = [[720.0, 0.0, 610.0, 44.0], [0.0, 720.0, 175.0, 0.2], [0.0, 0.0, 1.0, 0.003]]
P3 = [[720.0, 0.0, 610.0, -345.0], [0.0, 720.0, 175.0, 2.0], [0.0, 0.0, 1.0, 0.004]]

CONFIGS = {
    "small128": dict(crop=128, grid=[3, 5, 7], x_range=[-1.905, 1.905], y_range=[-1.55, 1.55],
                     z_range=[-2.865, 2.865], grid_range=[3.1, 3.81, 5.73]),
    "odd512": dict(crop=512, grid=[4, 6, 9], x_range=[-2.0, 1.8], y_range=[-1.4, 1.6], z_range=[-3.0, 2.7],
                   grid_range=[3.3, 4.0, 6.1]),
}


def random_box(rng):
    return dict(h=float(rng.uniform(1.3, 1.9)), w=float(rng.uniform(1.4, 1.95)), l=float(rng.uniform(3.2, 4.9)),
                x=float(rng.uniform(-15, 15)), y=float(rng.uniform(1.0, 2.4)), z=float(rng.uniform(6, 60)),
                ry=float(rng.uniform(-math.pi, math.pi)))


def r(a, nd=9):
    return np.round(np.asarray(a, np.float64), nd).tolist()


def exact(a):
    """Every float64 as JSON's shortest round-trip form: the C++ side reads the same bits."""
    return np.asarray(a, np.float64).tolist()


def geometry_cases(rng):
    cases = []
    for name, cfg in CONFIGS.items():
        for _ in range(6):
            box = random_box(rng)
            case = dict(config=name, box=box, views=[])
            for P in (P2, P3):
                v = g.view_geometry(box, cfg, P)
                grid = g.grid_coordinates(box, cfg, np.asarray(P), v["affine"])
                case["views"].append(dict(uv=r(v["uv"]), depth=r(v["depth"]), affine=exact(v["affine"]),
                                          affine_closed_form=r(v["affine_closed_form"], 12), grid=r(grid, 8)))
            cases.append(case)
    return dict(P2=P2, P3=P3, configs=CONFIGS, box_points=[dict(box=b, points=r(g.box_points(b)))
                                                            for b in [random_box(rng) for _ in range(3)]],
                cases=cases)


def crop_cases(rng, out_dir):
    h, w = 90, 150
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.stack([(xx * 1.7) % 256, (yy * 2.9) % 256, ((xx + yy) * 1.3 + 40) % 256], axis=2)
    img = (img + rng.integers(0, 40, size=img.shape)).clip(0, 255).astype(np.uint8)  # RGB
    cv2.imwrite(os.path.join(out_dir, "crop_source.png"), img[:, :, ::-1])
    mean, std = [0.485, 0.456, 0.406], [0.229, 0.224, 0.225]
    cases = []
    for S in (32, 48):
        for _ in range(4):
            # 9 "projected points" around a random centre (scale 0.3-1.6 crop px per image px once enlarged)
            cu, cv = float(rng.uniform(-10, w + 10)), float(rng.uniform(-10, h + 10))
            half = S / 1.1 / float(rng.uniform(0.3, 1.6)) / 2
            uv = np.stack([cu + rng.uniform(-half, half, 9), cv + rng.uniform(-half, half, 9) * 0.7], 1)
            centre, size = g.kpts2cs(uv, aspect_ratio=1.0)
            M = g.affine_official(centre, size, S, S)
            crop = g.crop_image(img, M, S)
            cases.append(dict(size=S, uv=exact(uv), affine=exact(M), crop=crop.reshape(-1).tolist(),
                              normalised=r(g.normalise(crop, mean, std).reshape(-1), 7)))
    return dict(image="crop_source.png", img_mean=mean, img_std=std, cases=cases)


def postprocess_cases(rng):
    cfg = dict(crop=128, grid=[4, 8, 12], x_range=[-1.905, 1.905], y_range=[-1.55, 1.55], z_range=[-2.865, 2.865],
               grid_range=[3.1, 3.81, 5.73])
    nl, nw = cfg["grid"][2], cfg["grid"][1]
    cases = []
    for n in range(16):
        box = random_box(rng)
        ncf = rng.uniform(-0.95, 1.95, size=(9, nl, nw)).astype(np.float32)
        if n % 5 == 4:  # break the filter (one value just outside)
            ncf[n % 9, 3, 2] = np.float32(2.05 if n % 2 else -1.02)
        # Coordinates near the proposal's own parts (a plausible refinement) plus noise; a few far ones.
        coords = rng.uniform(0.02, 0.98, size=(9, 2))
        if n % 3 == 0:
            src_loc = np.array([[0, 0]] + [[sx * box["w"] / 2, sz * box["l"] / 2] for sz, sx in
                                           [(1, -1), (1, -1), (1, 1), (1, 1), (-1, -1), (-1, -1), (-1, 1), (-1, 1)]])
            qx = (src_loc[:, 0] - cfg["x_range"][0]) / (cfg["x_range"][1] - cfg["x_range"][0])
            qz = (src_loc[:, 1] - cfg["z_range"][0]) / (cfg["z_range"][1] - cfg["z_range"][0])
            coords = np.clip(np.stack([qx, qz], 1) + rng.normal(0, 0.03, size=(9, 2)), 0.01, 0.99)
        if n == 7:  # negative confidences for some parts
            ncf[[1, 4, 6]] = rng.uniform(-0.95, -0.1, size=(3, nl, nw)).astype(np.float32)
        coords = coords.astype(np.float32)
        full = g.refine(box, cfg, ncf, coords, "all")
        centre = g.refine(box, cfg, ncf, coords, "center")
        cases.append(dict(box=box, ncf=ncf.reshape(-1).tolist(), coords=coords.reshape(-1).tolist(),
                          all=full, center=centre))
    return dict(config=cfg, cases=cases)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(REPO, "tests", "geometry", "fixtures"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rng = np.random.default_rng(20261213)
    for name, data in (("geometry.json", geometry_cases(rng)), ("crop.json", crop_cases(rng, args.out)),
                       ("postprocess.json", postprocess_cases(rng))):
        path = os.path.join(args.out, name)
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            json.dump(data, f, separators=(",", ":"))
            f.write("\n")
        os.replace(tmp, path)
        print(f"wrote {path} ({os.path.getsize(path)} bytes)")


if __name__ == "__main__":
    main()
