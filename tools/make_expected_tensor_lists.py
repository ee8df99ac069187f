#!/usr/bin/python3
"""Write tests/model/fixtures/expected_tensors/<name>.tsv: every tensor an snvc weight file must hold for a config
(name <TAB> shape as comma-separated ints, file order = official registration order), as produced by the PyTorch
reference. First line: '# snvc_config <TAB> <config JSON>'. For checking the C++ loader's expected-tensor list
against the reference at configs other than the paper one (paper: tests/model/fixtures/official_keys_{BN,GN}.tsv
minus num_batches_tracked).

usage: /usr/bin/python3 tools/make_expected_tensor_lists.py [--out DIR] [--check]
"""
import argparse
import os
import sys
from collections import OrderedDict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_ref.config import preset  # noqa: E402
from snvc_ref import safetensors_io as st  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, "tests", "model", "fixtures", "expected_tensors")


def configs():
    t = preset("tiny")
    return OrderedDict([
        ("paper_bn", preset("paper")),
        ("paper_gn", preset("paper").replace(norm="gn")),
        ("tiny_bn", t),
        ("tiny_gn", t.replace(preset="custom", norm="gn", gn_groups=8)),
        # every generalised number moved: HRNet W8 with 2/1/2 modules of 2 blocks, 5 parts, grid 16x64x96
        # (3 coordinate-head stride-2 blocks), dim 24, conv5 in = 24*16/4 = 96, GN with 4 groups.
        ("custom_gn", t.replace(preset="custom", crop=96, grid=[16, 64, 96], dim=24, hrnet_width=8,
                                hrnet_modules=[2, 1, 2], hrnet_blocks=2, norm="gn", gn_groups=4, num_parts=5)),
    ])


def render(cfg):
    lines = [f"# snvc_config\t{cfg.to_json()}"]
    for k, s in st.expected_weight_shapes(cfg.validate()).items():
        lines.append(f"{k}\t{','.join(str(x) for x in s)}")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--check", action="store_true", help="compare with the files instead of writing them")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    bad = 0
    for name, cfg in configs().items():
        text = render(cfg)
        path = os.path.join(a.out, f"{name}.tsv")
        if a.check:
            try:
                with open(path) as f:
                    same = f.read() == text
            except OSError:
                same = False
            if not same:
                print(f"MISMATCH {path}", file=sys.stderr)
                bad += 1
        else:
            st.atomic_write_bytes(path, [text.encode()])
            print(f"wrote {path} ({text.count(chr(10)) - 1} tensors)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
