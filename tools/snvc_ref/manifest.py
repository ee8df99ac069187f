"""Fixture manifests (tests/*/fixtures/manifest.json): one line per tensor with its shape, SHA-256 and norm
fingerprints, so that generated fixtures can be checked without committing them. Shared by
tools/make_parity_fixtures.py (V-A) and tools/make_main_fixtures.py (M)."""
import json
import os

from . import fixtures as fx
from . import safetensors_io as st


def dump_manifest(m):
    """JSON with one line per tensor (readable diffs, small file)."""
    lines = ["{", f' "format": {json.dumps(m["format"])},', f' "batch": {m["batch"]},', ' "cases": {']
    cases = list(m["cases"].items())
    for ci, (case, e) in enumerate(cases):
        lines.append(f'  {json.dumps(case)}: {{')
        lines.append(f'   "seed": {e["seed"]},')
        lines.append(f'   "config": {json.dumps(e["config"])},')
        for ki, kind in enumerate(("weights", "stages")):
            lines.append(f'   "{kind}": {{')
            items = list(e[kind].items())
            for ti, (k, v) in enumerate(items):
                lines.append(f'    {json.dumps(k)}: {json.dumps(v)}' + ("," if ti + 1 < len(items) else ""))
            lines.append("   }" + ("," if ki == 0 else ""))
        lines.append("  }" + ("," if ci + 1 < len(cases) else ""))
    lines += [" }", "}"]
    return "\n".join(lines) + "\n"


def check_files(out_dir, cases, manifest):
    errors = []
    for case in cases:
        if case not in manifest["cases"]:
            errors.append(f"{case}: not in the manifest")
            continue
        for kind in ("weights", "stages"):
            path = os.path.join(out_dir, f"{case}.{kind}.safetensors")
            tensors, meta = st.load(path)
            want = manifest["cases"][case][kind]
            if meta.get(st.CONFIG_KEY) is None or json.loads(meta[st.CONFIG_KEY]) != manifest["cases"][case]["config"]:
                errors.append(f"{path}: config differs from the manifest")
            if list(tensors) != list(want):
                errors.append(f"{path}: tensor names/order differ from the manifest")
                continue
            for k, a in tensors.items():
                msg = fx.compare_fingerprint(f"{path}:{k}", fx.fingerprint(a), want[k])
                if msg:
                    errors.append(msg)
    return errors
