#!/usr/bin/python3
"""Write the manifest of a shipped weight file: what it is, how it was trained, and how it validates.

usage: /usr/bin/python3 tools/write_manifest.py [--kind va|m|vs] --weights weights/X.safetensors --data DATA
       --report OUT_OF_VALIDATE --phase "COMMAND" [--phase "COMMAND" ...] --out weights/X.json

Reads the config and the training metadata (iterations, batch, seed, wall time, tool and torch versions) from the
weight file, the data set's generator command from DATA/synth_info.txt, and the validation figures from the
folder tools/validate_va.sh wrote (ap.json, depth_bins.json, depth_bins_x2.json, report.md's agreement line), or
with --kind m (the main-scale network M) or vs (V-S, on M's volume) the folder tools/validate_m.sh wrote
(eval/<run>.json, <run>.log).
"""
import argparse
import hashlib
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_ref import safetensors_io as st  # noqa: E402
from snvc_ref.main_model import read_main_config  # noqa: E402
from va_report import ap_rows  # noqa: E402

M_RUNS = ("m", "m_va_all", "m_va_top5", "m_va_beyond20", "m_va_time3s", "m_vs_all", "m_vs_top5", "m_vs_beyond20",
          "m_vs_time3s")  # validate_m.sh


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kind", choices=("va", "m", "vs"), default="va",
                    help="V-A (default), the main-scale network M, or V-S")
    ap.add_argument("--weights", required=True)
    ap.add_argument("--data", required=True, help="the training data set root (with synth_info.txt)")
    ap.add_argument("--report", required=True, help="the output folder of tools/validate_va.sh")
    ap.add_argument("--phase", action="append", default=[], help="a training command, in order (repeatable)")
    ap.add_argument("--phase-wall", action="append", default=[], help="wall minutes of each phase, in order")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    tensors, meta = st.load(a.weights, check_finite=True)
    cfg = read_main_config(meta, a.weights) if a.kind == "m" else st.read_config(meta, a.weights)
    with open(a.weights, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    with open(os.path.join(a.data, "synth_info.txt")) as f:
        synth = dict(line.split(": ", 1) for line in f.read().splitlines() if ": " in line)

    def count(split):
        with open(os.path.join(a.data, "ImageSets", split + ".txt")) as f:
            return len(f.read().split())

    def load(name):
        with open(os.path.join(a.report, name)) as f:
            return json.load(f)

    if a.kind in ("m", "vs"):
        runs = [r for r in M_RUNS if os.path.exists(os.path.join(a.report, "eval", r + ".json"))]
        summaries = {}
        for r in runs:
            with open(os.path.join(a.report, r + ".log")) as f:
                summaries[r] = f.read().strip().splitlines()[-1]
        cmd = (f"bash tools/validate_m.sh DATA {a.weights} OUT" if a.kind == "m" else
               f"bash tools/validate_m.sh DATA M_WEIGHTS OUT weights/snvc-va-tiny-synthetic.safetensors {a.weights}")
        validation = dict(command=cmd,
                          ap=ap_rows([(r, os.path.join(a.report, "eval", r + ".json")) for r in runs]),
                          summaries=summaries)
    else:
        with open(os.path.join(a.report, "report.md")) as f:
            agreement = [ln for ln in f.read().splitlines() if "max |dx|" in ln]
        validation = dict(command=f"bash tools/validate_va.sh DATA {a.weights} OUT --ablations reference",
                          ap=load("ap.json"), depth_bins=load("depth_bins.json"),
                          depth_bins_noise_x2=load("depth_bins_x2.json"),
                          engine_vs_reference=agreement[0] if agreement else None)
    manifest = dict(
        file=os.path.basename(a.weights), sha256=digest, bytes=os.path.getsize(a.weights),
        parameters=int(sum(v.size for v in tensors.values())),
        domain="synthetic scenes from snvc-synth only; real KITTI images need weights trained on KITTI",
        config=cfg.to_dict(),
        training=dict(json.loads(meta.get("snvc_training", "{}")),
                      phases=[dict(command=c, wall_minutes=float(a.phase_wall[i]) if i < len(a.phase_wall) else None)
                              for i, c in enumerate(a.phase)]),
        data=dict(generator_command=synth.get("command"), seed=synth.get("seed"), frames=synth.get("frames"),
                  train_frames=count("train"), val_frames=count("val")),
        validation=validation)
    st.atomic_write_bytes(a.out, [json.dumps(manifest, indent=1).encode() + b"\n"])
    print(f"write_manifest: {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
