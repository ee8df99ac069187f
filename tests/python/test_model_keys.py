"""The reference model's state_dict = the official one (names, shapes, order) at the paper config, BN and GN."""
import os
import sys
import unittest
from collections import OrderedDict

import numpy as np
import torch
import torch.nn.functional as F

from snvc_ref.config import preset
from snvc_ref.model import VernierScale

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIXTURES = os.path.join(REPO, "tests", "model", "fixtures")


def read_tsv(norm):
    """tests/model/fixtures/official_keys_{BN,GN}.tsv: the official V-A state_dict key lists
    (docs/spec/va_model.md §7)."""
    out = OrderedDict()
    with open(os.path.join(FIXTURES, f"official_keys_{norm.upper()}.tsv")) as f:
        for line in f:
            k, s = line.rstrip("\n").split("\t")
            out[k] = tuple(int(x) for x in s.strip("()").split(",") if x.strip())
    return out


class TestOfficialKeys(unittest.TestCase):
    def check(self, norm, n_entries):
        ref = read_tsv(norm)
        self.assertEqual(len(ref), n_entries)
        model = VernierScale(preset("paper").replace(norm=norm))
        sd = model.state_dict()
        self.assertEqual(list(sd.keys()), list(ref.keys()), "names or registration order differ")
        for k, v in sd.items():
            self.assertEqual(tuple(v.shape), ref[k], k)
        self.assertEqual(sum(p.numel() for p in model.parameters()), 33383806)
        # An official-shaped state_dict loads strictly.
        fake = OrderedDict((k, torch.full(s, 0.5) if k.endswith(("weight", "bias", "running_var", "running_mean"))
                            else torch.tensor(7)) for k, s in ref.items())
        model.load_state_dict(fake, strict=True)
        with self.assertRaises(RuntimeError):
            model.load_state_dict(OrderedDict(list(fake.items())[1:]), strict=True)

    def test_bn(self):
        self.check("bn", 2110)

    def test_gn(self):
        self.check("gn", 2017)
        model = VernierScale(preset("paper").replace(norm="gn"))
        self.assertIsInstance(model.conv1[0][1], torch.nn.GroupNorm)
        self.assertEqual(model.conv1[0][1].num_groups, 32)
        self.assertIsInstance(model.feat_net.bn1, torch.nn.BatchNorm2d)        # HRNet always BN
        self.assertIsInstance(model.coord_head[0].bn1, torch.nn.BatchNorm2d)   # coordinate head always BN


class TestGeneralisedSizes(unittest.TestCase):
    def test_tiny(self):
        cfg = preset("tiny")
        m = VernierScale(cfg)
        sd = m.state_dict()
        self.assertEqual(tuple(sd["conv5.0.0.weight"].shape), (64, 16 * 16 // 4, 3, 3))
        self.assertEqual(tuple(sd["vimg_feat.0.0.weight"].shape), (16, 32, 1, 1, 1))
        self.assertEqual(tuple(sd["hg_conv3d.conv12.0.weight"].shape), (32, 16, 3, 3, 3))
        self.assertEqual(tuple(sd["coord_head.3.weight"].shape), (18, 18, 6, 4))
        self.assertNotIn("coord_head.4.weight", sd)
        self.assertEqual(tuple(sd["feat_net.transition3.3.0.0.weight"].shape), (128, 64, 3, 3))
        # R-tiny: 9.90 M parameters (docs/spec/va_model.md §6.2)
        self.assertEqual(round(sum(p.numel() for p in m.parameters()) / 1e6, 2), 9.90)

    def test_forward_shapes_and_sampling(self):
        cfg = preset("tiny").replace(hrnet_modules=[1, 1, 1], hrnet_blocks=1)
        m = VernierScale(cfg).eval()
        n, s, p = 2, cfg.crop, cfg.num_points()
        torch.manual_seed(0)
        grid = torch.rand(n, p, 2) * 2.4 - 1.2
        with torch.no_grad():
            out = m(torch.randn(n, 3, s, s), torch.randn(n, 3, s, s), grid, grid.flip(-1))
        nh, nw, nl = cfg.grid
        w = cfg.hrnet_width
        shapes = {"feat_left": (n, w, s // 4, s // 4), "feat_right": (n, w, s // 4, s // 4),
                  "voxel": (n, 2 * w, nh, nw, nl), "trunk": (n, cfg.dim, nh, nw, nl),
                  "occupancy": (n, 1, nh, nw, nl), "ncf": (n, 9, nl, nw), "coordinates": (n, 9, 2)}
        self.assertEqual({k: tuple(v.shape) for k, v in out.items()}, shapes)
        # voxel = bilinear with zero padding at feature coords x_c/4 - 0.5 = ((x_n + 1) * W - 1) / 2
        # (docs/spec/va_model.md §2.5)
        feat = out["feat_left"].numpy()
        vox = out["voxel"].numpy()
        g = grid.numpy()
        hf = wf = s // 4
        rng = np.random.RandomState(1)
        for _ in range(40):
            b, q = rng.randint(n), rng.randint(p)
            i, j, k = q // (nw * nl), (q // nl) % nw, q % nl
            xf, yf = ((g[b, q, 0] + 1) * wf - 1) / 2, ((g[b, q, 1] + 1) * hf - 1) / 2
            x0, y0 = int(np.floor(xf)), int(np.floor(yf))
            acc = np.zeros(w)
            for yy, wy in ((y0, 1 - (yf - y0)), (y0 + 1, yf - y0)):
                for xx, wx in ((x0, 1 - (xf - x0)), (x0 + 1, xf - x0)):
                    if 0 <= xx < wf and 0 <= yy < hf:
                        acc += wx * wy * feat[b, :, yy, xx]
            np.testing.assert_allclose(vox[b, :w, i, j, k], acc, rtol=1e-4, atol=1e-4)
        self.assertTrue(0 < (out["occupancy"].min()) and out["occupancy"].max() < 1)
        # debug intermediates: residual orders, BEV channel = c * (N_h/4) + h', permute before hm2
        with torch.no_grad():
            dbg = m(torch.randn(n, 3, s, s), torch.randn(n, 3, s, s), grid, grid.flip(-1), debug=True)
        torch.testing.assert_close(dbg["trunk"], dbg["hourglass3d"] + dbg["conv3_res"])
        torch.testing.assert_close(dbg["conv3_res"], m.conv3(dbg["conv2_res"]) + dbg["conv2_res"])
        c, hp = 5, 2
        torch.testing.assert_close(dbg["bev"][:, c * (nh // 4) + hp], dbg["conv4"][:, c, 4 * hp:4 * hp + 4].mean(1))
        torch.testing.assert_close(dbg["ncf"], m.hm2(dbg["hm1"].transpose(2, 3)))
        torch.testing.assert_close(dbg["coord_in"][:, :9], dbg["ncf"])
        torch.testing.assert_close(dbg["coordinates"].reshape(n, 18), m.coord_head(dbg["coord_in"]).reshape(n, 18))
        occ = m.fg_cls_head(dbg["trunk"])
        torch.testing.assert_close(dbg["conv4"], m.conv4(torch.cat([dbg["trunk"], dbg["img_feat"] * occ], 1)))

    def test_coordinate_maps(self):
        cfg = preset("tiny")
        m = VernierScale(cfg)
        cm = m.coord_maps[0]
        nl, nw = cfg.grid[2], cfg.grid[1]
        self.assertEqual(tuple(cm.shape), (2, nl, nw))
        self.assertAlmostEqual(float(cm[0, 5, 7]), 7 / (nw - 1), places=6)
        self.assertAlmostEqual(float(cm[1, 5, 7]), 5 / (nl - 1), places=6)

    def test_deconv_doubles(self):
        x = torch.randn(1, 2, 3, 5)
        wt = torch.randn(2, 2, 3, 3)
        self.assertEqual(tuple(F.conv_transpose2d(x, wt, stride=2, padding=1, output_padding=1).shape), (1, 2, 6, 10))


if __name__ == "__main__":
    unittest.main()


class TestExpectedTensorLists(unittest.TestCase):
    """tests/model/fixtures/expected_tensors/*.tsv (for the C++ loader) are what the reference produces."""

    def test_lists_reproduced(self):
        sys.path.insert(0, os.path.join(REPO, "tools"))
        import make_expected_tensor_lists as m
        self.assertEqual(m.main(["--check"]), 0, "run tools/make_expected_tensor_lists.py")
        for norm in ("bn", "gn"):
            with open(os.path.join(FIXTURES, "expected_tensors", f"paper_{norm}.tsv")) as f:
                rows = [line.rstrip("\n").split("\t") for line in f if not line.startswith("#")]
            spec = [(k, ",".join(map(str, s))) for k, s in read_tsv(norm).items()
                    if not k.endswith("num_batches_tracked")]
            self.assertEqual([tuple(r) for r in rows], spec)

    def test_custom_config_runs(self):
        sys.path.insert(0, os.path.join(REPO, "tools"))
        import make_expected_tensor_lists as m
        cfg = m.configs()["custom_gn"]
        model = VernierScale(cfg).eval()
        n, s, p = 1, cfg.crop, cfg.num_points()
        with torch.no_grad():
            out = model(torch.randn(n, 3, s, s), torch.randn(n, 3, s, s), torch.rand(n, p, 2) * 2 - 1,
                        torch.rand(n, p, 2) * 2 - 1)
        self.assertEqual(tuple(out["ncf"].shape), (1, 5, 96, 64))
        self.assertEqual(tuple(out["coordinates"].shape), (1, 5, 2))
