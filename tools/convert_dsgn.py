#!/usr/bin/python3
"""Convert a DSGN-format checkpoint of the main-scale network M to an snvc-m weight file (safetensors).

Input: a torch-saved .pth/.tar holding a dict with "state_dict" (the official training scripts) or a bare state
dict; a leading "module." ((Distributed)DataParallel) is stripped from every key; "num_batches_tracked" entries are
dropped. Every expected key (MainNet's state dict for the chosen config, docs/spec/main_scale.md §16) must be present
with the exact shape, and no other key may be; the first offending key is named (with both shapes for a mismatch).
Output: float32 tensors in the model's order, config JSON in __metadata__["snvc_config"], written atomically.

usage: /usr/bin/python3 tools/convert_dsgn.py IN.pth OUT.safetensors [--preset D|S|tiny | --config CFG.json]
exit status: 0 ok, 1 bad input file / mismatch, 2 usage.
"""
import argparse
import os
import sys
from collections import OrderedDict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_ref.main_config import MainConfig, MainConfigError, main_preset, PRESETS  # noqa: E402
from snvc_ref import safetensors_io as st  # noqa: E402


class ConvertError(Exception):
    pass


def read_checkpoint(path):
    import torch
    try:
        try:
            obj = torch.load(path, map_location="cpu", weights_only=True)
        except TypeError:  # torch without weights_only
            obj = torch.load(path, map_location="cpu")
        except Exception:
            obj = torch.load(path, map_location="cpu")
    except Exception as e:  # noqa: BLE001 - any unreadable file
        raise ConvertError(f"{path}: cannot read checkpoint: {e}") from None
    if isinstance(obj, dict) and "state_dict" in obj:
        obj = obj["state_dict"]
    if not isinstance(obj, dict):
        raise ConvertError(f"{path}: not a state dict (got {type(obj).__name__})")
    out = OrderedDict()
    for k, v in obj.items():
        if not isinstance(k, str):
            raise ConvertError(f"{path}: non-string key {k!r}")
        name = k[len("module."):] if k.startswith("module.") else k
        if name.endswith("num_batches_tracked"):
            continue
        if not hasattr(v, "shape") or not hasattr(v, "detach"):
            raise ConvertError(f"{path}: entry {k} is not a tensor")
        if name in out:
            raise ConvertError(f"{path}: key {name} occurs twice (with and without 'module.')")
        out[name] = v
    return out


def convert(sd, cfg, where="checkpoint"):
    """state dict (prefix-stripped) -> OrderedDict of float32 numpy arrays in the model's order."""
    import numpy as np
    import torch
    from snvc_ref.main_model import expected_weight_shapes
    exp = expected_weight_shapes(cfg)
    for k, shape in exp.items():
        if k not in sd:
            raise ConvertError(f"{where}: missing key {k} (expected shape {list(shape)})")
        got = tuple(sd[k].shape)
        if got != shape:
            raise ConvertError(f"{where}: key {k} has shape {list(got)}, expected {list(shape)}")
    for k in sd:
        if k not in exp:
            raise ConvertError(f"{where}: unexpected key {k} (shape {list(sd[k].shape)})")
    out = OrderedDict()
    for k in exp:
        t = sd[k].detach().to("cpu")
        if not (t.is_floating_point()):
            raise ConvertError(f"{where}: key {k} has dtype {t.dtype}, expected a floating-point tensor")
        a = t.to(torch.float32).contiguous().numpy()
        if not np.isfinite(a).all():
            raise ConvertError(f"{where}: key {k} has NaN or Inf values")
        out[k] = a
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("input")
    ap.add_argument("output")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--preset", choices=PRESETS, default=None, help="config preset (default D)")
    g.add_argument("--config", help="config JSON file (the snvc-m schema)")
    a = ap.parse_args(argv)
    try:
        if a.config:
            try:
                with open(a.config) as f:
                    cfg = MainConfig.from_json(f.read(), a.config)
            except OSError as e:
                print(f"convert_dsgn: cannot read config: {e}", file=sys.stderr)
                return 2
        else:
            cfg = main_preset(a.preset or "D")
    except MainConfigError as e:
        print(f"convert_dsgn: {e}", file=sys.stderr)
        return 2
    try:
        tensors = convert(read_checkpoint(a.input), cfg, a.input)
        st.save(a.output, tensors, {st.CONFIG_KEY: cfg.to_json(), "snvc_format": "weights",
                                    "snvc_source": os.path.basename(a.input)})
    except ConvertError as e:
        print(f"convert_dsgn: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"convert_dsgn: cannot write {a.output}: {e}", file=sys.stderr)
        return 1
    print(f"convert_dsgn: wrote {a.output} ({len(tensors)} tensors, preset {cfg.preset})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
