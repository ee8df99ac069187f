"""Main-scale network M reference: config schema, DSGN state-dict names, plane sweep, world grid, rotated IoU / NMS,
post-processing decode, DSGN converter, tiny forward shapes.

Run: cd tests/python && PYTHONPATH=../../tools /usr/bin/python3 -m unittest -v test_main_model
"""
import contextlib
import io
import json
import math
import os
import sys
import tempfile
import unittest
from collections import OrderedDict

import numpy as np
import torch

from snvc_ref.main_config import MainConfig, MainConfigError, KEYS, main_preset
from snvc_ref.main_model import MainNet, plane_sweep, world_grid, STAGES, load_main_weights, expected_weight_shapes
from snvc_ref import main_postprocess as pp

TOOLS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools")
sys.path.insert(0, TOOLS)
import convert_dsgn  # noqa: E402

torch.set_flush_denormal(True)

TINY_JSON = ('{"model": "snvc-m", "preset": "tiny", "input_hw": [128, 416], "image_scale": 0.3333333333, '
             '"crop_rows": 0, "stem": 16, "stage_widths": [16, 32, 64, 64], "stage_blocks": [1, 2, 2, 1], '
             '"spp_kernels": [32, 16, 8, 4], "spp_width": 16, "stereo_hidden": 64, "stereo_width": 16, '
             '"sem_hidden": 32, "sem_width": 16, "depth_planes": 64, "depth_interval": 0.5, '
             '"depth_min_intervals": 4, "disp_downsample": 4, "grid_x": [-16.0, 16.0], "grid_y": [-1.0, 3.0], '
             '"grid_z": [2.0, 34.0], "voxel": [0.5, 0.5, 0.5], "res_dim": 32, "conv3d_dim": 32, "bev_dim": 64, '
             '"num_classes": 1, "class_names": ["Car"], "anchor_sizes": [[1.56, 1.6, 3.9]], "anchor_y": [0.825], '
             '"num_headings": 4, "norm": "gn", "gn_groups": 32, "align_corners": true, "score_threshold": 0.05, '
             '"pre_nms_top": 300, "nms_threshold": 0.6, "max_boxes": 30, "img_mean": [0.485, 0.456, 0.406], '
             '"img_std": [0.229, 0.224, 0.225]}')

P2_TINY = np.array([[240.5126, 0.0, 203.1864, 14.95243], [0.0, 240.5126, 57.618, 0.0721264],
                    [0.0, 0.0, 1.0, 0.002745884]])


class TestConfig(unittest.TestCase):
    def test_schema_round_trip(self):
        for name in ("D", "S", "tiny"):
            c = main_preset(name)
            d = json.loads(c.to_json())
            self.assertEqual(list(d), list(KEYS))
            self.assertEqual(MainConfig.from_json(c.to_json()), c)
        self.assertEqual(MainConfig.from_json(TINY_JSON), main_preset("tiny"))

    def test_derived_D_S(self):
        d = main_preset("D")
        z = d.plane_depths()
        self.assertEqual(len(z), 48)
        self.assertAlmostEqual(z[0], 40.0, places=9)
        self.assertAlmostEqual(z[47], 2.4, places=9)
        lab = d.depth_labels()
        self.assertAlmostEqual(lab[0], 40.2, places=9)
        self.assertAlmostEqual(lab[191], 2.0, places=9)
        self.assertEqual(d.grid_size(), (192, 20, 304))
        self.assertEqual((d.bev_channels(), d.gv_raw_channels(), d.psv_channels(), d.spp_in_channels()),
                         (320, 97, 64, 512))
        xs, ys, zs = d.voxel_centres()
        self.assertAlmostEqual(xs[0], -30.3, places=9)
        self.assertAlmostEqual(ys[0], 2.9, places=9)
        self.assertAlmostEqual(ys[19], -0.9, places=9)
        self.assertAlmostEqual(zs[0], 40.3, places=9)
        s = main_preset("S")
        self.assertEqual(s.grid_size(), (288, 20, 304))
        self.assertAlmostEqual(s.plane_depths()[0], 59.2, places=9)
        self.assertAlmostEqual(s.depth_labels()[0], 59.4, places=9)
        self.assertEqual(s.crop_offset(375), 55)
        self.assertAlmostEqual(d.plane_shifts(384.0)[0], 384.0 / 160.0)
        t = main_preset("tiny")
        self.assertEqual(t.grid_size(), (64, 8, 64))
        self.assertEqual(t.groups(16), 16)
        self.assertEqual(d.groups(192), 32)

    def test_validation_errors(self):
        t = main_preset("tiny")
        d = t.to_dict()
        del d["bev_dim"]
        with self.assertRaisesRegex(MainConfigError, "missing key.*bev_dim"):
            MainConfig.from_dict(d, "f.safetensors")
        d = t.to_dict()
        d["extra"] = 1
        with self.assertRaisesRegex(MainConfigError, "unknown key.*extra"):
            MainConfig.from_dict(d)
        with self.assertRaisesRegex(MainConfigError, "invalid JSON"):
            MainConfig.from_json("{")
        bad = [(dict(spp_kernels=[64, 16, 8, 4]), "spp_kernels"), (dict(input_hw=[130, 416]), "input_hw"),
               (dict(input_hw=[136, 416]), "input rows/4"), (dict(depth_planes=60), "coarse planes"),
               (dict(voxel=[0.5, 0.4, 0.5]), "grid Y"), (dict(grid_x=[-16.0, 15.0]), "grid X"),
               (dict(anchor_y=[0.8, 0.8]), "anchor_y"), (dict(class_names=[]), "class_names"),
               (dict(norm="ln"), "norm"), (dict(stage_blocks=[1, 2, 2]), "stage_blocks"),
               (dict(model="snvc-va"), "model"), (dict(stem=0), "stem"), (dict(align_corners=1), "align_corners"),
               (dict(score_threshold=2.0), "score_threshold"), (dict(voxel=[0.3, 0.5, 0.5]), "grid_x")]
        for kw, field in bad:
            with self.subTest(kw=kw):
                with self.assertRaisesRegex(MainConfigError, field):
                    t.replace(**kw).validate()


class TestStateDict(unittest.TestCase):
    def test_D_counts_and_keys(self):
        m = MainNet(main_preset("D"))
        sd = m.state_dict()
        self.assertEqual(sum(p.numel() for p in m.parameters()), 17262958)
        self.assertEqual(len(sd), 287)
        want = {"feature_extraction.firstconv.0.0.weight": [64, 3, 3, 3],
                "feature_extraction.firstconv.4.1.bias": [64],
                "feature_extraction.layer1.0.downsample.0.weight": [32, 64, 1, 1],
                "feature_extraction.layer2.0.downsample.1.weight": [64],
                "feature_extraction.layer3.11.conv2.0.weight": [128, 128, 3, 3],
                "feature_extraction.layer4.0.conv1.0.0.weight": [192, 128, 3, 3],
                "feature_extraction.layer4.3.conv1.0.1.weight": [192],
                "feature_extraction.branch1.1.0.weight": [32, 192, 1, 1],
                "feature_extraction.branch4.1.1.bias": [32],
                "feature_extraction.lastconv.0.0.weight": [256, 512, 3, 3],
                "feature_extraction.lastconv.2.weight": [32, 256, 1, 1],
                "feature_extraction.rpnconv.0.0.weight": [64, 512, 3, 3],
                "feature_extraction.rpnconv.2.0.weight": [32, 64, 3, 3],
                "dres0.0.0.weight": [64, 64, 3, 3, 3], "dres1.2.1.weight": [64],
                "dres2.conv1.0.0.weight": [128, 64, 3, 3, 3], "dres2.conv2.0.weight": [128, 128, 3, 3, 3],
                "dres2.conv5.0.weight": [128, 128, 3, 3, 3], "dres2.conv6.0.weight": [128, 64, 3, 3, 3],
                "dres2.conv6.1.weight": [64], "classif1.0.0.weight": [64, 64, 3, 3, 3],
                "classif1.2.weight": [1, 64, 3, 3, 3], "rpn3d_conv.0.0.weight": [64, 97, 3, 3, 3],
                "hg_rpn3d_conv.conv4.0.0.weight": [128, 128, 3, 3, 3],
                "rpn3d_conv2.0.0.weight": [128, 320, 3, 3], "rpn3d_conv3.conv1.0.0.weight": [256, 128, 3, 3],
                "rpn3d_conv3.conv6.0.weight": [256, 128, 3, 3], "rpn3d_cls_convs.0.0.weight": [128, 128, 3, 3],
                "rpn3d_bbox_convs2.0.1.bias": [128], "bbox_cls.weight": [12, 128, 3, 3], "bbox_cls.bias": [12],
                "bbox_reg.weight": [30, 128, 3, 3], "bbox_centerness.weight": [4, 128, 3, 3]}
        for k, shape in want.items():
            self.assertIn(k, sd)
            self.assertEqual(list(sd[k].shape), shape, k)
        self.assertNotIn("feature_extraction.layer1.1.downsample.0.weight", sd)
        self.assertTrue(all(isinstance(g, torch.nn.GroupNorm) and g.num_groups == 32
                            for g in m.modules() if isinstance(g, torch.nn.GroupNorm)))
        self.assertAlmostEqual(float(m.bbox_cls.bias[0]), -math.log(99.0), places=5)

    def test_bn_keys(self):
        sd = MainNet(main_preset("tiny").replace(norm="bn")).state_dict()
        for suffix in ("weight", "bias", "running_mean", "running_var", "num_batches_tracked"):
            self.assertIn("dres0.0.1." + suffix, sd)
        shapes = expected_weight_shapes(main_preset("tiny").replace(norm="bn"))
        self.assertNotIn("dres0.0.1.num_batches_tracked", shapes)
        self.assertEqual(shapes["dres0.0.1.running_var"], (32,))


class TestGeometry(unittest.TestCase):
    def test_plane_sweep_hand(self):
        cfg = main_preset("tiny")                   # Kc 16, z_k = 33 - 2k
        w = 8
        fl = torch.arange(2 * 3 * w, dtype=torch.float32).reshape(1, 2, 3, w)
        fr = (10.0 * torch.arange(w, dtype=torch.float32)).expand(1, 2, 3, w).contiguous()
        fr[0, 1] = torch.arange(w, dtype=torch.float32) ** 2
        out = plane_sweep(cfg, fl, fr, torch.tensor([66.0], dtype=torch.float64))   # s_0 = 66/(4*33) = 0.5
        self.assertEqual(tuple(out.shape), (1, 4, 16, 3, w))
        for k in range(16):
            self.assertTrue(torch.equal(out[0, :2, k], fl[0]))
        # plane 0, s = 0.5: x = w - 0.5; column 0 invalid
        np.testing.assert_allclose(out[0, 2, 0, 1].numpy(), [0] + [10 * (c - 0.5) for c in range(1, w)], atol=1e-5)
        np.testing.assert_allclose(out[0, 3, 0, 0].numpy(),
                                   [0] + [0.5 * (c - 1) ** 2 + 0.5 * c ** 2 for c in range(1, w)], atol=1e-5)
        # plane 15 (z = 3): s = 5.5
        np.testing.assert_allclose(out[0, 2, 15, 2].numpy(), [0] * 6 + [5.0, 15.0], atol=1e-5)
        # plane 5 (z = 23): s = 16.5/23 = 0.7174: column 1: x = 0.2826
        s = 66.0 / (4 * 23.0)
        self.assertAlmostEqual(float(out[0, 3, 5, 0, 1]), 0.0 * s + 1.0 * (1 - s), places=5)  # x0 = 0, x1 = 1, wt 1-s

    def test_world_grid(self):
        cfg = main_preset("tiny")
        grid, v3, v2 = world_grid(cfg, P2_TINY)
        nz, ny, nx = cfg.grid_size()
        self.assertEqual(grid.shape, (nz * ny * nx, 3))
        self.assertEqual(grid.dtype, np.float32)
        xs, ys, zs = cfg.voxel_centres()
        for iz, iy, ix in ((0, 0, 0), (63, 7, 63), (10, 3, 40)):
            n = (iz * ny + iy) * nx + ix
            X, Y, Z = xs[ix], ys[iy], zs[iz]
            uvw = P2_TINY @ np.array([X, Y, Z, 1.0])
            u, v = uvw[0] / uvw[2], uvw[1] / uvw[2]
            want = [2 * u / 415 - 1, 2 * v / 127 - 1, 2 * (Z - 34.0) / (2.0 - 34.0) - 1]
            np.testing.assert_allclose(grid[n], want, rtol=1e-6, atol=1e-6)
            inside = all(-1 <= a <= 1 for a in want)
            self.assertEqual(bool(v3[n]), inside)
            self.assertEqual(bool(v2[n]), all(-1 <= a <= 1 for a in want[:2]))
        self.assertAlmostEqual(float(grid[0, 2]), 2 * (33.75 - 34.0) / -32.0 - 1, places=6)
        self.assertTrue(0.3 < v3.mean() < 0.95)


def box(x, z, w, l, ry):
    return (x, z, w, l, ry)


class TestRotatedIoU(unittest.TestCase):
    def test_cases(self):
        self.assertAlmostEqual(pp.rotated_iou(box(1, 10, 1.6, 3.9, 0.3), box(1, 10, 1.6, 3.9, 0.3)), 1.0, places=9)
        self.assertEqual(pp.rotated_iou(box(0, 10, 1, 1, 0), box(5, 10, 1, 1, 0)), 0.0)
        self.assertEqual(pp.rotated_iou(box(0, 10, 1, 1, 0), box(1.2, 10, 1, 1, 0)), 0.0)  # passes pre-test
        self.assertAlmostEqual(pp.rotated_iou(box(0, 10, 1, 1, 0), box(0.5, 10, 1, 1, 0)), 1 / 3, places=9)
        self.assertAlmostEqual(pp.rotated_iou(box(0, 10, 1, 1, 0), box(0, 10.5, 1, 1, math.pi)), 1 / 3, places=9)
        octagon = 2 * (math.sqrt(2) - 1)       # unit square minus 4 corner triangles of legs 1 - sqrt(2)/2
        self.assertAlmostEqual(pp.rotated_iou(box(3, 7, 1, 1, 0), box(3, 7, 1, 1, math.pi / 4)),
                               octagon / (2 - octagon), places=9)
        # a 1x2 box and the same box rotated 90 deg: intersection 1x1, union 3
        self.assertAlmostEqual(pp.rotated_iou(box(0, 5, 1, 2, 0), box(0, 5, 1, 2, math.pi / 2)), 1 / 3, places=9)
        # symmetric and orientation-independent
        a, b = box(0.3, 9, 1.6, 3.9, 0.4), box(0.9, 9.5, 1.7, 4.1, -0.2)
        self.assertAlmostEqual(pp.rotated_iou(a, b), pp.rotated_iou(b, a), places=12)
        self.assertAlmostEqual(pp.rotated_iou(a, b), pp.rotated_iou(box(0.3, 9, 1.6, 3.9, 0.4 + math.pi), b),
                               places=12)

    def test_footprint_convention(self):
        # ry = 0: length along +x; ry = pi/2: x = sin*z_o..., length along -z (x = cos*x_o + sin*z_o, z = -sin*x_o+..)
        p = pp.footprint(0, 0, 2, 4, math.pi / 2)
        np.testing.assert_allclose(p[0], (1, -2), atol=1e-12)

    def test_nms(self):
        boxes = [box(0, 10, 1.6, 3.9, 0), box(0.2, 10, 1.6, 3.9, 0), box(5, 10, 1.6, 3.9, 0),
                 box(0, 11.5, 1.6, 3.9, 0), box(5.1, 10.1, 1.6, 3.9, 0.05)]
        # IoU(0,1) = 5.92/6.56 = 0.90 > 0.6; IoU(0,3) = 0.39/12.09 < 0.6; 4 overlaps 2 strongly
        self.assertEqual(pp.nms(boxes, None, 0.6), [0, 2, 3])
        self.assertEqual(pp.nms(boxes, None, 0.95), [0, 1, 2, 3, 4])


class TestPostprocess(unittest.TestCase):
    def test_decode_and_order(self):
        cfg = main_preset("D").replace(score_threshold=0.05, max_boxes=2)
        A, K = 4, 3
        zb, xb = 6, 8
        cfg = cfg.replace(grid_z=[2.0, 2.0 + 0.2 * 4 * 6 / 4], grid_x=[-0.8, 0.8])  # not validated: only centres used
        cls = np.full((A * K, zb, xb), -10.0, dtype=np.float32)
        reg = np.zeros((K * 10, zb, xb), dtype=np.float32)
        cls[1 * K + 1, 2, 3] = 2.0                 # car, heading 1, row 2, col 3
        cls[0 * K + 1, 2, 3] = 2.0                 # same score, heading 0: flat index smaller -> first
        cls[0 * K + 2, 5, 7] = 1.0                 # cyclist, far from the cars
        reg[1 * 10 + 0, 2, 3] = 0.1                # car dx
        reg[1 * 10 + 3, 2, 3] = math.log(1.1)      # car dh
        reg[1 * 10 + 7, 2, 3] = 100.0              # heading 1 residual tanh -> +pi/4
        P2 = np.array([[721.5377, 0, 609.5593, 44.85728], [0, 721.5377, 172.854, 0.2163791], [0, 0, 1, 0.0027459]])
        dets = pp.postprocess(cfg, cls, reg, P2, (375, 1242))
        xs, _, zs = cfg.voxel_centres()
        d0 = dets[0]
        self.assertEqual((d0["class"], d0["flat"]), (1, ((2 * xb + 3) * A + 0) * K + 1))
        self.assertAlmostEqual(d0["score"], 1 / (1 + math.exp(-2.0)))
        self.assertAlmostEqual(d0["x"], xs[3] + 0.1, places=6)
        self.assertAlmostEqual(d0["z"], zs[2], places=6)
        self.assertAlmostEqual(d0["h"], 1.56 * 1.1, places=6)
        self.assertAlmostEqual(d0["y"], 0.825 + 1.56 * 1.1 / 2, places=6)
        self.assertAlmostEqual(d0["ry"], 0.0)
        self.assertAlmostEqual(d0["alpha"], pp.wrap_angle(-math.atan2(d0["x"], d0["z"])))
        iou = pp.rotated_iou((d0["x"], d0["z"], d0["w"], d0["l"], 0.0),
                             (d0["x"], d0["z"], d0["w"], d0["l"], 3 * math.pi / 4))
        self.assertLess(iou, 0.6)
        self.assertEqual(len(dets), 2)             # 3 survivors, max_boxes 2 -> score >= 2nd highest (tie: both cars)
        self.assertEqual(dets[1]["flat"], ((2 * xb + 3) * A + 1) * K + 1)
        self.assertAlmostEqual(dets[1]["ry"], 3 * math.pi / 4, places=6)
        x1, y1, x2, y2 = d0["box2d"]
        self.assertTrue(0 <= x1 < x2 <= 1241 and 0 <= y1 < y2 <= 374)

    def test_wrap(self):
        self.assertAlmostEqual(pp.wrap_angle(math.pi), math.pi)
        self.assertAlmostEqual(pp.wrap_angle(-math.pi), math.pi)
        self.assertAlmostEqual(pp.wrap_angle(3 * math.pi / 2), -math.pi / 2)


class TestConverter(unittest.TestCase):
    def run_conv(self, args):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = convert_dsgn.main(args)
        return rc, err.getvalue()

    def test_round_trip_and_errors(self):
        cfg = main_preset("tiny")
        torch.manual_seed(5)
        sd = MainNet(cfg).state_dict()
        with tempfile.TemporaryDirectory() as d:
            src, dst = os.path.join(d, "ckpt.tar"), os.path.join(d, "out.safetensors")
            torch.save({"epoch": 53, "state_dict": OrderedDict(("module." + k, v) for k, v in sd.items())}, src)
            rc, err = self.run_conv([src, dst, "--preset", "tiny"])
            self.assertEqual(rc, 0, err)
            cfg2, model = load_main_weights(dst)
            self.assertEqual(cfg2, cfg)
            sd2 = model.state_dict()
            for k, v in sd.items():
                if not k.endswith("num_batches_tracked"):
                    self.assertTrue(torch.equal(v, sd2[k]), k)
            # --config JSON, bare state dict
            cj = os.path.join(d, "cfg.json")
            with open(cj, "w") as f:
                f.write(cfg.to_json())
            torch.save(sd, src)
            self.assertEqual(self.run_conv([src, dst, "--config", cj])[0], 0)
            # wrong shape
            bad = OrderedDict(sd)
            bad["rpn3d_conv.0.0.weight"] = torch.zeros(32, 50, 3, 3, 3)
            torch.save({"state_dict": bad}, src)
            rc, err = self.run_conv([src, dst, "--preset", "tiny"])
            self.assertEqual(rc, 1)
            self.assertIn("rpn3d_conv.0.0.weight", err)
            self.assertIn("[32, 50, 3, 3, 3]", err)
            self.assertIn("[32, 49, 3, 3, 3]", err)
            # missing / unexpected
            bad = OrderedDict(sd)
            del bad["bbox_reg.bias"]
            torch.save(bad, src)
            rc, err = self.run_conv([src, dst, "--preset", "tiny"])
            self.assertEqual(rc, 1)
            self.assertIn("missing key bbox_reg.bias", err)
            bad = OrderedDict(sd)
            bad["depth_head.weight"] = torch.zeros(3)
            torch.save(bad, src)
            rc, err = self.run_conv([src, dst, "--preset", "tiny"])
            self.assertEqual(rc, 1)
            self.assertIn("unexpected key depth_head.weight", err)
            # wrong preset (D) -> mismatch; not a checkpoint -> 1; usage -> 2
            torch.save(sd, src)
            self.assertEqual(self.run_conv([src, dst])[0], 1)
            with open(src, "wb") as f:
                f.write(b"not a checkpoint")
            rc, err = self.run_conv([src, dst, "--preset", "tiny"])
            self.assertEqual(rc, 1)
            self.assertIn("cannot read", err)
            with self.assertRaises(SystemExit) as cm, contextlib.redirect_stderr(io.StringIO()):
                convert_dsgn.main([src])
            self.assertEqual(cm.exception.code, 2)
            self.assertEqual(sorted(os.listdir(d)), ["cfg.json", "ckpt.tar", "out.safetensors"])  # no temp files


class TestTinyForward(unittest.TestCase):
    def test_shapes(self):
        cfg = main_preset("tiny")
        torch.manual_seed(0)
        m = MainNet(cfg).eval()
        g = torch.Generator().manual_seed(1)
        left = torch.randn(1, 3, 128, 416, generator=g)
        right = torch.roll(left, -6, dims=3)
        with torch.no_grad():
            out = m(left, right, torch.from_numpy(P2_TINY[None]), torch.tensor([128.0]))
        want = OrderedDict(feat_stereo_left=[1, 16, 32, 104], feat_stereo_right=[1, 16, 32, 104],
                           feat_sem=[1, 16, 32, 104], psv0=[1, 32, 16, 32, 104], cost=[1, 1, 16, 32, 104],
                           depth_prob=[1, 64, 128, 416], depth=[1, 128, 416], gv_raw=[1, 49, 64, 8, 64],
                           gv=[1, 32, 64, 8, 64], bev=[1, 64, 64, 64], bbox_cls=[1, 4, 64, 64],
                           bbox_reg=[1, 10, 64, 64], bbox_centerness=[1, 4, 64, 64])
        self.assertEqual(list(out), list(STAGES))
        for k, s in want.items():
            self.assertEqual(list(out[k].shape), s, k)
            self.assertTrue(torch.isfinite(out[k]).all(), k)
        np.testing.assert_allclose(out["depth_prob"].sum(1).numpy(), 1.0, rtol=1e-5)
        d = out["depth"]
        self.assertTrue(float(d.min()) >= 2.0 - 1e-4 and float(d.max()) <= 33.5 + 1e-4)


class TestFixtureCase(unittest.TestCase):
    def test_m_tiny_reload_reproduces(self):
        """The m_tiny weight file + stored inputs reproduce the stored stages (within float32 rounding) and the boxes
        post-processed from the stored heads (exactly: what the engine checks)."""
        from snvc_ref import main_fixtures as mf
        from snvc_ref import safetensors_io as st
        with tempfile.TemporaryDirectory() as d:
            wpath, spath = mf.write_case("m_tiny", d)
            cfg, model = load_main_weights(wpath)
            t, meta = st.load(spath)
        self.assertEqual(MainConfig.from_json(meta["snvc_config"]), cfg)
        self.assertEqual(list(t)[:9], list(mf.INPUTS))
        self.assertEqual(list(t)[9:], list(STAGES) + list(mf.OUTPUTS))
        g, v3, v2 = world_grid(cfg, t["P2"][0].astype(np.float64))
        np.testing.assert_array_equal(g, t["grid"][0])
        np.testing.assert_array_equal(v3.astype(np.float32), t["valid3"][0])
        with torch.no_grad():
            out = model(torch.from_numpy(t["left"]), torch.from_numpy(t["right"]),
                        torch.from_numpy(t["P2"]).double(), torch.from_numpy(t["fub"]).double())
        # the stored stages are float64 results rounded to float32 (main_fixtures.make_case); this is a float32
        # forward, so the bound is the engine's parity bound, 1e-4 relative norm error (measured: 1.2e-6 at
        # feat_stereo_left growing to 1.0e-5 at bbox_reg, AVX2 CPU)
        for k in STAGES:
            ref = t[k].astype(np.float64)
            err = np.linalg.norm(out[k].numpy() - ref) / max(np.linalg.norm(ref), 1e-30)
            self.assertLess(err, 1e-4, k)
        dets = pp.postprocess(cfg, t["bbox_cls"][0], t["bbox_reg"][0], t["P2"][0],
                              tuple(int(v) for v in t["orig_hw"][0]), float(t["crop_y0"][0]))
        b, b2 = pp.boxes_array(dets)
        np.testing.assert_array_equal(b, t["boxes"])
        np.testing.assert_array_equal(b2, t["boxes2d"])
        self.assertGreaterEqual(len(b), 5)


if __name__ == "__main__":
    unittest.main()
