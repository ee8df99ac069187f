#!/usr/bin/python3
"""Convert the official SNVC V-A release (epoch_80.tar + save_config.py) into an snvc weight file.

usage: /usr/bin/python3 tools/convert_official.py --checkpoint epoch_80.tar --config save_config.py --out V.safetensors

Does not need the official repository: save_config.py is executed with stub modules (an EasyDict stand-in), the
checkpoint is read with torch.load (weights-only first, then a permissive unpickler). BN vs GN is detected from
conv1.0.1.running_mean (docs/spec/va_model.md §7); the optional heads part_reg_head / bbox_head are rejected. Every
tensor name and shape is checked against the reference model at the derived config; the output is written atomically
(temp file + rename), with official names, raw shapes, BN as weight/bias/running_mean/running_var, config in
__metadata__["snvc_config"]. Exit status 0 on success, 1 on any conversion error, 2 on bad usage.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_ref import official  # noqa: E402
from snvc_ref import safetensors_io as st  # noqa: E402


def convert(checkpoint, config, out, log=print):
    cfg_off = official.read_save_config(config)
    sd = official.load_checkpoint_state_dict(checkpoint)
    cfg, warnings = official.config_from_official(cfg_off, sd, config)
    for w in warnings:
        log(f"convert_official: warning: {w}")
    tensors = official.check_against_reference(cfg, sd)
    meta = {st.CONFIG_KEY: cfg.to_json(), "snvc_format": "weights",
            "snvc_source": f"converted from {os.path.basename(checkpoint)} + {os.path.basename(config)}"}
    st.save(out, tensors, meta)
    log(f"convert_official: wrote {out}: {len(tensors)} tensors, norm {cfg.norm}, crop {cfg.crop}, grid {cfg.grid}, "
        f"HRNet-W{cfg.hrnet_width}, dim {cfg.dim}")
    return cfg


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True, help="official checkpoint (epoch_80.tar), key 'state_dict'")
    ap.add_argument("--config", required=True, help="the save_config.py shipped with the checkpoint")
    ap.add_argument("--out", required=True, help="output .safetensors")
    a = ap.parse_args(argv)
    out_dir = os.path.dirname(os.path.abspath(a.out))
    if not os.path.isdir(out_dir):
        print(f"convert_official: error: output directory {out_dir} does not exist", file=sys.stderr)
        return 1
    try:
        convert(a.checkpoint, a.config, a.out)
    except (official.ConvertError, st.SafetensorsError, OSError) as e:
        print(f"convert_official: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
