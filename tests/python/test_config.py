"""Config schema (same JSON as include/snvc/model/config.hpp), presets, validation messages."""
import json
import unittest

from snvc_ref.config import Config, ConfigError, KEYS, preset


class TestPresets(unittest.TestCase):
    def test_paper(self):
        c = preset("paper")
        self.assertEqual((c.crop, c.grid, c.hrnet_width, c.dim, c.hrnet_modules, c.hrnet_blocks, c.norm),
                         (512, [32, 128, 192], 32, 32, [1, 4, 3], 4, "bn"))
        self.assertEqual(c.bev_channels(), 256)
        self.assertEqual(c.coord_blocks(), 4)
        self.assertEqual(c.voxel_channels(), 64)
        self.assertEqual(c.feat_size(), 128)

    def test_tiny(self):
        c = preset("tiny")
        self.assertEqual((c.crop, c.grid, c.hrnet_width, c.dim, c.norm), (128, [16, 32, 48], 16, 16, "bn"))
        self.assertEqual(c.bev_channels(), 64)
        self.assertEqual(c.coord_blocks(), 2)

    def test_mid(self):
        self.assertEqual(preset("paper").replace(grid=[16, 64, 96]).validate().coord_blocks(), 3)

    def test_unknown_preset(self):
        with self.assertRaisesRegex(ConfigError, "unknown preset"):
            preset("huge")


class TestJson(unittest.TestCase):
    def test_round_trip_and_schema(self):
        for name in ("paper", "tiny"):
            c = preset(name)
            d = json.loads(c.to_json())
            self.assertEqual(list(d), list(KEYS))
            self.assertEqual(Config.from_json(c.to_json()), c)

    def test_header_example(self):
        # The example in include/snvc/model/config.hpp.
        text = ('{"model": "snvc-va", "preset": "tiny", "crop": 128, "grid": [16, 32, 48], '
                '"x_range": [-1.905, 1.905], "y_range": [-1.55, 1.55], "z_range": [-2.865, 2.865], '
                '"grid_range": [3.1, 3.81, 5.73], "dim": 16, "hrnet_width": 16, "hrnet_modules": [1, 4, 3], '
                '"hrnet_blocks": 4, "norm": "bn", "gn_groups": 32, "num_parts": 9, '
                '"img_mean": [0.485, 0.456, 0.406], "img_std": [0.229, 0.224, 0.225]}')
        self.assertEqual(Config.from_json(text), preset("tiny"))

    def test_missing_unknown_bad(self):
        d = preset("tiny").to_dict()
        del d["dim"]
        with self.assertRaisesRegex(ConfigError, "missing key.*dim"):
            Config.from_dict(d, "f.safetensors")
        d = preset("tiny").to_dict()
        d["depth"] = 3
        with self.assertRaisesRegex(ConfigError, "unknown key.*depth"):
            Config.from_dict(d)
        with self.assertRaisesRegex(ConfigError, "invalid JSON"):
            Config.from_json("{")
        with self.assertRaisesRegex(ConfigError, "JSON object"):
            Config.from_json("[1]")
        with self.assertRaisesRegex(ConfigError, r"\(where\.json\)"):
            Config.from_json(json.dumps(dict(preset("tiny").to_dict(), crop=100)), "where.json")


class TestValidation(unittest.TestCase):
    def bad(self, regex, **kw):
        with self.assertRaisesRegex(ConfigError, regex):
            preset("tiny").replace(**kw).validate()

    def test_grid(self):
        self.bad("N_h = 8 must be a positive multiple of 16", grid=[8, 32, 48])
        self.bad("N_l = 40 must be a positive multiple of 16", grid=[16, 32, 40])
        self.bad("N_w = 16 must be > 16", grid=[16, 16, 48])
        self.bad("N_w:N_l must be 2:3", grid=[16, 32, 64])
        self.bad("N_l = 144 must be 192", grid=[16, 96, 144])
        self.bad("list of 3 integers", grid=[16, 32])
        self.bad("list of 3 integers", grid=[16, 32.0, 48])
        preset("tiny").replace(grid=[32, 256, 384]).validate()   # 5 stride-2 blocks, ends at 6x4

    def test_scalars(self):
        self.bad("crop 100 must be divisible by 32", crop=100)
        self.bad("'crop' must be a positive integer", crop=0)
        self.bad("'dim' must be a positive integer", dim=True)
        self.bad("'hrnet_width' must be a positive integer", hrnet_width=-16)
        self.bad("'norm' must be 'bn' or 'gn'", norm="in")
        self.bad("'model' must be one of snvc-va, snvc-vs", model="dsgn")
        self.bad("num_parts 10 must be <= 9", num_parts=10)
        self.bad("'hrnet_modules'", hrnet_modules=[1, 0, 3])

    def test_ranges(self):
        self.bad("'x_range'.*min < max", x_range=[1.0, -1.0])
        self.bad("'y_range' must be a list of 2 finite numbers", y_range=[0, float("nan")])
        self.bad("'grid_range'.*positive", grid_range=[3.1, 0, 5.7])
        self.bad("'img_std'.*positive", img_std=[0.2, 0.0, 0.2])
        self.bad("'img_mean' must be a list of 3", img_mean=[0.5])

    def test_gn(self):
        self.bad("gn_groups 32: dim = 16 is not divisible", norm="gn")
        self.bad("gn_groups 48: .* not divisible", norm="gn", dim=48, gn_groups=48)
        preset("tiny").replace(norm="gn", gn_groups=8).validate()
        preset("paper").replace(norm="gn").validate()


if __name__ == "__main__":
    unittest.main()
