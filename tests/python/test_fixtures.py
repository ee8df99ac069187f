"""Parity fixtures: the generator reproduces the committed manifest, is deterministic, and its files are sane.

The files are those of the ctest fixture step model.parity_fixtures (build/fixtures, checked there against the
manifest; this test requires that step), so that the ~4 min of float64 generation run once per suite; run alone
(no SNVC_BUILD_DIR), the test generates them into a temporary folder first."""
import glob
import json
import os
import sys
import tempfile
import unittest
from collections import OrderedDict

import numpy as np
import torch

from snvc_ref import fixtures as fx
from snvc_ref import safetensors_io as st

TOOLS = os.path.dirname(os.path.dirname(os.path.abspath(fx.__file__)))
sys.path.insert(0, TOOLS)
from snvc_ref import manifest as mpf  # noqa: E402  (check_files)

REPO = os.path.dirname(TOOLS)
FIXTURES = os.path.join(REPO, "tests", "model", "fixtures")


def load_case(d, name):
    """(cfg, model (eval), inputs, outputs) from <d>/<name>.{weights,stages}.safetensors."""
    cfg, model = st.load_weights(os.path.join(d, f"{name}.weights.safetensors"))
    tensors, _ = st.load(os.path.join(d, f"{name}.stages.safetensors"))
    t = OrderedDict((k, torch.from_numpy(v)) for k, v in tensors.items())
    stages = fx.VS_STAGES if model.sampled else fx.STAGES
    inputs = OrderedDict((k, v) for k, v in t.items() if k not in stages)
    outputs = OrderedDict((k, v) for k, v in t.items() if k in stages)
    return cfg, model.eval(), inputs, outputs


class TestFixtures(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        with open(os.path.join(FIXTURES, "manifest.json")) as f:
            cls.manifest = json.load(f)
        build = os.environ.get("SNVC_BUILD_DIR")
        cls.tmp = None
        if build:
            cls.dir = os.path.join(build, "fixtures")
        else:
            cls.tmp = tempfile.TemporaryDirectory()
            cls.dir = cls.tmp.name
            for name in fx.CASES:
                fx.write_case(name, cls.dir)
        cls.cases = {name: load_case(cls.dir, name) for name in fx.CASES}

    @classmethod
    def tearDownClass(cls):
        if cls.tmp:
            cls.tmp.cleanup()

    def test_manifest_covers_cases(self):
        self.assertEqual(list(self.manifest["cases"]), ["tiny_bn", "tiny_gn", "paperwidth_bn", "vs_tiny"])
        self.assertEqual(self.manifest["batch"], 2)
        for name, e in self.manifest["cases"].items():
            self.assertEqual(e["seed"], fx.CASES[name])
            self.assertEqual(e["config"], fx.case_config(name).to_dict())
        self.assertEqual(self.manifest["cases"]["tiny_bn"]["config"]["preset"], "tiny")
        self.assertEqual(self.manifest["cases"]["tiny_gn"]["config"]["norm"], "gn")
        self.assertEqual(self.manifest["cases"]["vs_tiny"]["config"]["model"], "snvc-vs")

    def test_generator_reproduces_manifest(self):
        self.assertEqual(mpf.check_files(self.dir, list(fx.CASES), self.manifest), [])

    def test_stage_names_shapes(self):
        for name, (cfg, model, inputs, outputs) in self.cases.items():
            n, s, p = 2, cfg.crop, cfg.num_points()
            nh, nw, nl = cfg.grid
            w = cfg.hrnet_width
            got = {k: tuple(v.shape) for k, v in list(inputs.items()) + list(outputs.items())}
            if model.sampled:
                want = {"gv": (1, 2 * w, 64, 8, 64), "gv_grid": (n, p, 3), "boxes": (n, 7),
                        "voxel": (n, 2 * w, nh, nw, nl), "trunk": (n, cfg.dim, nh, nw, nl),
                        "ncf": (n, cfg.num_parts, nl, nw), "coordinates": (n, cfg.num_parts, 2)}
                self.assertEqual(got, want, name)
                self.assertEqual(list(got), ["gv", "gv_grid", "boxes"] + list(fx.VS_STAGES))
                continue
            want = {"left_crop": (n, 3, s, s), "right_crop": (n, 3, s, s), "left_grid": (n, p, 2),
                    "right_grid": (n, p, 2), "feat_left": (n, w, s // 4, s // 4),
                    "feat_right": (n, w, s // 4, s // 4), "voxel": (n, 2 * w, nh, nw, nl),
                    "trunk": (n, cfg.dim, nh, nw, nl), "occupancy": (n, 1, nh, nw, nl),
                    "ncf": (n, cfg.num_parts, nl, nw), "coordinates": (n, cfg.num_parts, 2)}
            self.assertEqual(got, want, name)
            self.assertEqual(list(got), list(mpf.fx.INPUTS + mpf.fx.STAGES))

    def test_well_scaled(self):
        for name, (cfg, model, inputs, outputs) in self.cases.items():
            grids = (inputs["gv_grid"],) if model.sampled else (inputs["left_grid"], inputs["right_grid"])
            for g in grids:
                inside = (g.abs() <= 1).all(-1).float().mean().item()
                # V-S's second proposal reaches out of M's volume on purpose.
                lo = 0.5 if model.sampled else 0.8
                self.assertTrue(lo < inside < 1.0, f"{name}: {inside} of the grid points inside")
            if not model.sampled:
                occ = outputs["occupancy"]
                self.assertTrue(0.02 < occ.min().item() and occ.max().item() < 0.98, name)
            q = outputs["coordinates"]
            self.assertTrue(0.005 < q.min().item() and q.max().item() < 0.995, name)
            self.assertGreater(q.std().item(), 0.02, name)  # varied, not collapsed (paperwidth_bn: 0.034)
            # Not degenerate and not exploding. The lower bound is 0.1: the BN variance floor of
            # fixtures.calibrate (which keeps float32 rounding from being amplified) damps ncf to a std of ~0.28.
            for k in (("voxel", "trunk", "ncf") if model.sampled else ("feat_left", "voxel", "trunk", "ncf")):
                v = outputs[k]
                self.assertTrue(torch.isfinite(v).all() and 0.1 < v.std().item() < 30, f"{name} {k}")
            self.assertGreater((outputs["voxel"] == 0).float().mean().item(), 0.0)   # some points sample zeros

    def test_files_deterministic_and_self_consistent(self):
        # vs_tiny: the cheapest case to regenerate (~30 s in float64), BatchNorm calibrated like tiny_bn's
        with tempfile.TemporaryDirectory() as d:
            fx.write_case("vs_tiny", d)                      # a second, independent generation
            for f in ("vs_tiny.weights.safetensors", "vs_tiny.stages.safetensors"):
                with open(os.path.join(d, f), "rb") as a, open(os.path.join(self.dir, f), "rb") as b:
                    self.assertTrue(a.read() == b.read(), f"{f} differs between two runs")
        # the weight file alone reproduces the stored stages; this float32 forward against the float64 reference:
        # the same bound as the engine's parity tests
        cfg, model, inputs, outputs = self.cases["tiny_gn"]
        with torch.no_grad():
            out = model(*[inputs[k] for k in fx.INPUTS])
        for k in fx.STAGES:
            ref = outputs[k].numpy().astype(np.float64)
            err = np.linalg.norm(out[k].numpy() - ref) / np.linalg.norm(ref)
            self.assertLess(err, 1e-4, k)

    def test_check_detects_changes(self):
        with tempfile.TemporaryDirectory() as d:
            for f in ("tiny_bn.weights.safetensors", "tiny_bn.stages.safetensors"):
                with open(os.path.join(self.dir, f), "rb") as a, open(os.path.join(d, f), "wb") as b:
                    b.write(a.read())
            path = os.path.join(d, "tiny_bn.stages.safetensors")
            t, meta = st.load(path)
            t["ncf"] = t["ncf"] * 1.001
            st.save(path, t, meta)
            errs = mpf.check_files(d, ["tiny_bn"], self.manifest)
            self.assertEqual(len(errs), 1)
            self.assertIn("ncf", errs[0])

    def test_generated_files_in_repo_match(self):
        present = sorted(glob.glob(os.path.join(FIXTURES, "*.safetensors")))
        if not present:
            self.skipTest("no generated fixtures in tests/model/fixtures (run tools/make_parity_fixtures.py)")
        cases = [c for c in fx.CASES if os.path.exists(os.path.join(FIXTURES, f"{c}.stages.safetensors"))]
        self.assertEqual(mpf.check_files(FIXTURES, cases, self.manifest), [])


if __name__ == "__main__":
    unittest.main()
