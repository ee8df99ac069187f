"""tools/snvc_train and tools/train_va.py: training inputs are the inference construction, targets decode to the ground
truth, occupancy labels sit where the LiDAR points are, and training is deterministic and resumable."""
import json
import math
import os
import subprocess
import sys
import tempfile
import types
import unittest

import cv2
import numpy as np

import snvc_ref_geometry as geo
from snvc_ref.config import preset
from snvc_ref import safetensors_io as st
from snvc_train import sample as S

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIXTURES = os.path.join(REPO, "tests", "geometry", "fixtures")
SAMPLE = os.path.join(REPO, "tests", "data", "sample")
TRAIN = os.path.join(REPO, "tools", "train_va.py")
PROPOSALS = os.path.join(REPO, "tools", "make_proposals.py")


def tiny():
    return preset("tiny").to_dict()


class TestInputsAreTheInferenceConstruction(unittest.TestCase):
    def test_grids_and_crops_match_the_fixtures_the_cpp_geometry_is_tested_against(self):
        # tests/geometry checks engine/geometry against these very numbers; here the training path must reproduce them.
        with open(os.path.join(FIXTURES, "geometry.json")) as f:
            fx = json.load(f)
        img = cv2.cvtColor(cv2.imread(os.path.join(FIXTURES, "crop_source.png")), cv2.COLOR_BGR2RGB)
        calib = dict(P2=np.array(fx["P2"]), P3=np.array(fx["P3"]))
        worst = 0.0
        for case in fx["cases"]:
            cfg = dict(fx["configs"][case["config"]], img_mean=[0.485, 0.456, 0.406], img_std=[0.229, 0.224, 0.225])
            lc, rc, lg, rg = S.network_inputs(case["box"], cfg, img, img, calib)
            for got, view in ((lg, case["views"][0]), (rg, case["views"][1])):
                worst = max(worst, float(np.abs(got - np.array(view["grid"])).max()))
            want = geo.normalise(cv2.warpAffine(img, np.array(case["views"][0]["affine"]), (cfg["crop"],) * 2,
                                                flags=cv2.INTER_LINEAR), cfg["img_mean"], cfg["img_std"])
            np.testing.assert_allclose(lc, want, atol=1e-6)
        self.assertLess(worst, 2e-6)  # float32 grids vs 8-decimal fixtures


class TestTargets(unittest.TestCase):
    def setUp(self):
        self.cfg = tiny()
        self.gt = dict(h=1.5, w=1.6, l=3.9, x=2.0, y=1.6, z=15.0, ry=0.4)

    def test_ideal_targets_decode_to_the_ground_truth(self):
        rng = np.random.default_rng(3)
        noise = dict(S.DEFAULT_NOISE, h=0.0, w=0.0, l=0.0)
        checked = 0
        while checked < 20:
            prop = S.perturb(self.gt, noise, rng)
            ncf, q, loc = S.part_targets(self.gt, prop, self.cfg, 9, 1)
            (x0, x1), (z0, z1) = self.cfg["x_range"], self.cfg["z_range"]
            if loc[:, 0].min() < x0 or loc[:, 0].max() > x1 or loc[:, 1].min() < z0 or loc[:, 1].max() > z1:
                continue  # a part outside the RoI: its target is clamped to the grid's edge
            checked += 1
            r = geo.refine(prop, self.cfg, ncf, q)
            self.assertTrue(r["kept"])
            self.assertAlmostEqual(r["x"], self.gt["x"], delta=1e-5)
            self.assertAlmostEqual(r["z"], self.gt["z"], delta=1e-5)
            self.assertAlmostEqual(geo.wrap_pi(r["ry"] - self.gt["ry"]), 0.0, delta=1e-5)

    def test_heatmap_peak_is_the_nearest_cell(self):
        prop = dict(self.gt, x=self.gt["x"] + 0.21, z=self.gt["z"] - 0.13, ry=self.gt["ry"] + 0.05)
        ncf, q, loc = S.part_targets(self.gt, prop, self.cfg, 9, 1)
        dx, _, dz = S.spacing(self.cfg)
        for p in range(9):
            k, j = np.unravel_index(np.argmax(ncf[p]), ncf[p].shape)
            self.assertEqual(ncf[p, k, j], 1.0)
            self.assertLessEqual(abs(self.cfg["x_range"][0] + j * dx - loc[p, 0]), dx / 2 + 1e-9)
            self.assertLessEqual(abs(self.cfg["z_range"][0] + k * dz - loc[p, 1]), dz / 2 + 1e-9)
            self.assertAlmostEqual(float(ncf[p, k, j + 1]), math.exp(-0.5), places=6)

    def test_occupancy_labels(self):
        cfg = self.cfg
        centre = geo.roi_centre(self.gt)
        inside = np.array([centre, centre + [0.3, 0.2, -0.4]])
        outside = np.array([centre + [0.0, 0.0, 2.6]])       # beyond the box but inside the RoI
        occ = S.occupancy_target(self.gt, self.gt, cfg, np.concatenate([inside, outside]))
        # Voxels are indexed from the grid's own centre: the box centre lands in the middle voxel (the official
        # code indexed from the crop cuboid's centre, ~8 cells lower, docs/spec/va_model.md §5.3).
        dx, dy, dz = S.spacing(cfg)
        for p in inside:
            loc = (p - centre) @ geo.roi_basis(self.gt["ry"])
            i = int(round((loc[1] - cfg["y_range"][0]) / dy))
            j = int(round((loc[0] - cfg["x_range"][0]) / dx))
            k = int(round((loc[2] - cfg["z_range"][0]) / dz))
            self.assertEqual(occ[i, j, k], 1)
        self.assertEqual(int((occ == 1).sum()), 2)
        gp = geo.grid_points(self.gt, cfg)
        flat = occ.reshape(-1)
        self.assertTrue(np.all(flat[~S.inside_box(gp, self.gt)] == 0))
        self.assertTrue(np.all(np.isin(flat[S.inside_box(gp, self.gt)], (-1, 1))))

    def test_silhouette_labels_follow_the_nearest_point_of_each_feature_pixel(self):
        cfg = self.cfg
        P = np.array([[700.0, 0, 600, 0], [0, 700, 180, 0], [0, 0, 1, 0]])
        M = geo.view_geometry(self.gt, cfg, P)["affine"]
        centre = geo.roi_centre(self.gt)

        def pixel(p):
            xc, _ = geo.crop_pixels(P, M, p[None])
            return int(xc[0, 1] // S.FEATURE_STRIDE), int(xc[0, 0] // S.FEATURE_STRIDE)

        inside = centre + [0.2, 0.1, 0.3]
        occluder = inside * 0.8                      # on the same ray, nearer, outside the box
        alone = centre + [-0.5, -0.3, 0.0]
        m = S.mask_target(self.gt, P, M, cfg, np.array([inside, occluder, alone]))
        n = cfg["crop"] // S.FEATURE_STRIDE
        self.assertEqual(m.shape, (n, n))
        self.assertEqual(pixel(inside), pixel(occluder))
        self.assertEqual(m[pixel(inside)], 0)
        self.assertEqual(m[pixel(alone)], 1)
        self.assertEqual(int((m >= 0).sum()), 2)     # every other pixel: no point, ignored
        m = S.mask_target(self.gt, P, M, cfg, np.array([inside]))
        self.assertEqual(m[pixel(inside)], 1)
        self.assertTrue(np.all(S.mask_target(self.gt, P, M, cfg, np.zeros((0, 3))) == -1))


class TestSamples(unittest.TestCase):
    def test_a_sample_depends_only_on_seed_and_number(self):
        from snvc_train.kitti import read_split
        root = os.path.join(SAMPLE, "training")
        db = S.InstanceDB(root, read_split(os.path.join(SAMPLE, "ImageSets", "train.txt")))
        cfg = preset("tiny")
        a = S.SampleBuilder(db, cfg, S.DEFAULT_NOISE, 5).build(17)
        b = S.SampleBuilder(db, cfg, S.DEFAULT_NOISE, 5).build(17)
        c = S.SampleBuilder(db, cfg, S.DEFAULT_NOISE, 6).build(17)
        for k in a:
            np.testing.assert_array_equal(a[k], b[k])
        self.assertFalse(np.array_equal(a["proposal"], c["proposal"]))
        self.assertEqual(a["occ"].shape, tuple(cfg.grid))
        self.assertGreater(int((a["occ"] == 1).sum()), 0)  # the sample has LiDAR points on its cars

    def test_fixed_samples_cycle_through_the_same_proposals(self):
        from snvc_train.kitti import read_split
        from snvc_train.trainer import SampleDataset
        root = os.path.join(SAMPLE, "training")
        db = S.InstanceDB(root, read_split(os.path.join(SAMPLE, "ImageSets", "train.txt")))
        ds = SampleDataset(S.SampleBuilder(db, preset("tiny"), S.DEFAULT_NOISE, 5), cycle=3)
        np.testing.assert_array_equal(ds[7]["proposal"], ds[1]["proposal"])     # 7 % 3 == 1
        self.assertFalse(np.array_equal(ds[1]["proposal"], ds[2]["proposal"]))


class TestCoordinatePrior(unittest.TestCase):
    def test_the_head_starts_at_the_proposal_s_own_parts(self):
        import torch
        from snvc_ref.model import VernierScale
        from snvc_train.trainer import init_coordinate_prior, kaiming_init
        cfg = preset("tiny").replace(model="snvc-vs").validate()      # V-S: the same head, no HRNet to run
        db = types.SimpleNamespace(items=[("0", dict(h=1.5, w=1.6, l=3.9)), ("1", dict(h=1.5, w=1.8, l=4.3))])
        torch.manual_seed(0)
        model = VernierScale(cfg)
        kaiming_init(model)
        init_coordinate_prior(model, cfg, db)
        box = dict(h=1.5, w=1.7, l=4.1, x=0.0, y=1.6, z=15.0, ry=0.0)
        _, q, _ = S.part_targets(box, box, cfg.to_dict(), 9, 1)
        with torch.no_grad():
            out = model.eval().forward_voxel(torch.randn(2, cfg.voxel_channels(), *cfg.grid))["coordinates"]
        np.testing.assert_allclose(out.numpy(), np.stack([q, q]), atol=0.02)


def run_train_tool(*args, iters=3, bn_batches=2):
    """tools/train_va.py on the bundled sample, a few iterations of batch 2 (also used by test_vs_sampling)."""
    return subprocess.run([sys.executable, TRAIN, "--data", SAMPLE, "--iters", str(iters), "--batch", "2",
                           "--warmup", "1", "--val-samples", "2", "--workers", "0", "--threads", "2",
                           "--log-every", "1", "--bn-batches", str(bn_batches), *args], capture_output=True, text=True)


class TestTrainingRun(unittest.TestCase):
    def run_tool(self, *args):
        return run_train_tool(*args)

    def test_deterministic_and_resumable(self):
        with tempfile.TemporaryDirectory() as d:
            a, b = os.path.join(d, "a"), os.path.join(d, "b")
            r = self.run_tool("--out", a)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("it 3/3", r.stdout)
            self.assertIn("BatchNorm statistics recalibrated over 2 batches", r.stdout)
            # Stop after the first iteration, then continue: the same weights as the straight run.
            r = self.run_tool("--out", b, "--max-minutes", "0.00001")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("continue with --resume", r.stdout)
            r = self.run_tool("--out", b)
            self.assertEqual(r.returncode, 1)
            self.assertIn("--resume", r.stderr)
            r = self.run_tool("--out", b, "--resume")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("resumed", r.stdout)
            r = self.run_tool("--out", b, "--resume", "--lr", "0.5")
            self.assertEqual(r.returncode, 1)
            self.assertIn("different settings (lr)", r.stderr)
            ta, ma = st.load(os.path.join(a, "model.safetensors"))
            tb, mb = st.load(os.path.join(b, "model.safetensors"))
            self.assertEqual(list(ta), list(tb))
            for k in ta:
                np.testing.assert_array_equal(ta[k], tb[k], err_msg=k)
            self.assertEqual(json.loads(ma["snvc_training"])["iterations"], 3)
            cfg, _ = st.load_weights(os.path.join(a, "model.safetensors"))  # strict names and shapes
            self.assertEqual(cfg.preset, "tiny")

    def test_silhouette_probe_trains_resumes_and_is_not_exported(self):
        with tempfile.TemporaryDirectory() as d:
            a, b = os.path.join(d, "a"), os.path.join(d, "b")
            r = self.run_tool("--out", a, "--w-mask", "1")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertRegex(r.stdout, r"it 1/3 .*mask \d+\.\d+")
            r = self.run_tool("--out", b, "--w-mask", "1", "--max-minutes", "0.00001")
            self.assertEqual(r.returncode, 0, r.stderr)
            r = self.run_tool("--out", b, "--w-mask", "1", "--resume")
            self.assertEqual(r.returncode, 0, r.stderr)
            ta, ma = st.load(os.path.join(a, "model.safetensors"))
            tb, _ = st.load(os.path.join(b, "model.safetensors"))
            for k in ta:
                np.testing.assert_array_equal(ta[k], tb[k], err_msg=k)
            self.assertEqual(json.loads(ma["snvc_training"])["mask_weight"], 1.0)
            st.load_weights(os.path.join(a, "model.safetensors"))   # the probe is not in the weight file
            r = self.run_tool("--out", b, "--resume")
            self.assertEqual(r.returncode, 1)
            self.assertIn("different settings (mask_weight)", r.stderr)
        r = self.run_tool("--out", os.path.join(REPO, "build", "never"), "--w-mask", "-1")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--w-mask must be >= 0", r.stderr)

    def test_frozen_batchnorm_keeps_its_statistics_while_training(self):
        import torch
        from snvc_ref.model import VernierScale
        from snvc_train.trainer import set_train_mode
        torch.manual_seed(0)
        m = VernierScale(preset("tiny"))
        before = {k: v.clone() for k, v in m.state_dict().items() if "running" in k}
        set_train_mode(m, freeze_bn=True)
        self.assertTrue(m.training)
        x = torch.randn(1, 3, 128, 128)
        g = torch.rand(1, 16 * 32 * 48, 2) * 2 - 1
        m(x, x, g, g)["coordinates"].sum().backward()
        after = {k: v for k, v in m.state_dict().items() if "running" in k}
        for k in before:
            self.assertTrue(torch.equal(before[k], after[k]), k)
        self.assertIsNotNone(m.feat_net.conv1.weight.grad)
        set_train_mode(m, freeze_bn=False)
        m(x, x, g, g)
        self.assertFalse(torch.equal(before["conv1.0.1.running_mean"], m.state_dict()["conv1.0.1.running_mean"]))

    def test_batch_renorm_trains_what_inference_computes(self):
        import torch
        from snvc_train.trainer import use_batch_renorm
        torch.manual_seed(1)
        net = torch.nn.Sequential(torch.nn.Conv3d(3, 4, 1), torch.nn.BatchNorm3d(4))
        use_batch_renorm(net)
        bn = net[1]
        bn.weight.data.uniform_(0.5, 2.0)
        bn.bias.data.uniform_(-1, 1)
        x = torch.randn(2, 3, 4, 5, 6) * 3 + 1
        with torch.no_grad():
            var, mu = torch.var_mean(net[0](x), [0, 2, 3, 4], unbiased=False)
            bn.running_mean.copy_(mu)
            bn.running_var.copy_(var)
        net.eval()
        want = net(x).detach()
        net.train()
        got = net(x)
        torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-5)
        got.square().sum().backward()          # gradients flow through the batch statistics
        self.assertGreater(float(net[0].weight.grad.abs().sum()), 0.0)
        # Far from the running statistics, r and d are clipped: the output is not the inference one.
        with torch.no_grad():
            bn.running_var.fill_(1e-4)
        self.assertFalse(torch.allclose(net(x), want, atol=1e-3))

    def test_bad_data_is_a_clear_error(self):
        with tempfile.TemporaryDirectory() as d:
            r = subprocess.run([sys.executable, TRAIN, "--data", d, "--out", os.path.join(d, "run")],
                               capture_output=True, text=True)
            self.assertEqual(r.returncode, 1)
            self.assertIn(os.path.join(d, "ImageSets", "train.txt"), r.stderr)


class TestDepthNoise(unittest.TestCase):
    def test_x_and_z_sigmas_grow_with_depth_squared_up_to_the_cap(self):
        noise = dict(S.DEFAULT_NOISE, x=0.1, z=0.2, ry_deg=0.0, depth_q=0.005)
        for z, want in ((4.0, 1.08), (20.0, 3.0), (40.0, S.DEPTH_SCALE_CAP)):  # 1 + 0.005 z^2, capped at 6
            gt = dict(h=1.5, w=1.6, l=3.9, x=1.0, y=1.6, z=z, ry=0.4)
            rng = np.random.default_rng(5)
            d = np.array([[p["x"] - gt["x"], p["z"] - gt["z"], p["h"] - gt["h"]]
                          for p in (S.perturb(gt, noise, rng) for _ in range(4000))])
            sx, sz, sh = d.std(axis=0)
            self.assertAlmostEqual(sx / (0.1 * want), 1.0, delta=0.05)  # 4000 draws: the std within ~2.2%
            self.assertAlmostEqual(sz / (0.2 * want), 1.0, delta=0.05)
            self.assertAlmostEqual(sh / 0.05, 1.0, delta=0.05)          # sizes do not grow
        gt = dict(h=1.5, w=1.6, l=3.9, x=1.0, y=1.6, z=30.0, ry=0.4)
        plain = dict(S.DEFAULT_NOISE)
        a, b = S.perturb(gt, plain, np.random.default_rng(1)), S.perturb(gt, dict(plain, depth_q=0.0),
                                                                          np.random.default_rng(1))
        self.assertEqual(a, b)  # without depth_q the draws are the former ones


class TestProposals(unittest.TestCase):
    def test_one_noisy_proposal_per_car_deterministic(self):
        with tempfile.TemporaryDirectory() as d:
            args = [sys.executable, PROPOSALS, "--data", os.path.join(SAMPLE, "training"), "--split",
                    os.path.join(SAMPLE, "ImageSets", "val.txt"), "--seed", "4"]
            for name in ("a", "b"):
                subprocess.run(args + ["--out", os.path.join(d, name)], check=True, capture_output=True)
            from snvc_train.kitti import read_labels, read_split
            for fid in read_split(os.path.join(SAMPLE, "ImageSets", "val.txt")):
                with open(os.path.join(d, "a", fid + ".txt")) as f, open(os.path.join(d, "b", fid + ".txt")) as g:
                    self.assertEqual(f.read(), g.read())
                gts = [b for b in read_labels(os.path.join(SAMPLE, "training", "label_2", fid + ".txt"))
                       if b["type"] == "Car"]
                props = read_labels(os.path.join(d, "a", fid + ".txt"))
                self.assertEqual(len(gts), len(props))
                for g_, p in zip(gts, props):
                    self.assertEqual(p["y"], round(g_["y"], 6))           # sigma_y = 0
                    self.assertLess(math.hypot(p["x"] - g_["x"], p["z"] - g_["z"]), 2.0)
                    self.assertIn("score", p)


if __name__ == "__main__":
    unittest.main()
