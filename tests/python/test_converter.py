"""convert_official.py on official-format checkpoints written by our reference (paper config, BN and GN)."""
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch

from snvc_ref import official
from snvc_ref import safetensors_io as st
from snvc_ref import testing
from snvc_ref.config import preset

TOOLS = os.path.dirname(os.path.abspath(official.__file__)).rsplit(os.sep, 1)[0]
sys.path.insert(0, TOOLS)
import convert_official  # noqa: E402


def run_cli(*args):
    env = dict(os.environ, PYTHONPATH=TOOLS)
    return subprocess.run([sys.executable, os.path.join(TOOLS, "convert_official.py"), *args], env=env,
                          capture_output=True, text=True)


class TestConverter(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.d = cls.tmp.name
        cls.sd = {}
        for norm in ("bn", "gn"):
            cfg = preset("paper").replace(norm=norm)
            ck = os.path.join(cls.d, f"epoch_80_{norm}.tar")
            cls.sd[norm] = testing.random_official_checkpoint(cfg, ck, seed=3 if norm == "bn" else 4)
            with open(os.path.join(cls.d, f"save_config_{norm}.py"), "w") as f:
                f.write(testing.official_save_config(cfg))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def p(self, name):
        return os.path.join(self.d, name)

    def test_cli_round_trip_bn_gn(self):
        for norm, n_tensors in (("bn", 1759), ("gn", 1697)):
            out = self.p(f"va_{norm}.safetensors")
            r = run_cli("--checkpoint", self.p(f"epoch_80_{norm}.tar"), "--config", self.p(f"save_config_{norm}.py"),
                        "--out", out)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("wrote", r.stdout)
            tensors, meta = st.load(out)
            self.assertEqual(len(tensors), n_tensors)
            cfg = st.read_config(meta)
            self.assertEqual(cfg.norm, norm)
            self.assertEqual(cfg.replace(preset="paper"), preset("paper").replace(norm=norm))
            self.assertEqual(cfg.preset, "paper" if norm == "bn" else "custom")
            sd = self.sd[norm]
            for k, v in sd.items():
                if k.endswith("num_batches_tracked"):
                    self.assertNotIn(k, tensors)
                else:
                    np.testing.assert_array_equal(tensors[k], v.numpy(), err_msg=k)
            self.assertEqual(("conv1.0.1.running_mean" in tensors), norm == "bn")
            # and the reference loads it strictly
            _, model = st.load_weights(out)
            self.assertTrue(torch.equal(model.state_dict()["coord_head.5.bias"], sd["coord_head.5.bias"]))

    def convert_fails(self, regex, ckpt=None, config=None, out="fail.safetensors"):
        ckpt = ckpt or self.p("epoch_80_bn.tar")
        config = config or self.p("save_config_bn.py")
        with self.assertRaisesRegex(official.ConvertError, regex):
            convert_official.convert(ckpt, config, self.p(out), log=lambda *_: None)
        self.assertFalse(os.path.exists(self.p(out)))

    def write(self, name, text):
        with open(self.p(name), "w") as f:
            f.write(text)
        return self.p(name)

    def test_config_mismatches(self):
        cfg = preset("paper")
        self.convert_fails("cfg.gn = True but the checkpoint has BatchNorm",
                           config=self.write("c1.py", testing.official_save_config(cfg, gn=True)))
        self.convert_fails(r"conv5.0.0.weight has shape \[64, 256, 3, 3\], the config needs \[64, 128, 3, 3\]",
                           config=self.write("c2.py", testing.official_save_config(cfg.replace(grid=[16, 128, 192]))))
        self.convert_fails("not square", config=self.write("c3.py", testing.official_save_config(cfg) +
                                                           "cfg.resolution = [512, 256]\n"))
        self.convert_fails("optional head 'bbox_head'", config=self.write(
            "c4.py", testing.official_save_config(cfg, use_bbox_head=True)))
        self.convert_fails("vernier_type 'BEV_type2'", config=self.write(
            "c5.py", testing.official_save_config(cfg, vernier_type="BEV_type2")))
        self.convert_fails("HRNet width 48 in the config, 32 in the checkpoint", config=self.write(
            "c6.py", testing.official_save_config(cfg.replace(hrnet_width=48))))
        self.convert_fails("cfg.grid_range is missing", config=self.write(
            "c7.py", testing.official_save_config(cfg) + "del cfg['grid_range']\n"))
        self.convert_fails("executing the config failed: SyntaxError", config=self.write("c8.py", "cfg = {\n"))
        self.convert_fails("defines no 'cfg'", config=self.write("c9.py", "x = 1\n"))
        self.convert_fails("cannot run on snvc: .*N_l = 24 must be a positive multiple of 16", config=self.write(
            "c10.py", testing.official_save_config(cfg.replace(grid=[32, 16, 24]))))

    def test_bad_checkpoints(self):
        self.convert_fails("does not exist", ckpt=self.p("nope.tar"))
        garbage = self.write("garbage.tar", "not a checkpoint")
        self.convert_fails("not a readable PyTorch checkpoint", ckpt=garbage)
        torch.save({"epoch": 1, "optimizer": {}}, self.p("nosd.tar"))
        self.convert_fails("no 'state_dict'", ckpt=self.p("nosd.tar"))
        cfg = preset("paper")
        testing.random_official_checkpoint(cfg, self.p("part.tar"), with_easydict=False,
                                           extra_state={"part_reg_head.0.weight": torch.zeros(3)})
        self.convert_fails("optional head 'part_reg_head'", ckpt=self.p("part.tar"))
        sd = dict(self.sd["bn"])
        del sd["hm1.conv3.0.1.running_var"]
        sd["hm1.extra.weight"] = torch.zeros(1)
        torch.save({"state_dict": sd}, self.p("broken.tar"))
        self.convert_fails("1 missing tensor.*hm1.conv3.0.1.running_var.*unexpected tensor.*hm1.extra.weight",
                           ckpt=self.p("broken.tar"))

    def test_cli_errors_and_existing_output_kept(self):
        out = self.p("keep.safetensors")
        st.save(out, {"x": np.zeros(1, np.float32)})
        r = run_cli("--checkpoint", self.p("nope.tar"), "--config", self.p("save_config_bn.py"), "--out", out)
        self.assertEqual(r.returncode, 1)
        self.assertIn("convert_official: error: checkpoint", r.stderr)
        self.assertEqual(list(st.load(out)[0]), ["x"])
        self.assertEqual(run_cli("--checkpoint", "x").returncode, 2)
        self.assertFalse([f for f in os.listdir(self.d) if f.startswith(".tmp-")])

    def test_module_prefix_and_bare_state_dict(self):
        sd = {"module." + k: v for k, v in self.sd["bn"].items()}
        torch.save(sd, self.p("dp.tar"))
        cfg = convert_official.convert(self.p("dp.tar"), self.p("save_config_bn.py"), self.p("dp.safetensors"),
                                       log=lambda *_: None)
        self.assertEqual(cfg.norm, "bn")

    def test_checkpoint_built_from_spec_key_list(self):
        """A checkpoint made only from the spec's key list (no use of our model): converts, values preserved."""
        from test_model_keys import read_tsv
        g = torch.Generator().manual_seed(9)
        sd = {}
        for k, shape in read_tsv("gn").items():
            sd[k] = torch.tensor(5) if k.endswith("num_batches_tracked") else torch.randn(shape, generator=g)
        torch.save({"state_dict": sd, "epoch": 80}, self.p("spec_gn.tar"))
        out = self.p("spec_gn.safetensors")
        cfg = convert_official.convert(self.p("spec_gn.tar"), self.p("save_config_gn.py"), out, log=lambda *_: None)
        self.assertEqual(cfg.norm, "gn")
        tensors, _ = st.load(out)
        self.assertEqual(set(tensors), {k for k in sd if not k.endswith("num_batches_tracked")})
        np.testing.assert_array_equal(tensors["hg_conv3d.conv12.0.weight"], sd["hg_conv3d.conv12.0.weight"].numpy())

    def test_easydict_stand_in(self):
        e = official.EasyDict({"a": {"b": 1}, "c": [{"d": 2}]})
        self.assertEqual(e.a.b, 1)
        self.assertEqual(e.c[0].d, 2)
        e.x = 3
        self.assertEqual(e["x"], 3)


if __name__ == "__main__":
    unittest.main()
