"""The training tool of the main-scale network M (tools/train_m.py, tools/snvc_train/m_*.py): anchor assignment and
regression targets against hand-built cases, the depth targets, and a short run that stops, resumes and ends
with the same weights as a straight run."""
import math
import os
import tempfile
import types
import unittest

import numpy as np
import torch

from snvc_ref.main_config import main_preset
from snvc_train import m_losses, m_sample
from snvc_train.m_trainer import MainTrainer

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLE = os.path.join(REPO, "tests", "data", "sample")


def micro_config():
    """The tiny preset's widths on a small problem, for a training run of seconds."""
    return main_preset("tiny").replace(preset="custom", input_hw=[64, 208], image_scale=1.0 / 6,
                                       spp_kernels=[16, 8, 4, 2], depth_planes=32, depth_interval=1.0,
                                       depth_min_intervals=2, grid_x=[-16.0, 16.0], grid_y=[-1.0, 3.0],
                                       grid_z=[2.0, 34.0], voxel=[1.0, 1.0, 1.0]).validate()


class AnchorTargets(unittest.TestCase):
    def test_a_box_on_an_anchor(self):
        cfg = main_preset("tiny")                      # 0.5 m cells, 4 headings, car anchor 1.56 x 1.6 x 3.9
        anchors = m_sample.AnchorSet(cfg)
        xs, _, zs = cfg.voxel_centres()
        i, j = 20, 30
        h, w, l = cfg.anchor_sizes[0]
        box = dict(x=xs[j], y=cfg.anchor_y[0] + h / 2, z=zs[i], h=h, w=w, l=l, ry=0.0)
        labels, pos, tgt, ctr = anchors.assign([box], 0)
        k = math.floor(w * l / (0.5 * 0.5) / 4)      # 6 for a standard car (docs/spec/main_scale.md §13.2)
        self.assertEqual(k, 6)
        self.assertEqual(len(pos), k)
        self.assertEqual(labels.sum(), k)
        # The anchor under the box, heading 0, is the best one: distance 0, centerness 1.
        n = [q for q, p in enumerate(pos) if tuple(p) == (0, 0, i, j)]
        self.assertEqual(len(n), 1)
        self.assertAlmostEqual(float(ctr[n[0]]), 1.0, places=6)
        self.assertTrue(np.all(ctr <= 1.0) and np.all(ctr > 0))
        # Its target corners relative to the anchor point are the anchor's own corners: +-l/2, +-w/2, y +-h/2.
        t = tgt[n[0]]
        self.assertTrue(np.allclose(np.abs(t[:, 0]), l / 2) and np.allclose(np.abs(t[:, 2]), w / 2))
        self.assertTrue(np.allclose(t[:4, 1], h / 2) and np.allclose(t[4:, 1], -h / 2))
        # Heading 2 (pi) has the same footprint with the corners in the opposite order: far from 0 distance.
        self.assertFalse(any(tuple(p) == (0, 2, i, j) for p in pos))

    def test_nearer_box_wins_a_shared_anchor_and_far_boxes_get_none(self):
        cfg = main_preset("tiny")
        anchors = m_sample.AnchorSet(cfg)
        xs, _, zs = cfg.voxel_centres()
        a = dict(x=xs[30], y=1.6, z=zs[20], h=1.5, w=1.6, l=3.9, ry=0.0)
        b = dict(a, z=zs[20] - 0.25)                 # nearer by half a cell
        labels, pos, tgt, ctr = anchors.assign([a, b], 0)
        self.assertGreater(len(pos), 0)
        # Every positive regresses to one of the two boxes; the shared best anchor goes to the nearer one (b).
        best = [q for q, p in enumerate(pos) if tuple(p) == (0, 0, 20, 30)][0]
        zc = tgt[best][:, 2].mean() + zs[20]
        self.assertAlmostEqual(zc, b["z"], places=5)
        far = dict(a, z=200.0)
        self.assertEqual(len(anchors.assign([far], 0)[1]), 0)

    def test_ideal_regression_decodes_to_the_targets(self):
        cfg = main_preset("tiny")
        anchors = m_sample.AnchorSet(cfg)
        xs, _, zs = cfg.voxel_centres()
        box = dict(x=xs[30] + 0.2, y=1.7, z=zs[20] - 0.3, h=1.45, w=1.7, l=4.2, ry=0.3)
        _, pos, tgt, _ = anchors.assign([box], 0)
        c, a, i, j = torch.from_numpy(pos).T
        A = cfg.num_headings
        ah, aw, al = cfg.anchor_sizes[0]
        reg = torch.zeros(len(pos), 6 + A, dtype=torch.float64)
        for n in range(len(pos)):
            theta_a = 2 * math.pi * int(a[n]) / A
            delta = math.remainder(box["ry"] - theta_a, 2 * math.pi)
            self.assertLess(abs(delta), math.pi / A, "positives lie within their heading bin")
            reg[n, 0] = box["x"] - xs[int(j[n])]
            reg[n, 1] = box["y"] - box["h"] / 2 - cfg.anchor_y[0]
            reg[n, 2] = box["z"] - zs[int(i[n])]
            reg[n, 3:6] = torch.tensor([math.log(box["h"] / ah), math.log(box["w"] / aw), math.log(box["l"] / al)])
            reg[n, 6 + int(a[n])] = math.atanh(delta * A / math.pi)
        pred = m_losses.decode_corners(cfg, reg, c, a)
        self.assertLess(float((pred - torch.from_numpy(tgt).double()).abs().max()), 1e-5)


class DepthTargets(unittest.TestCase):
    def test_mapping_and_range(self):
        cfg = micro_config()                            # scale 1/6: network pixel (x, y) <- source (6x, 6y)
        depth = np.zeros((375, 1242))
        depth[60, 120] = 10.0                           # -> network (20, 10)
        depth[6, 6] = 40.0                              # beyond grid_z[1] = 34: ignored
        out = m_sample.depth_target(cfg, depth, 0)
        self.assertEqual(out.shape, (64, 208))
        self.assertEqual(out[10, 20], 10.0)
        self.assertEqual(out[1, 1], -1.0)
        self.assertEqual(out[63, 207], -1.0)            # padding (the scaled image is 62 x 207)
        self.assertEqual(int((out > 0).sum()), 1)

    def test_sparse_depth_keeps_the_nearest_point(self):
        P2 = np.array([[700.0, 0, 600, 0], [0, 700, 180, 0], [0, 0, 1, 0]])
        pts = np.array([[0.0, 0.0, 10.0], [0.0, 0.0, 20.0], [0.0, 0.0, 1.0]])   # same pixel; the last is too near
        d = m_sample.sparse_depth(pts, P2, 375, 1242)
        self.assertEqual(d[180, 600], 10.0)
        self.assertEqual(int((d > 0).sum()), 1)


class ShortRun(unittest.TestCase):
    def args(self, out, **kw):
        a = dict(data=SAMPLE, out=out, train_split="train", seed=3, batch=1, iters=2, lr=1e-3, warmup=1, workers=0,
                 threads=2, val_frames=0, val_every=0, log_every=1, checkpoint_minutes=100.0, max_minutes=0.0,
                 stop_at=0, resume=False, init=None, preset="micro")
        a.update(kw)
        return types.SimpleNamespace(**a)

    def test_stop_and_resume_equal_a_straight_run(self):
        cfg = micro_config()
        ids = ["000000", "000001"]
        logs = []
        with tempfile.TemporaryDirectory() as d:
            MainTrainer(self.args(os.path.join(d, "a")), cfg, ids, [], log=logs.append).run()
            MainTrainer(self.args(os.path.join(d, "b"), stop_at=1), cfg, ids, [], log=logs.append).run()
            MainTrainer(self.args(os.path.join(d, "b"), resume=True), cfg, ids, [], log=logs.append).run()
            sa = torch.load(os.path.join(d, "a", "checkpoint.pt"))["model"]
            sb = torch.load(os.path.join(d, "b", "checkpoint.pt"))["model"]
            for k in sa:
                self.assertTrue(torch.equal(sa[k], sb[k]), k)
            self.assertTrue(os.path.exists(os.path.join(d, "a", "model.safetensors")))
        self.assertTrue(any("positives" in m for m in logs))

    def test_init_starts_from_another_run_and_refuses_another_config(self):
        cfg = micro_config()
        ids = ["000000", "000001"]
        with tempfile.TemporaryDirectory() as d:
            MainTrainer(self.args(os.path.join(d, "a"), iters=1), cfg, ids, [], log=lambda m: None).run()
            for src in ("model.safetensors", "checkpoint.pt"):
                init = os.path.join(d, "a", src)
                # lr 0: Adam moves nothing, so the new run's convolution weights are the init's exactly
                out = os.path.join(d, "from_" + src)
                MainTrainer(self.args(out, iters=1, lr=0.0, init=init), cfg, ids, [], log=lambda m: None).run()
                sa = torch.load(os.path.join(d, "a", "checkpoint.pt"))["model"]
                sb = torch.load(os.path.join(out, "checkpoint.pt"))["model"]
                conv = [k for k in sa if k.endswith(".weight") and sa[k].dim() >= 4]
                self.assertTrue(conv)
                for k in conv:
                    self.assertTrue(torch.equal(sa[k], sb[k]), (src, k))
                other = micro_config().replace(depth_interval=0.5).validate()
                with self.assertRaisesRegex(ValueError, "config differs"):
                    MainTrainer(self.args(os.path.join(d, "bad_" + src), init=init), other, ids, [],
                                log=lambda m: None).run()


if __name__ == "__main__":
    unittest.main()
