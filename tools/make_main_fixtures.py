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
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_ref import main_fixtures as mfx  # noqa: E402
from snvc_ref.manifest import fixture_cli  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, "build", "main_fixtures")   # git-ignored; the files are not committed
MANIFEST = os.path.join(REPO, "tests", "main", "fixtures", "manifest.json")


def main(argv=None):
    return fixture_cli(argv, __doc__, seeds=mfx.CASES, write_case=mfx.write_case, case_config=mfx.case_config,
                       default_out=DEFAULT_OUT, manifest_path=MANIFEST, fmt="snvc-m-parity-fixtures-v1",
                       batch=mfx.BATCH)


if __name__ == "__main__":
    sys.exit(main())
