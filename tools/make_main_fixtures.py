#!/usr/bin/python3
"""Generate the main-scale network M parity fixtures (deterministic; see tools/snvc_ref/main_fixtures.py).

Per case (m_tiny, m_fullwidth) writes <out>/<case>.weights.safetensors (snvc-m weight format) and
<out>/<case>.stages.safetensors (inputs left, right, P2, fub, orig_hw, crop_y0, grid, valid3, valid2; every stage of
snvc_ref.main_model.STAGES; post-processed boxes [M, 9] and boxes2d [M, 5]; float32; config JSON in
__metadata__["snvc_config"]).

The .safetensors files are not committed (m_fullwidth's weights alone are 66 MB); the repository holds only
tests/main/fixtures/manifest.json: per-tensor shapes, SHA-256 and norm fingerprints. `--check` verifies files
against it (default --out build/main_fixtures); `--ensure` regenerates missing/mismatching cases;
`--write-manifest` records a new one. Generation of both cases takes ~10 s on one CPU core.

usage: /usr/bin/python3 tools/make_main_fixtures.py [--out DIR] [--cases m_tiny,m_fullwidth]
                                                     [--write-manifest | --check | --ensure]
"""
import argparse
import json
import os
import sys
from collections import OrderedDict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_ref import fixtures as fx  # noqa: E402  (fingerprints)
from snvc_ref import main_fixtures as mfx  # noqa: E402
from snvc_ref import safetensors_io as st  # noqa: E402
from snvc_ref.manifest import check_files, dump_manifest  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, "build", "main_fixtures")   # git-ignored; the files are not committed
MANIFEST = os.path.join(REPO, "tests", "main", "fixtures", "manifest.json")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--cases", default=",".join(mfx.CASES))
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--write-manifest", action="store_true", help=f"record {MANIFEST} from the generated files")
    g.add_argument("--check", action="store_true", help="verify existing files against the manifest; generate nothing")
    g.add_argument("--ensure", action="store_true",
                   help="generate only the cases whose files are missing or do not match the manifest")
    ap.add_argument("--manifest", default=MANIFEST)
    a = ap.parse_args(argv)
    cases = [c for c in a.cases.split(",") if c]
    for c in cases:
        if c not in mfx.CASES:
            ap.error(f"unknown case {c!r} (known: {', '.join(mfx.CASES)})")
    os.makedirs(a.out, exist_ok=True)
    if a.check:
        with open(a.manifest) as f:
            manifest = json.load(f)
        errors = check_files(a.out, cases, manifest)
        for e in errors:
            print("MISMATCH", e, file=sys.stderr)
        print("fixtures match the manifest" if not errors else f"{len(errors)} mismatches")
        return 1 if errors else 0
    if a.ensure:
        with open(a.manifest) as f:
            manifest = json.load(f)
        todo = []
        for c in cases:
            try:
                if check_files(a.out, [c], manifest):
                    todo.append(c)
            except (OSError, st.SafetensorsError):
                todo.append(c)
        for c in todo:
            mfx.write_case(c, a.out)
        errors = check_files(a.out, cases, manifest)
        for e in errors:
            print("MISMATCH", e, file=sys.stderr)
        print(f"regenerated {', '.join(todo) or 'nothing'}; " +
              ("fixtures match the manifest" if not errors else f"{len(errors)} mismatches"))
        return 1 if errors else 0
    manifest = OrderedDict(format="snvc-m-parity-fixtures-v1", batch=mfx.BATCH, cases=OrderedDict())
    for c in cases:
        wpath, spath = mfx.write_case(c, a.out)
        if a.write_manifest:
            entry = OrderedDict(seed=mfx.CASES[c], config=mfx.case_config(c).to_dict())
            for kind, path in (("weights", wpath), ("stages", spath)):
                tensors, _ = st.load(path)
                entry[kind] = fx.file_fingerprints(tensors)
            manifest["cases"][c] = entry
        print(f"{c}: {wpath} ({os.path.getsize(wpath)} B), {spath} ({os.path.getsize(spath)} B)")
    if a.write_manifest:
        st.atomic_write_bytes(a.manifest, [dump_manifest(manifest).encode()])
        print("wrote", a.manifest)
    return 0


if __name__ == "__main__":
    sys.exit(main())
