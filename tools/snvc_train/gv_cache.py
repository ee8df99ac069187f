"""M's geometric volume GV per frame, computed once with the frozen M and cached on disk (V-S training,
docs/spec/main_scale.md §14: "features pre-computed per frame, GV cached").

A cache directory holds <frame id>.npy (GV [C, Z, Y, X] float16: halves the disk; V-S samples it trilinearly, and
float16's 2^-11 relative rounding is far below the training noise) and m_weights.json (the M weight file's path and
SHA-256): a cache made with other M weights is refused rather than silently mixed.
"""
import json
import os
import time

import cv2
import numpy as np
import torch

from snvc_ref import safetensors_io as st
from snvc_ref.safetensors_io import file_sha256
from snvc_ref.main_model import load_main_weights, read_main_config
from snvc_ref.main_preprocess import network_camera, preprocess_bgr

from .kitti import Frame, read_calib


def m_inputs(cfg, root, fid):
    """(left [1,3,H,W], right, P2 of the network input [1,3,4], f_u*b [1]) for frame fid, as snvc detect builds them."""
    fr = Frame(root, fid)
    left = cv2.imread(fr.left, cv2.IMREAD_COLOR)
    right = cv2.imread(fr.right, cv2.IMREAD_COLOR)
    if left is None or right is None:
        raise FileNotFoundError(f"frame {fid}: cannot read {fr.left if left is None else fr.right}")
    calib = read_calib(fr.calib)
    lt, _, y0 = preprocess_bgr(cfg, left)
    rt, _, _ = preprocess_bgr(cfg, right)
    P2n, fub = network_camera(cfg, calib["P2"], calib["P3"], y0)
    return (torch.from_numpy(lt)[None], torch.from_numpy(rt)[None], torch.from_numpy(P2n[None]),
            torch.tensor([fub], dtype=torch.float64))


class GVCache:
    """GV of every frame of a dataset root under cache_dir, made on first use by M (m_weights)."""

    def __init__(self, root, cache_dir, m_weights):
        self.root, self.dir, self.m_weights = root, cache_dir, m_weights
        os.makedirs(cache_dir, exist_ok=True)
        meta_path = os.path.join(cache_dir, "m_weights.json")
        sha = file_sha256(m_weights)
        if os.path.exists(meta_path):
            with open(meta_path) as f:
                old = json.load(f)
            if old.get("sha256") != sha:
                raise ValueError(f"{cache_dir}: GV cache was made with other M weights ({old.get('path')}); "
                                 "use another cache directory")
        else:
            with open(meta_path, "w") as f:
                json.dump(dict(path=os.path.abspath(m_weights), sha256=sha), f)
        _, meta = st.load(m_weights)
        self.m_cfg = read_main_config(meta, m_weights)   # the network itself is loaded on first compute()
        self._model = None
        self.sha256 = sha

    def path(self, fid):
        return os.path.join(self.dir, f"{fid}.npy")

    def _m(self):
        if self._model is None:
            self._model = load_main_weights(self.m_weights)[1]
        return self._model

    def compute(self, fid):
        with torch.inference_mode():
            out = self._m()(*m_inputs(self.m_cfg, self.root, fid))
        return out["gv"][0].numpy()

    def get(self, fid):
        p = self.path(fid)
        if not os.path.exists(p):
            gv = self.compute(fid).astype(np.float16)
            tmp = p + f".tmp{os.getpid()}.npy"
            np.save(tmp, gv)
            os.replace(tmp, p)
            return gv
        return np.load(p)

    def fill(self, ids, log=print, every_s=30.0):
        """Compute every missing frame of ids, with progress lines."""
        todo = [f for f in ids if not os.path.exists(self.path(f))]
        t0 = last = time.time()
        for n, fid in enumerate(todo, 1):
            self.get(fid)
            if time.time() - last >= every_s or n == len(todo):
                last = time.time()
                rate = n / (last - t0)
                log(f"gv-cache: {n}/{len(todo)} frames, {rate:.2f} frames/s, "
                    f"eta {(len(todo) - n) / max(rate, 1e-9) / 60:.1f} min")
        return len(todo)
