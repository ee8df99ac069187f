"""Deterministic parity fixtures: random weights with calibrated BN statistics, realistic inputs, every stage.

Cases (CASES): tiny_bn (the tiny preset), tiny_gn (tiny with GroupNorm, gn_groups 8), paperwidth_bn (paper widths
W32/dim 32 and HRNet layout on crop 128, grid [16, 32, 48]: every weight shape of the released checkpoint except
the grid-dependent conv5 and coord_head), vs_tiny (V-S at the tiny preset on a random GV of M-tiny's shape, two
proposals, one of them reaching out of M's volume: inputs gv, gv_grid, boxes; stages voxel, trunk, ncf,
coordinates).
"""
import contextlib
import hashlib
import math
from collections import OrderedDict

import numpy as np
import torch

from .config import VS_MODEL_NAME, preset
from .main_config import main_preset
from .vs_sampling import proposal_gv_grid, sample_gv
from .model import VernierScale, DEBUG_STAGES
from . import safetensors_io as st

BATCH = 2
STAGES = ("feat_left", "feat_right", "voxel", "trunk", "occupancy", "ncf", "coordinates")
VS_STAGES = ("voxel", "trunk", "ncf", "coordinates")
# V-S proposals (KITTI boxes h, w, l, x, y, z, ry; exact in float32): one inside M-tiny's volume, one whose grid
# leaves it (x > 16 m).
VS_BOXES = np.array([[1.5, 1.625, 3.875, 2.3125, 1.640625, 15.75, 0.625],
                     [1.4375, 1.6875, 4.1875, 14.875, 1.6875, 29.75, -1.1875]])
INPUTS = ("left_crop", "right_crop", "left_grid", "right_grid")


def case_config(name):
    if name == "tiny_bn":
        return preset("tiny")
    if name == "tiny_gn":
        return preset("tiny").replace(preset="custom", norm="gn", gn_groups=8).validate()
    if name == "paper_bn":
        return preset("paper")
    if name == "vs_tiny":
        return preset("tiny").replace(model=VS_MODEL_NAME).validate()
    if name == "paperwidth_bn":
        return preset("paper").replace(preset="custom", crop=128, grid=[16, 32, 48]).validate()
    raise KeyError(f"unknown fixture case {name!r} (known: {', '.join(CASES)})")


CASES = OrderedDict((n, 1000 + i) for i, n in enumerate(("tiny_bn", "tiny_gn", "paperwidth_bn", "vs_tiny")))
# Generated on demand by the slow test only (the full paper config, one proposal; ~330 MB of files, minutes of
# CPU time); not in the manifest.
SLOW_CASES = OrderedDict(paper_bn=2000)
SLOW_BATCH = 1
SEEDS = OrderedDict(list(CASES.items()) + list(SLOW_CASES.items()))

# KITTI-like rectified projection matrices (left P2, right P3).
P2 = np.array([[721.5377, 0.0, 609.5593, 44.85728], [0.0, 721.5377, 172.854, 0.2163791],
               [0.0, 0.0, 1.0, 0.002745884]])
P3 = np.array([[721.5377, 0.0, 609.5593, -339.5242], [0.0, 721.5377, 172.854, 2.199936],
               [0.0, 0.0, 1.0, 0.002729905]])


def _project(P, pts):
    h = np.concatenate([pts, np.ones((len(pts), 1))], 1) @ P.T
    return h[:, :2] / h[:, 2:3]


def _crop_affine(uv, out, enlarge=1.1):
    """docs/spec/va_model.md §2.4 closed form, aspect ratio 1."""
    umin, vmin = uv.min(0)
    umax, vmax = uv.max(0)
    cu, cv = (umin + umax) / 2, (vmin + vmax) / 2
    sw, sh = enlarge * (umax - umin), enlarge * (vmax - vmin)
    if sh / sw > 1.0:
        sw = sh
    a = out / sw
    return np.array([[a, 0, out / 2 - a * cu], [0, a, out / 2 - a * cv]])


def make_grids(cfg, rng, n):
    """Realistic sampling grids (docs/spec/va_model.md §2.2-2.5) for n random proposals; sample 1 uses a tighter crop
    so that some grid points fall outside [-1, 1]. Returns (left [n, P, 2], right [n, P, 2]) float32."""
    nh, nw, nl = cfg.grid
    xs = np.linspace(cfg.x_range[0], cfg.x_range[1], nw)
    ys = np.linspace(cfg.y_range[0], cfg.y_range[1], nh)
    zs = np.linspace(cfg.z_range[0], cfg.z_range[1], nl)
    yi, xj, zk = np.meshgrid(ys, xs, zs, indexing="ij")           # (i, j, k) C order
    loc = np.stack([xj.ravel(), yi.ravel(), zk.ravel()], 1)        # local (x, y, z)
    lefts, rights = [], []
    for s in range(n):
        x, z = rng.uniform(-6, 6), rng.uniform(12, 35)
        h, yb, ry = 1.5, rng.uniform(1.5, 1.8), rng.uniform(-math.pi, math.pi)
        c = np.array([x, yb - h / 2, z])
        sn, cs = math.sin(ry), math.cos(ry)
        B = np.array([[-sn, 0, cs], [0, 1, 0], [-cs, 0, -sn]])     # columns e_w, e_h, e_l
        pcam = c + loc @ B.T
        # crop cuboid: dims grid_range (h, w, l), same ry, centred at c (§2.3); 9 points of §4.3
        shrink = 1.0 if s % 2 == 0 else 0.8
        Hr, Wr, Lr = [shrink * v for v in cfg.grid_range]
        ox = np.array([0, 1, 1, 1, 1, -1, -1, -1, -1]) * Lr / 2
        oy = np.array([-0.5, -1, 0, -1, 0, -1, 0, -1, 0]) * Hr
        oz = np.array([0, 1, 1, -1, -1, 1, 1, -1, -1]) * Wr / 2
        Ry = np.array([[cs, 0, sn], [0, 1, 0], [-sn, 0, cs]])
        corners = np.stack([ox, oy, oz], 1) @ Ry.T + np.array([x, c[1] + Hr / 2, z])
        out = []
        for P in (P2, P3):
            M = _crop_affine(_project(P, corners), cfg.crop)
            uv = _project(P, pcam)
            xc = uv @ M[:, :2].T + M[:, 2]
            out.append((xc / cfg.crop * 2 - 1).astype(np.float32))
        lefts.append(out[0])
        rights.append(out[1])
    return np.stack(lefts), np.stack(rights)


def randn32(g, *shape):
    """Standard normal float32 values that are the same bits on every CPU: PyTorch fills float32 tensors of 16 or
    more values with a Box-Muller kernel vectorised per ATEN_CPU_CAPABILITY, float64 ones with a serial one. With
    float32 draws, the BN statistics calibrated in float64 still differed by up to 5e-6 relative between
    ATEN_CPU_CAPABILITY=default and avx2."""
    return torch.randn(*shape, generator=g, dtype=torch.float64).float()


def make_vs_inputs(cfg, seed):
    """gv [1, 2w, Z, Y, X] of M-tiny's grid, gv_grid [N, P, 3] of VS_BOXES, boxes [N, 7]."""
    m_cfg = main_preset("tiny")
    g = torch.Generator().manual_seed(seed + 1)
    gv = randn32(g, 1, cfg.voxel_channels(), *m_cfg.grid_size())
    keys = ("h", "w", "l", "x", "y", "z", "ry")
    grids = [proposal_gv_grid(m_cfg, dict(zip(keys, b)), cfg.to_dict()) for b in VS_BOXES]
    return OrderedDict(gv=gv, gv_grid=torch.from_numpy(np.stack(grids)), boxes=torch.from_numpy(VS_BOXES.astype(np.float32)))


def run_model(model, inputs, debug=False):
    if model.sampled:
        n = inputs["gv_grid"].shape[0]
        voxel = sample_gv(inputs["gv"].expand(n, -1, -1, -1, -1), inputs["gv_grid"], model.cfg)
        return model.forward_voxel(voxel, debug=debug)
    return model(*inputs.values(), debug=debug)


def make_inputs(cfg, seed, n=BATCH):
    if cfg.model == VS_MODEL_NAME:
        return make_vs_inputs(cfg, seed)
    g = torch.Generator().manual_seed(seed + 1)
    left = randn32(g, n, 3, cfg.crop, cfg.crop)
    right = randn32(g, n, 3, cfg.crop, cfg.crop)
    lg, rg = make_grids(cfg, np.random.RandomState(seed + 2), n)
    return OrderedDict(left_crop=left, right_crop=right, left_grid=torch.from_numpy(lg),
                       right_grid=torch.from_numpy(rg))


def calibrate(model, inputs, seed):
    """Random affine norm parameters, then BN running stats = batch stats of one train-mode forward on the
    fixture input (momentum 1), so that every activation is well scaled in eval mode."""
    g = torch.Generator().manual_seed(seed + 3)
    norms = [m for m in model.modules() if isinstance(m, (torch.nn.modules.batchnorm._BatchNorm, torch.nn.GroupNorm))]
    with torch.no_grad():
        for m in norms:
            m.weight.copy_(torch.rand(m.weight.shape, generator=g) * 1.0 + 0.5)
            m.bias.copy_((torch.rand(m.bias.shape, generator=g) - 0.5) * 0.4)
        bns = [m for m in norms if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
        for m in bns:
            m.momentum = 1.0
        model.train()
        run_model(model, inputs)
        for m in bns:
            m.momentum = 0.1
            m.num_batches_tracked.zero_()
            # Floor the variance: a channel that ReLU left almost constant on the two fixture samples would
            # otherwise be scaled by up to 1/sqrt(eps) = 316, amplifying float32 rounding so much that PyTorch's own
            # float32 result differs from its float64 result by 2.5e-4 (ncf) - above the parity bound. With the
            # floor the float32/float64 difference is ~1e-6 at every stage.
            m.running_var.add_(0.5 * m.running_var.mean())
    return model.eval()


@contextlib.contextmanager
def float64_default():
    """torch's default dtype float64 inside the block: random weights drawn in float64 and rounded to float32 once
    are the same bits on every CPU. Drawn in float32 they are not: PyTorch compiles its sampling kernels once per
    ATEN_CPU_CAPABILITY (FMA contraction in the AVX2 build is the likely reason), and 4,839,753 of the 9,932,578
    values of tiny_bn's weight file differed in their last bits between ATEN_CPU_CAPABILITY=default and avx2."""
    old = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    try:
        yield
    finally:
        torch.set_default_dtype(old)


def make_case(name, debug=False):
    """-> (cfg, model (eval, float32), inputs OrderedDict, outputs OrderedDict); fully determined by the case name.
    With debug, outputs also holds the intermediates of model.DEBUG_STAGES (after the STAGES).

    Every random number is drawn in float64 (float64_default, randn32) and every result computed in float64, each
    rounded to float32 once: the weights, the inputs, the BN statistics of calibrate() (float32 reductions in
    oneDNN/BLAS follow the CPU's vector width and thread count and moved them by up to 2e-4 between an AVX2 and an
    AVX-512 machine) and the stages, computed from exactly the float32 weights and inputs that are written. What is
    left between CPUs is float64 rounding, so the float32 files agree to the last bit almost everywhere (see
    compare_fingerprint)."""
    cfg = case_config(name)
    seed = SEEDS[name]
    with float64_default():
        torch.manual_seed(seed)
        model = VernierScale(cfg).float()
        inputs = make_inputs(cfg, seed, SLOW_BATCH if name in SLOW_CASES else BATCH)
        inputs64 = OrderedDict((k, v.double()) for k, v in inputs.items())
        calibrate(model.double(), inputs64, seed)
        model.float().double()                    # the float32 weights that the weight file will hold
        with torch.no_grad():
            out = run_model(model, inputs64, debug)
    stages = VS_STAGES if model.sampled else STAGES
    outputs = OrderedDict((k, out[k].float().contiguous()) for k in stages + (DEBUG_STAGES if debug else ()))
    return cfg, model.float(), inputs, outputs


def write_case(name, out_dir, debug=False):
    """Writes <case>.weights.safetensors and <case>.stages.safetensors; with debug also <case>.debug.safetensors
    (the DEBUG_STAGES intermediates; not in the manifest)."""
    return write_made_case(name, out_dir, make_case(name, debug))


def write_made_case(name, out_dir, made):
    """write_case for the result of make_case(name[, debug])."""
    import os
    cfg, model, inputs, outputs = made
    outputs = OrderedDict(outputs)
    if DEBUG_STAGES[0] in outputs:
        dbg = OrderedDict((k, outputs.pop(k)) for k in DEBUG_STAGES)
        st.save(os.path.join(out_dir, f"{name}.debug.safetensors"), dbg,
                {st.CONFIG_KEY: cfg.to_json(), "snvc_format": "debug-stages", "snvc_fixture": name})
    wpath = os.path.join(out_dir, f"{name}.weights.safetensors")
    spath = os.path.join(out_dir, f"{name}.stages.safetensors")
    st.export_weights(model, wpath, {"snvc_fixture": name, "snvc_seed": str(SEEDS[name])})
    tensors = OrderedDict(list(inputs.items()) + list(outputs.items()))
    st.save(spath, tensors, {st.CONFIG_KEY: cfg.to_json(), "snvc_format": "stages", "snvc_fixture": name,
                             "snvc_seed": str(SEEDS[name])})
    return wpath, spath


# ------------------------------------------------------------------------------------------------ manifest
def fingerprint(a):
    """Summary of one tensor, robust to last-bit float differences between machines."""
    a = np.ascontiguousarray(np.asarray(a, dtype=np.float32))
    f = a.astype(np.float64).ravel()
    r = (np.arange(f.size) % 7 - 3).astype(np.float64)
    return OrderedDict(shape=list(a.shape), sha256=hashlib.sha256(a.tobytes()).hexdigest()[:32],
                       l2=float(np.sqrt((f * f).sum())), dot=float((f * r).sum()))


def file_fingerprints(tensors):
    return OrderedDict((k, fingerprint(v)) for k, v in tensors.items())


# The fingerprints' tolerance. The fixtures are float64 results rounded to float32 (make_case): between CPUs,
# kernel paths and thread counts only the rare value within float64 rounding of a float32 rounding boundary moves by
# one float32 ulp (2^-24 relative), so l2 and dot move by far less than 1e-6 relative; a real change of the
# reference (a bug, another seed) moves them by much more.
FINGERPRINT_RTOL = 1e-6


def compare_fingerprint(name, got, want, rtol=FINGERPRINT_RTOL):
    """Returns None if got matches want (bit-exact or within rtol on the norm fingerprints), else a message."""
    if got["shape"] != want["shape"]:
        return f"{name}: shape {got['shape']} != {want['shape']}"
    if got["sha256"] == want["sha256"]:
        return None
    scale = max(want["l2"], 1e-30)
    if abs(got["l2"] - want["l2"]) > rtol * scale:
        return f"{name}: l2 {got['l2']!r} != {want['l2']!r}"
    rnorm = math.sqrt(float(((np.arange(int(np.prod(want["shape"]))) % 7 - 3) ** 2).sum()))
    if abs(got["dot"] - want["dot"]) > rtol * scale * rnorm:
        return f"{name}: fingerprint dot {got['dot']!r} != {want['dot']!r}"
    return None
