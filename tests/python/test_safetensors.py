"""safetensors writer/reader: round trip, malformed files rejected, snvc weight export/load."""
import json
import os
import struct
import tempfile
import unittest
from collections import OrderedDict

import numpy as np
import torch

from snvc_ref import safetensors_io as st
from snvc_ref.config import preset
from snvc_ref.model import VernierScale


def raw_file(header, body=b"", pad=True):
    h = json.dumps(header).encode()
    if pad:
        h += b" " * ((8 - len(h) % 8) % 8)
    return struct.pack("<Q", len(h)) + h + body


DUP = (b'{"t":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},'
       b'"t":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}}')


class TestFormat(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.dir.name, "a.safetensors")

    def tearDown(self):
        self.dir.cleanup()

    def test_round_trip(self):
        t = OrderedDict(b=np.arange(6, dtype=np.float32).reshape(2, 3), a=torch.tensor([1, 2], dtype=torch.int64),
                        s=np.float32(3.5), e=np.zeros((0, 4), np.float32), h=np.ones(3, np.float16))
        st.save(self.path, t, {"snvc_config": "{}", "x": "y"})
        got, meta = st.load(self.path)
        self.assertEqual(list(got), ["b", "a", "s", "e", "h"])
        self.assertEqual(meta, {"snvc_config": "{}", "x": "y"})
        np.testing.assert_array_equal(got["b"], t["b"])
        self.assertEqual(got["a"].dtype, np.int64)
        self.assertEqual(got["s"].shape, ())
        self.assertEqual(got["e"].shape, (0, 4))
        with open(self.path, "rb") as f:
            data = f.read()
        (n,) = struct.unpack("<Q", data[:8])
        self.assertEqual((8 + n) % 8, 0)                      # data section 8-byte aligned
        hdr = json.loads(data[8:8 + n])
        self.assertEqual(hdr["b"], {"dtype": "F32", "shape": [2, 3], "data_offsets": [0, 24]})
        self.assertEqual(data[8 + n:8 + n + 24], np.arange(6, dtype="<f4").tobytes())   # raw little endian
        self.assertEqual(sorted(os.listdir(self.dir.name)), ["a.safetensors"])  # no temp file left

    def test_rejects(self):
        ok = {"t": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}}
        body = np.ones(2, np.float32).tobytes()
        st.loads(raw_file(ok, body))
        cases = [
            (b"\x01\x02", "no header length"),
            (struct.pack("<Q", 1000) + b"{}", "truncated: header length 1000"),
            (struct.pack("<Q", 1 << 40) + b"{}", "exceeds"),
            (struct.pack("<Q", 4) + b"{]]]", "not valid JSON"),
            (raw_file([1, 2]), "not a JSON object"),
            (raw_file(ok, body[:4]), "out of range"),
            (raw_file({"t": {"dtype": "F32", "shape": [3], "data_offsets": [0, 8]}}, body), "needs 12"),
            (raw_file({"t": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]},
                       "u": {"dtype": "F32", "shape": [1], "data_offsets": [4, 8]}}, body), "overlap"),
            (raw_file({"t": {"dtype": "F32", "shape": [1], "data_offsets": [4, 8]}}, body), "gap"),
            (raw_file({"t": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}}, body), "trailing"),
            (raw_file({"t": {"dtype": "Q7", "shape": [2], "data_offsets": [0, 8]}}, body), "unsupported dtype"),
            (raw_file({"t": {"dtype": "F32", "shape": [-2], "data_offsets": [0, 8]}}, body), "bad shape"),
            (raw_file({"t": {"dtype": "F32", "shape": [2], "data_offsets": [8, 0]}}, body), "out of range"),
            (raw_file({"t": {"dtype": "F32", "shape": [2]}}, body), "exactly dtype"),
            (raw_file(dict(ok, __metadata__={"a": 1}), body), "__metadata__"),
            (struct.pack("<Q", len(DUP)) + DUP + body, "duplicate key 't'"),
        ]
        for data, msg in cases:
            with self.assertRaisesRegex(st.SafetensorsError, msg, msg=msg):
                st.loads(data)
        nan = np.array([1, np.nan], np.float32).tobytes()
        st.loads(raw_file(ok, nan))
        with self.assertRaisesRegex(st.SafetensorsError, "NaN"):
            st.loads(raw_file(ok, nan), check_finite=True)

    def test_failed_save_leaves_nothing(self):
        st.save(self.path, {"a": np.ones(1, np.float32)})
        with self.assertRaises(st.SafetensorsError):
            st.save(self.path, {"a": np.ones(2, np.float32), "b": np.array(["x"])})
        self.assertEqual(sorted(os.listdir(self.dir.name)), ["a.safetensors"])
        self.assertEqual(st.load(self.path)[0]["a"].shape, (1,))   # old file untouched


class TestWeights(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.TemporaryDirectory()
        cls.cfg = preset("tiny").replace(hrnet_modules=[1, 1, 1], hrnet_blocks=1)
        torch.manual_seed(0)
        cls.model = VernierScale(cls.cfg)
        cls.path = os.path.join(cls.dir.name, "w.safetensors")
        st.export_weights(cls.model, cls.path)

    @classmethod
    def tearDownClass(cls):
        cls.dir.cleanup()

    def test_export_layout(self):
        t, meta = st.load(self.path)
        sd = self.model.state_dict()
        self.assertEqual(list(t), [k for k in sd if not k.endswith("num_batches_tracked")])
        self.assertIn("conv1.0.1.running_var", t)
        self.assertTrue(all(a.dtype == np.float32 for a in t.values()))
        self.assertEqual(json.loads(meta["snvc_config"]), self.cfg.to_dict())
        self.assertEqual(list(st.expected_weight_shapes(self.cfg)), list(t))

    def test_load(self):
        cfg, m = st.load_weights(self.path)
        self.assertEqual(cfg, self.cfg)
        self.assertFalse(m.training)
        for k, v in self.model.state_dict().items():
            if not k.endswith("num_batches_tracked"):
                self.assertTrue(torch.equal(v, m.state_dict()[k]), k)

    def test_load_rejects(self):
        t, meta = st.load(self.path)
        p = os.path.join(self.dir.name, "bad.safetensors")
        variants = []
        a = OrderedDict(t)
        del a["hm2.weight"]
        variants.append((a, meta, "missing tensor hm2.weight"))
        a = OrderedDict(t)
        a["conv5.0.0.weight"] = np.zeros((64, 128, 3, 3), np.float32)
        variants.append((a, meta, r"conv5.0.0.weight has shape \[64, 128, 3, 3\], expected \[64, 64, 3, 3\]"))
        a = OrderedDict(t)
        a["bbox_head.fc.weight"] = np.zeros(3, np.float32)
        variants.append((a, meta, "unexpected tensor bbox_head.fc.weight"))
        a = OrderedDict(t)
        a["hm2.weight"] = a["hm2.weight"].astype(np.float64)
        variants.append((a, meta, "dtype float64"))
        a = OrderedDict(t)
        a["hm2.weight"] = a["hm2.weight"].copy()
        a["hm2.weight"][0, 0, 0, 0] = np.nan
        variants.append((a, meta, "NaN"))
        variants.append((t, {}, "no 'snvc_config'"))
        variants.append((t, {"snvc_config": json.dumps(dict(self.cfg.to_dict(), grid=[16, 16, 48]))}, "N_w = 16"))
        for tensors, m, msg in variants:
            st.save(p, tensors, m)
            with self.assertRaisesRegex((st.SafetensorsError, ValueError), msg, msg=msg):
                st.load_weights(p)


if __name__ == "__main__":
    unittest.main()
