#!/usr/bin/python3
"""Refine proposals with the PyTorch reference (tools/snvc_ref + tools/snvc_ref_geometry): the independent check of
`snvc refine`.

usage: /usr/bin/python3 tools/refine_reference.py --data DIR/training --proposals DIR --out DIR --weights FILE
       [--split FILE] [--parts all|center] [--batch N]

Per Car/Van proposal: crops and grid as at inference, the reference network in eval mode (BN with running
statistics), the filter, decoding and registration of docs/spec/va_model.md §4. Writes one <id>.txt per frame: the
proposal lines with x, z, rotation_y refined and alpha recomputed (docs/spec/va_model.md §4.6 format, 6 decimals);
lines of other types, and proposals whose crop cuboid is behind a camera, are copied unchanged. Compare with
`snvc refine` by tools/va_report.py --compare.
"""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402
import torch  # noqa: E402

import snvc_ref_geometry as geo  # noqa: E402
from snvc_ref import safetensors_io as st  # noqa: E402
from snvc_ref.safetensors_io import atomic_write_bytes  # noqa: E402
from snvc_train.kitti import DataError, Frame, read_calib, read_labels, read_rgb, read_split  # noqa: E402
from snvc_train.sample import network_inputs, visible  # noqa: E402


def fmt(v):
    return f"{v:.6f}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--proposals", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--weights", required=True)
    ap.add_argument("--split", help="frame ids (default: every <id>.txt in --proposals)")
    ap.add_argument("--parts", choices=("all", "center"), default="all")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    try:
        cfg, model = st.load_weights(a.weights)
        cdict = cfg.to_dict()
        ids = read_split(a.split) if a.split else sorted(f[:-4] for f in os.listdir(a.proposals) if f.endswith(".txt"))
        os.makedirs(a.out, exist_ok=True)
        t0, n_ref = time.time(), 0
        for fid in ids:
            ppath = os.path.join(a.proposals, fid + ".txt")
            with open(ppath) as f:
                raw = [ln for ln in f.read().splitlines() if ln.strip()]
            labs = read_labels(ppath)
            fr = Frame(a.data, fid)
            calib = read_calib(fr.calib)
            left, right = (read_rgb(fr.left), read_rgb(fr.right)) if labs else (None, None)
            todo = [i for i, lab in enumerate(labs) if lab["type"] in ("Car", "Van") and visible(lab, cdict, calib)]
            out_lines = list(raw)
            for s in range(0, len(todo), a.batch):
                chunk = todo[s:s + a.batch]
                ins = [network_inputs(labs[i], cdict, left, right, calib) for i in chunk]
                with torch.inference_mode():
                    out = model(*[torch.from_numpy(np.stack([x[k] for x in ins])) for k in range(4)])
                for b, i in enumerate(chunk):
                    r = geo.refine(labs[i], cdict, out["ncf"][b].numpy(), out["coordinates"][b].numpy(), a.parts)
                    p = raw[i].split()
                    p[3], p[11], p[13], p[14] = fmt(r["alpha"]), fmt(r["x"]), fmt(r["z"]), fmt(r["ry"])
                    out_lines[i] = " ".join(p)
                    n_ref += 1
            atomic_write_bytes(os.path.join(a.out, fid + ".txt"),
                               ["\n".join(out_lines).encode() + (b"\n" if out_lines else b"")])
        dt = time.time() - t0
        print(f"refine_reference: {len(ids)} frames, {n_ref} proposals through the network, "
              f"{1e3 * dt / max(n_ref, 1):.1f} ms per proposal ({dt:.1f} s) -> {a.out}")
    except (DataError, st.SafetensorsError, OSError, ValueError) as e:
        print(f"refine_reference: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
