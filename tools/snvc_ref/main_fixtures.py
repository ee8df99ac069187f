"""Deterministic parity fixtures of the main-scale network M (random weights, the bundled synthetic sample frame).

Cases (CASES):
* m_tiny      — the tiny preset (R-tiny, K = 1).
* m_fullwidth — D's widths, blocks, SPP width, hidden sizes, GN(32) and 3 classes on a small problem: input 128x256
                (image x0.2 = 75x248, zero-padded), SPP kernels 32/16/8/4, 32 depth planes of 0.5 m (Kc = 8),
                grid x [-8, 8], y [-1, 3], z [2, 18], voxel 0.5/0.5/1.0 -> Z x Y x X = 16 x 8 x 32.
Both batch 1. Weights: MainNet init (fixed torch seed), then random norm affines (gamma U[0.5, 1.5), beta
U[-0.2, 0.2)) so that the norms are non-trivial. Inputs: frame 000000 of tests/data/sample (left image_2, right
image_3, calib P2/P3), resized by image_scale with a bilinear map src = dst / image_scale (numpy float64, border
clamped; consistent with scaling P2 rows 0-1 by image_scale), cropped (crop_rows), normalised, zero-padded.
P2 and fub are rounded to float32 first; the model used exactly these float32 values (promoted to float64). The
network itself runs in float64 and every stage is rounded to float32 once (make_case).

Stages file tensors (float32, batch N = 1):
  left, right [N,3,H,W]; P2 [N,3,4] (network camera); fub [N] (= P2_net[0,0] * |P2[0,3]-P3[0,3]| / P2[0,0]);
  orig_hw [N,2] (H0, W0 of the original image); crop_y0 [N] (scaled rows cut from the top);
  grid [N, Z*Y*X, 3] (n_u, n_v, n_d) raw, point order (iz*Y + iy)*X + ix, NOT zeroed where invalid;
  valid3, valid2 [N, Z*Y*X] (1.0 / 0.0); then every stage of main_model.STAGES;
  boxes [M, 9] (class, score, h, w, l, x, y_bottom, z, ry) in post-processing output order, boxes2d [M, 5]
  (alpha, x1, y1, x2, y2 in original-image pixels).
"""
import os
from collections import OrderedDict

import cv2
import numpy as np
import torch

from .main_config import main_preset
from .main_model import MainNet, STAGES, export_main_weights
from .main_postprocess import postprocess, boxes_array
from .main_preprocess import network_camera, preprocess_bgr
from . import safetensors_io as st
from .fixtures import float64_default

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLE = os.path.join(REPO, "tests", "data", "sample", "training")
FRAME = "000000"
BATCH = 1
# m_fullwidth's seed: when the weights began to be drawn in float64 (every draw changed), seed 3001's network came out
# ill-conditioned: the engine's float32 error reached 3.1e-5 at feat_stereo_left and 1.07e-4 at the gated image
# features (against PyTorch's own float32 forward on the same weights: 1.09e-4, so not the float64 reference's
# doing), while the draws 3002, 3003 and 3004 measured 1.2e-5 / 1.1e-5 / 0.9e-5 at feat_stereo_left and at most
# 4.6e-5 / 4.0e-5 / 3.3e-5 over all stages, like the earlier float32 draw (3.9e-5).
CASES = OrderedDict((("m_tiny", 3000), ("m_fullwidth", 3004)))
INPUTS = ("left", "right", "P2", "fub", "orig_hw", "crop_y0", "grid", "valid3", "valid2")
OUTPUTS = ("boxes", "boxes2d")


def case_config(name):
    if name == "m_tiny":
        return main_preset("tiny").replace(preset="custom").validate()
    if name == "m_fullwidth":
        return main_preset("D").replace(
            preset="custom", input_hw=[128, 256], image_scale=0.2, spp_kernels=[32, 16, 8, 4], depth_planes=32,
            depth_interval=0.5, depth_min_intervals=4, grid_x=[-8.0, 8.0], grid_y=[-1.0, 3.0], grid_z=[2.0, 18.0],
            voxel=[0.5, 0.5, 1.0]).validate()
    raise KeyError(f"unknown fixture case {name!r} (known: {', '.join(CASES)})")


def read_calib(path):
    mats = {}
    with open(path) as f:
        for line in f:
            if ":" not in line:
                continue
            k, v = line.split(":", 1)
            vals = [float(x) for x in v.split()]
            if k in ("P2", "P3"):
                mats[k] = np.array(vals, dtype=np.float64).reshape(3, 4)
    return mats["P2"], mats["P3"]


def preprocess(cfg, path):
    """-> (normalised padded [3, H, W] float32, (H0, W0), crop_y0)."""
    bgr = cv2.imread(path, cv2.IMREAD_COLOR)
    if bgr is None:
        raise FileNotFoundError(path)
    return preprocess_bgr(cfg, bgr)


def make_inputs(cfg):
    left, hw, y0 = preprocess(cfg, os.path.join(SAMPLE, "image_2", FRAME + ".png"))
    right, _, _ = preprocess(cfg, os.path.join(SAMPLE, "image_3", FRAME + ".png"))
    P2, P3 = read_calib(os.path.join(SAMPLE, "calib", FRAME + ".txt"))
    P2n, fub = network_camera(cfg, P2, P3, y0)
    P2n, fub = P2n.astype(np.float32), np.float32(fub)
    return OrderedDict(left=torch.from_numpy(left[None]), right=torch.from_numpy(right[None]),
                       P2=torch.from_numpy(P2n[None]), fub=torch.tensor([fub], dtype=torch.float32),
                       orig_hw=torch.tensor([hw], dtype=torch.float32),
                       crop_y0=torch.tensor([y0], dtype=torch.float32))


def randomise_norms(model, seed):
    g = torch.Generator().manual_seed(seed + 3)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, (torch.nn.GroupNorm, torch.nn.modules.batchnorm._BatchNorm)):
                m.weight.copy_(torch.rand(m.weight.shape, generator=g) + 0.5)
                m.bias.copy_((torch.rand(m.bias.shape, generator=g) - 0.5) * 0.4)
                if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
                    m.running_mean.copy_((torch.rand(m.running_mean.shape, generator=g) - 0.5) * 0.2)
                    m.running_var.copy_(torch.rand(m.running_var.shape, generator=g) + 0.5)
    return model.eval()


def make_case(name):
    """-> (cfg, model (eval), tensors OrderedDict of the stages file); fully determined by the case name."""
    torch.set_flush_denormal(True)
    cfg = case_config(name)
    seed = CASES[name]
    with float64_default():                     # random weights drawn in float64, rounded once (fixtures.py)
        torch.manual_seed(seed)
        model = randomise_norms(MainNet(cfg), seed).float()
    inp = make_inputs(cfg)
    P2 = inp["P2"].double()
    grid, v3, v2 = model.grids(P2)
    # The network runs in float64 on the float32 weights and inputs and its stages are rounded to float32 once, so
    # that the files do not depend on the CPU's vector width or thread count (see fixtures.make_case); the boxes
    # are post-processed from the rounded heads, as the engine's are from its float32 heads.
    with torch.no_grad():
        out = model.double()(inp["left"].double(), inp["right"].double(), P2, inp["fub"].double(),
                             grids=(grid.double(), v3.double(), v2.double()))
    out = {k: v.float() for k, v in out.items()}
    model.float()
    dets = postprocess(cfg, out["bbox_cls"][0].numpy(), out["bbox_reg"][0].numpy(), P2[0].numpy(),
                       (int(inp["orig_hw"][0, 0]), int(inp["orig_hw"][0, 1])), float(inp["crop_y0"][0]))
    boxes, boxes2d = boxes_array(dets)
    tensors = OrderedDict(inp)
    tensors["grid"], tensors["valid3"], tensors["valid2"] = grid, v3, v2
    for k in STAGES:
        tensors[k] = out[k].contiguous()
    tensors["boxes"] = torch.from_numpy(boxes)
    tensors["boxes2d"] = torch.from_numpy(boxes2d)
    return cfg, model, tensors


def write_case(name, out_dir):
    cfg, model, tensors = make_case(name)
    wpath = os.path.join(out_dir, f"{name}.weights.safetensors")
    spath = os.path.join(out_dir, f"{name}.stages.safetensors")
    export_main_weights(model, wpath, {"snvc_fixture": name, "snvc_seed": str(CASES[name])})
    st.save(spath, tensors, {st.CONFIG_KEY: cfg.to_json(), "snvc_format": "stages", "snvc_fixture": name,
                             "snvc_seed": str(CASES[name])})
    return wpath, spath
