"""Fixture manifests (tests/*/fixtures/manifest.json): one line per tensor with its shape, SHA-256 and norm
fingerprints, so that generated fixtures can be checked without committing them. Shared by
tools/make_parity_fixtures.py (V-A) and tools/make_main_fixtures.py (M)."""
import argparse
import json
import os
import sys
from collections import OrderedDict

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


def fixture_cli(argv, doc, *, seeds, write_case, case_config, default_out, manifest_path, fmt, batch,
                default_cases=None, extra_args=None, write_kwargs=None):
    """The command line of a fixture script: generate cases (seeds: case -> seed; write_case(case, out_dir, **kw) ->
    (weights path, stages path)), --check them against the manifest, --ensure (regenerate what is missing or
    differs), --write-manifest. default_cases: what --cases defaults to (all of seeds when None); extra_args(parser)
    adds options; write_kwargs(args) -> kw for write_case."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=default_out)
    ap.add_argument("--cases", default=",".join(default_cases if default_cases is not None else seeds))
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--write-manifest", action="store_true", help=f"record {manifest_path} from the generated files")
    g.add_argument("--check", action="store_true", help="verify existing files against the manifest; generate nothing")
    g.add_argument("--ensure", action="store_true",
                   help="generate only the cases whose files are missing or do not match the manifest")
    ap.add_argument("--manifest", default=manifest_path)
    ap.add_argument("--threads", type=int, default=0,
                    help="torch.set_num_threads(N) before generating (default: PyTorch's own choice); the files do "
                         "not depend on it (tools/setup/test.sh --portability checks 1 and 2)")
    if extra_args:
        extra_args(ap)
    a = ap.parse_args(argv)
    if a.threads < 0:
        ap.error("--threads must be >= 0")
    if a.threads:
        import torch
        torch.set_num_threads(a.threads)
    kw = write_kwargs(a) if write_kwargs else {}
    cases = [c for c in a.cases.split(",") if c]
    for c in cases:
        if c not in seeds:
            ap.error(f"unknown case {c!r} (known: {', '.join(seeds)})")
    os.makedirs(a.out, exist_ok=True)

    def report(errors, prefix=""):
        for e in errors:
            print("MISMATCH", e, file=sys.stderr)
        print(prefix + ("fixtures match the manifest" if not errors else f"{len(errors)} mismatches"))
        return 1 if errors else 0

    if a.check or a.ensure:
        with open(a.manifest) as f:
            manifest = json.load(f)
        if a.check:
            return report(check_files(a.out, cases, manifest))
        todo = []
        for c in cases:
            try:
                if check_files(a.out, [c], manifest):
                    todo.append(c)
            except (OSError, st.SafetensorsError):
                todo.append(c)
        for c in todo:
            write_case(c, a.out, **kw)
        return report(check_files(a.out, cases, manifest), f"regenerated {', '.join(todo) or 'nothing'}; ")
    manifest = OrderedDict(format=fmt, batch=batch, cases=OrderedDict())
    for c in cases:
        wpath, spath = write_case(c, a.out, **kw)
        if a.write_manifest:
            entry = OrderedDict(seed=seeds[c], config=case_config(c).to_dict())
            for kind, path in (("weights", wpath), ("stages", spath)):
                tensors, _ = st.load(path)
                entry[kind] = fx.file_fingerprints(tensors)
            manifest["cases"][c] = entry
        print(f"{c}: {wpath} ({os.path.getsize(wpath)} B), {spath} ({os.path.getsize(spath)} B)")
    if a.write_manifest:
        st.atomic_write_bytes(a.manifest, [dump_manifest(manifest).encode()])
        print("wrote", a.manifest)
    return 0
