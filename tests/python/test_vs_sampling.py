"""V-S's input voxel (tools/snvc_ref/vs_sampling.py): sampling a GV whose channels are its own voxel-centre
coordinates must give back the grid points' coordinates (trilinear interpolation reproduces a linear field exactly
inside the grid), zero outside M's range; the V-S network (model snvc-vs) has V-A's layers less HRNet and the
foreground head; tools/train_va.py --m-weights trains it on a cached GV and exports an snvc-vs weight file."""
import json
import os
import tempfile
import unittest

import numpy as np
import torch

import snvc_ref_geometry as geo
from snvc_ref import safetensors_io as st
from snvc_ref.config import VS_MODEL_NAME, preset
from snvc_ref.main_config import main_preset
from snvc_ref.main_model import MainNet, export_main_weights
from snvc_ref.model import VernierScale
from snvc_ref.vs_sampling import gv_grid, proposal_gv_grid, sample_gv
from test_train import run_train_tool


def coordinate_gv(m_cfg):
    """GV [1, 3, Z, Y, X] holding (X, Y, Z) of each voxel centre."""
    xs, ys, zs = (np.asarray(v, dtype=np.float64) for v in m_cfg.voxel_centres())
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
    return torch.from_numpy(np.stack([X, Y, Z])[None])


class GVSampling(unittest.TestCase):
    def setUp(self):
        self.m_cfg = main_preset("tiny")
        self.cfg = preset("tiny")

    def test_grid_points_read_back_their_coordinates(self):
        box = dict(h=1.5, w=1.6, l=3.9, x=2.3, y=1.6, z=15.7, ry=0.6)
        pts = geo.grid_points(box, self.cfg.to_dict())
        grid = torch.from_numpy(gv_grid(self.m_cfg, pts))[None]
        v = sample_gv(coordinate_gv(self.m_cfg), grid, self.cfg)[0]          # [3, N_h, N_w, N_l]
        nh, nw, nl = self.cfg.grid
        got = v.reshape(3, -1).T.numpy()
        # Inside the outermost voxel centres the field is reproduced exactly (float64 rounding).
        lo = [c[0] for c in self.m_cfg.voxel_centres()]
        hi = [c[-1] for c in self.m_cfg.voxel_centres()]
        inside = np.all([(pts[:, a] >= min(lo[a], hi[a])) & (pts[:, a] <= max(lo[a], hi[a])) for a in range(3)], 0)
        self.assertGreater(inside.sum(), 0.5 * len(pts))
        np.testing.assert_allclose(got[inside], pts[inside], atol=1e-9)
        # Point order (i N_w + j) N_l + k: entry [i, j, k] is grid point i*N_w*N_l + j*N_l + k.
        i, j, k = 3, 17, 29
        flat = (i * nw + j) * nl + k
        if inside[flat]:
            np.testing.assert_allclose(v[:, i, j, k].numpy(), pts[flat], atol=1e-9)

    def test_outside_m_range_reads_zero(self):
        far = dict(h=1.5, w=1.6, l=3.9, x=0.0, y=1.6, z=80.0, ry=0.0)   # M tiny ends at z = 34 m
        g = torch.from_numpy(proposal_gv_grid(self.m_cfg, far, self.cfg.to_dict()).astype(np.float64))[None]
        v = sample_gv(coordinate_gv(self.m_cfg), g, self.cfg)
        self.assertEqual(float(v.abs().max()), 0.0)


class VSNetwork(unittest.TestCase):
    def test_layers_are_va_less_hrnet_and_foreground_head(self):
        cfg = preset("tiny")
        va = set(VernierScale(cfg).state_dict())
        cfg.model = VS_MODEL_NAME
        vs_net = VernierScale(cfg.validate())
        vs = set(vs_net.state_dict())
        self.assertTrue(vs < va)
        self.assertEqual({k.split(".")[0] for k in va - vs}, {"feat_net", "fg_cls_head"})
        x = torch.randn(1, cfg.voxel_channels(), *cfg.grid)
        out = vs_net.eval().forward_voxel(x)
        self.assertEqual(tuple(out["coordinates"].shape), (1, cfg.num_parts, 2))
        self.assertNotIn("occupancy", out)
        with self.assertRaises(TypeError):
            vs_net(x, x, x, x)


REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLE = os.path.join(REPO, "tests", "data", "sample")


def random_m(path, seed):
    torch.manual_seed(seed)
    m = MainNet(main_preset("tiny"))
    m.init_weights()
    export_main_weights(m, path)


class VSTraining(unittest.TestCase):
    def run_tool(self, *args):
        return run_train_tool(*args, iters=2, bn_batches=1)

    def test_trains_on_the_cached_volume_and_exports_vs_weights(self):
        with tempfile.TemporaryDirectory() as d:
            m1, m2 = os.path.join(d, "m1.safetensors"), os.path.join(d, "m2.safetensors")
            random_m(m1, 1)
            random_m(m2, 2)
            cache = os.path.join(d, "gv")
            r = self.run_tool("--out", os.path.join(d, "a"), "--m-weights", m1, "--gv-cache", cache)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("V-S preset tiny", r.stdout)
            self.assertIn("it 2/2", r.stdout)
            self.assertNotIn("occupancy", r.stdout)           # V-S has no foreground loss
            ids = set()
            for split in ("train", "val"):
                with open(os.path.join(SAMPLE, "ImageSets", split + ".txt")) as f:
                    ids |= set(f.read().split())
            cached = {n[:-4] for n in os.listdir(cache) if n.endswith(".npy")}
            self.assertTrue(cached <= ids and len(cached) > 0, cached)
            gv = np.load(os.path.join(cache, sorted(cached)[0] + ".npy"))
            self.assertEqual(gv.dtype, np.float16)
            self.assertEqual(gv.shape, (32, 64, 8, 64))        # M tiny: 32 channels, Z x Y x X = 64 x 8 x 64
            cfg, model = st.load_weights(os.path.join(d, "a", "model.safetensors"))
            self.assertEqual(cfg.model, VS_MODEL_NAME)
            self.assertFalse(hasattr(model, "feat_net"))
            _, meta = st.load(os.path.join(d, "a", "model.safetensors"))
            self.assertEqual(json.loads(meta["snvc_training"])["m_weights"], "m1.safetensors")
            # A cache made by one M is never mixed with another M's volumes.
            r = self.run_tool("--out", os.path.join(d, "b"), "--m-weights", m2, "--gv-cache", cache)
            self.assertEqual(r.returncode, 1)
            self.assertIn("other M weights", r.stderr)
            r = self.run_tool("--out", os.path.join(d, "c"), "--gv-cache", cache)
            self.assertEqual(r.returncode, 2)
            self.assertIn("--gv-cache needs --m-weights", r.stderr)


if __name__ == "__main__":
    unittest.main()
