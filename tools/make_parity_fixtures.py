#!/usr/bin/python3
"""Generate the model parity fixtures (deterministic; see tools/snvc_ref/fixtures.py).

Per case writes <out>/<case>.weights.safetensors (snvc weight format) and <out>/<case>.stages.safetensors
(inputs left_crop, right_crop [N,3,S,S], left_grid, right_grid [N,P,2]; stages feat_left, feat_right, voxel, trunk,
occupancy, ncf, coordinates; float32; config JSON in __metadata__["snvc_config"]).

The .safetensors files are too big to commit (the tiny preset alone has 9.9 M parameters = 40 MB; hm1 is 6.5 MB
at every config), so the repository holds only tests/model/fixtures/manifest.json: per-tensor shapes, SHA-256 and
norm fingerprints. `--check` verifies files against it; `--write-manifest` records a new one.

usage: /usr/bin/python3 tools/make_parity_fixtures.py [--out DIR] [--cases tiny_bn,...]
                                                       [--write-manifest | --check | --ensure]
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_ref import fixtures as fx  # noqa: E402
from snvc_ref.manifest import fixture_cli  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, "tests", "model", "fixtures")
MANIFEST = os.path.join(DEFAULT_OUT, "manifest.json")


def main(argv=None):
    def debug_arg(ap):
        ap.add_argument("--debug", action="store_true",
                        help="also write <case>.debug.safetensors with finer intermediates (model.DEBUG_STAGES)")
    return fixture_cli(argv, __doc__, seeds=fx.SEEDS, write_case=fx.write_case, case_config=fx.case_config,
                       default_out=DEFAULT_OUT, manifest_path=MANIFEST, fmt="snvc-parity-fixtures-v1", batch=fx.BATCH,
                       default_cases=fx.CASES, extra_args=debug_arg, write_kwargs=lambda a: dict(debug=a.debug))


if __name__ == "__main__":
    sys.exit(main())
