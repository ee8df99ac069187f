#!/usr/bin/python3
"""Write ESA-noised ground-truth proposals as KITTI detection files (the inputs of `snvc refine`).

usage: /usr/bin/python3 tools/make_proposals.py --data DIR/training --split DIR/ImageSets/val.txt --out PROPOSALS
       [--seed S] [--scale F] [--noise-x 0.3 ...]

For every ground-truth line of type Car (in file order) one proposal: the box perturbed by independent Gaussian
noise exactly as training draws it (tools/snvc_train/sample.py: sigma x = z = 0.3 m, y = 0, h = w = l = 0.05 m,
rotation_y 5 degrees; --scale multiplies every sigma), the ground truth's 2D box, truncation/occlusion -1, alpha
recomputed from the noisy box, and a score drawn uniformly from [0.5, 1) (independent of the error, so the ranking
carries no information). Frame f, line n depends only on (seed, f, n). Every listed frame gets a file (empty when it
has no car); files are written under a temporary name and renamed. Proposals whose crop cuboid would be behind
either camera are redrawn (up to 100 times). Exit status 0 on success, 1 on a data error, 2 on bad usage.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

import snvc_ref_geometry as geo  # noqa: E402
from snvc_ref.config import preset  # noqa: E402
from snvc_ref.safetensors_io import atomic_write_bytes  # noqa: E402
from snvc_train.kitti import DataError, Frame, read_calib, read_labels, read_split  # noqa: E402
from snvc_train.sample import DEFAULT_NOISE, perturb, visible  # noqa: E402


def proposal_line(box, bbox, score):
    alpha = geo.alpha_of(box["x"], box["z"], box["ry"])
    return (f"Car -1.00 -1 {alpha:.6f} {bbox[0]:.2f} {bbox[1]:.2f} {bbox[2]:.2f} {bbox[3]:.2f} "
            f"{box['h']:.6f} {box['w']:.6f} {box['l']:.6f} {box['x']:.6f} {box['y']:.6f} {box['z']:.6f} "
            f"{box['ry']:.6f} {score:.6f}")


def make(root, ids, out, noise, seed, cfg):
    os.makedirs(out, exist_ok=True)
    n = 0
    for fid in ids:
        fr = Frame(root, fid)
        calib = read_calib(fr.calib)
        lines = []
        for lab in read_labels(fr.label):
            if lab["type"] != "Car":
                continue
            rng = np.random.default_rng([seed, int(fid), lab["line"]])
            for _ in range(100):
                box = perturb(lab, noise, rng)
                if visible(box, cfg, calib):
                    break
            else:
                raise DataError(f"{fr.label}:{lab['line']}: no visible perturbation in 100 draws")
            lines.append(proposal_line(box, lab["bbox"], rng.uniform(0.5, 1.0)))
        atomic_write_bytes(os.path.join(out, fid + ".txt"), ["\n".join(lines).encode() + (b"\n" if lines else b"")])
        n += len(lines)
    return n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="KITTI split folder with label_2/ and calib/")
    ap.add_argument("--split", required=True, help="frame ids, one per line (e.g. ImageSets/val.txt)")
    ap.add_argument("--out", required=True, help="output folder (created)")
    ap.add_argument("--seed", type=int, default=2027, help="random seed (default 2027)")
    ap.add_argument("--scale", type=float, default=1.0, help="multiply every noise sigma (default 1)")
    for k in ("x", "y", "z", "h", "w", "l"):
        ap.add_argument(f"--noise-{k}", type=float, default=DEFAULT_NOISE[k], help=f"sigma of {k}, metres")
    ap.add_argument("--noise-ry", type=float, default=DEFAULT_NOISE["ry_deg"], help="sigma of rotation_y, degrees")
    a = ap.parse_args(argv)
    noise = {k: getattr(a, f"noise_{k}") * a.scale for k in ("x", "y", "z", "h", "w", "l")}
    noise["ry_deg"] = a.noise_ry * a.scale
    if a.scale < 0 or any(v < 0 for v in noise.values()):
        ap.error("noise sigmas and --scale must be >= 0")
    try:
        n = make(a.data, read_split(a.split), a.out, noise, a.seed, preset("tiny").to_dict())
    except (DataError, OSError) as e:
        print(f"make_proposals: error: {e}", file=sys.stderr)
        return 1
    print(f"make_proposals: {n} proposals -> {a.out} (seed {a.seed}, sigma x {noise['x']} z {noise['z']} m, "
          f"ry {noise['ry_deg']} deg, h/w/l {noise['h']}/{noise['w']}/{noise['l']} m)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
