"""PyTorch reference of the SNVC main-scale network M (DSGN-style, docs/spec/main_scale.md §3-§8, §16).

State-dict names are exactly those of DSGN's StereoNet (docs/spec/main_scale.md §16). Conventions:
* convbn = Sequential(conv (bias-free), norm) -> keys ``<p>.0.weight``, ``<p>.1.weight``, ``<p>.1.bias`` (+ for
  norm "bn": ``<p>.1.running_mean``, ``<p>.1.running_var``, ``<p>.1.num_batches_tracked``; our weight files drop
  num_batches_tracked). Sequential indices skip ReLUs (``firstconv.{0,2,4}``, ``lastconv.{0,2}``).
* GroupNorm groups = gcd(C, gn_groups), eps 1e-5; BatchNorm eps 1e-5 (eval mode: running stats).
* Transposed convs (hourglass conv5/conv6) are ConvTranspose (k3, s2, p1, op1, bias-free), weight [C_in, C_out, k..].

forward(left, right, P2, fub) -> OrderedDict of the stages in STAGES (see the shapes in the docstring there).
world_grid() is the numpy (float64 -> float32) normalised world grid the model samples with
(docs/spec/main_scale.md §6).
"""
import math
from collections import OrderedDict

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from .main_config import MainConfig, MainConfigError
from . import safetensors_io as st

STAGES = ("feat_stereo_left", "feat_stereo_right", "feat_sem", "psv0", "cost", "depth_prob", "depth", "gv_raw",
          "gv", "bev", "bbox_cls", "bbox_reg", "bbox_centerness")


# ------------------------------------------------------------------------------------------------ building blocks
def _fast_ok(x):
    return (not torch.is_grad_enabled() and x.device.type == "cpu" and x.dtype == torch.float32 and
            hasattr(torch, "mkldnn_convolution"))


class Conv3d(nn.Conv3d):
    """nn.Conv3d (same parameters/state dict); without autograd on CPU it calls oneDNN directly, because
    PyTorch 1.13 sends small batch-1 volumes to a ~50x slower path (docs/spec/main_scale.md §12.2). Same maths, float
    rounding only."""

    def forward(self, x):
        if _fast_ok(x) and self.padding_mode == "zeros":
            return torch.mkldnn_convolution(x.contiguous(), self.weight, self.bias, list(self.padding),
                                            list(self.stride), list(self.dilation), self.groups)
        return super().forward(x)


class ConvTranspose3d(nn.ConvTranspose3d):
    """nn.ConvTranspose3d; without autograd on CPU: zero-insertion + oneDNN conv with the flipped kernel (exact
    same maths) instead of PyTorch 1.13's slow CPU transposed conv."""

    def forward(self, x, output_size=None):
        if (not _fast_ok(x) or output_size is not None or self.groups != 1 or
                any(d != 1 for d in self.dilation)):
            return super().forward(x, output_size)
        n, c, d, h, w = x.shape
        s, p, op, k = self.stride, self.padding, self.output_padding, self.kernel_size
        xd = x.new_zeros((n, c, (d - 1) * s[0] + 1, (h - 1) * s[1] + 1, (w - 1) * s[2] + 1))
        xd[:, :, ::s[0], ::s[1], ::s[2]] = x
        lo = [k[i] - 1 - p[i] for i in range(3)]
        hi = [k[i] - 1 - p[i] + op[i] for i in range(3)]
        xd = F.pad(xd, (lo[2], hi[2], lo[1], hi[1], lo[0], hi[0]))
        wf = self.weight.flip(2, 3, 4).transpose(0, 1).contiguous()
        return torch.mkldnn_convolution(xd, wf, self.bias, [0, 0, 0], [1, 1, 1], [1, 1, 1], 1)


def norm2d(cfg, c):
    return nn.GroupNorm(cfg.groups(c), c) if cfg.norm == "gn" else nn.BatchNorm2d(c)


def norm3d(cfg, c):
    return nn.GroupNorm(cfg.groups(c), c) if cfg.norm == "gn" else nn.BatchNorm3d(c)


def convbn(cfg, cin, cout, k, stride, pad, dilation):
    p = dilation if dilation > 1 else pad
    return nn.Sequential(nn.Conv2d(cin, cout, k, stride, p, dilation, bias=False), norm2d(cfg, cout))


def convbn_3d(cfg, cin, cout, k, stride, pad):
    return nn.Sequential(Conv3d(cin, cout, k, stride, pad, bias=False), norm3d(cfg, cout))


class BasicBlock(nn.Module):
    """PSMNet BasicBlock: convbn+R, convbn, + shortcut, no ReLU after the add."""

    def __init__(self, cfg, cin, cout, stride, dilation):
        super().__init__()
        self.conv1 = nn.Sequential(convbn(cfg, cin, cout, 3, stride, 1, dilation), nn.ReLU(inplace=True))
        self.conv2 = convbn(cfg, cout, cout, 3, 1, 1, dilation)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), norm2d(cfg, cout))

    def forward(self, x):
        out = self.conv2(self.conv1(x))
        return out + (self.downsample(x) if self.downsample is not None else x)


class FeatureExtraction(nn.Module):
    def __init__(self, cfg: MainConfig):
        super().__init__()
        s = cfg.stem
        self.firstconv = nn.Sequential(convbn(cfg, 3, s, 3, 2, 1, 1), nn.ReLU(inplace=True),
                                       convbn(cfg, s, s, 3, 1, 1, 1), nn.ReLU(inplace=True),
                                       convbn(cfg, s, s, 3, 1, 1, 1), nn.ReLU(inplace=True))
        w, nb = cfg.stage_widths, cfg.stage_blocks
        cin = s
        specs = ((1, 1), (2, 1), (1, 1), (1, 2))  # (stride, dilation) of layer1..4
        for li in range(4):
            stride, dil = specs[li]
            blocks = []
            for b in range(nb[li]):
                blocks.append(BasicBlock(cfg, cin, w[li], stride if b == 0 else 1, dil))
                cin = w[li]
            setattr(self, f"layer{li + 1}", nn.Sequential(*blocks))
        for bi, k in enumerate(cfg.spp_kernels):
            setattr(self, f"branch{bi + 1}", nn.Sequential(nn.AvgPool2d(k, k),
                                                           convbn(cfg, w[3], cfg.spp_width, 1, 1, 0, 1),
                                                           nn.ReLU(inplace=True)))
        cat = cfg.spp_in_channels()
        self.lastconv = nn.Sequential(convbn(cfg, cat, cfg.stereo_hidden, 3, 1, 1, 1), nn.ReLU(inplace=True),
                                      nn.Conv2d(cfg.stereo_hidden, cfg.stereo_width, 1, 1, 0, bias=False))
        self.rpnconv = nn.Sequential(convbn(cfg, cat, cfg.sem_hidden, 3, 1, 1, 1), nn.ReLU(inplace=True),
                                     convbn(cfg, cfg.sem_hidden, cfg.sem_width, 3, 1, 1, 1), nn.ReLU(inplace=True))

    def forward(self, x, sem=True):
        x = self.firstconv(x)
        x = self.layer1(x)
        raw = self.layer2(x)
        mid = self.layer3(raw)
        skip = self.layer4(mid)
        size = skip.shape[-2:]
        br = [F.interpolate(getattr(self, f"branch{i}")(skip), size=size, mode="bilinear", align_corners=True)
              for i in (1, 2, 3, 4)]
        feats = torch.cat([raw, mid, skip, br[3], br[2], br[1], br[0]], 1)
        return self.lastconv(feats), (self.rpnconv(feats) if sem else None)


class Hourglass(nn.Module):
    """DSGN/PSMNet hourglass (2D or 3D); docs/spec/main_scale.md §5. Returns out (no residual; callers add it)."""

    def __init__(self, cfg, c, dims):
        super().__init__()
        conv = (lambda i, o, s: convbn_3d(cfg, i, o, 3, s, 1)) if dims == 3 else \
            (lambda i, o, s: convbn(cfg, i, o, 3, s, 1, 1))
        deconv = ConvTranspose3d if dims == 3 else nn.ConvTranspose2d
        norm = norm3d if dims == 3 else norm2d
        self.conv1 = nn.Sequential(conv(c, 2 * c, 2), nn.ReLU(inplace=True))
        self.conv2 = conv(2 * c, 2 * c, 1)
        self.conv3 = nn.Sequential(conv(2 * c, 2 * c, 2), nn.ReLU(inplace=True))
        self.conv4 = nn.Sequential(conv(2 * c, 2 * c, 1), nn.ReLU(inplace=True))
        self.conv5 = nn.Sequential(deconv(2 * c, 2 * c, 3, padding=1, output_padding=1, stride=2, bias=False),
                                   norm(cfg, 2 * c))
        self.conv6 = nn.Sequential(deconv(2 * c, c, 3, padding=1, output_padding=1, stride=2, bias=False),
                                   norm(cfg, c))

    def forward(self, x):
        a = self.conv1(x)
        pre = F.relu(self.conv2(a))
        b = self.conv4(self.conv3(pre))
        post = F.relu(self.conv5(b) + pre)
        return self.conv6(post)


# ------------------------------------------------------------------------------------------------ geometry
def plane_sweep(cfg: MainConfig, fl, fr, fub):
    """Concat plane-sweep volume (docs/spec/main_scale.md §4). fl, fr [N,C,H,W]; fub [N] (f_u*b of the network camera).
    The shift, x, x0 and the weight x - x0 are computed in float64; the weight is cast to the feature dtype."""
    n, c, h, w = fl.shape
    kc = cfg.coarse_planes()
    z = torch.tensor(cfg.plane_depths(), dtype=torch.float64)
    out = fl.new_zeros((n, 2 * c, kc, h, w))
    out[:, :c] = fl[:, :, None]
    cols = torch.arange(w, dtype=torch.float64)
    for b in range(n):
        s = float(fub[b]) / (4.0 * z)                                  # [Kc]
        x = cols[None, :] - s[:, None]                                 # [Kc, W]
        valid = (x >= 0) & (x <= w - 1)
        x0 = torch.floor(x).clamp(0, w - 1)
        x1 = (x0 + 1).clamp(max=w - 1)
        wt = (x - x0).to(fl.dtype)
        vmask = valid.to(fl.dtype)
        i0, i1 = x0.long(), x1.long()
        src = fr[b]                                                    # [C, H, W]
        for k in range(kc):
            v0 = src[:, :, i0[k]]
            v1 = src[:, :, i1[k]]
            out[b, c:, k] = (v0 * (1 - wt[k]) + v1 * wt[k]) * vmask[k]
    return out


def world_grid(cfg: MainConfig, P2):
    """Normalised world grid of one sample (docs/spec/main_scale.md §6). P2: 3x4 network-camera matrix.
    Returns (grid float32 [Z*Y*X, 3] as (n_u, n_v, n_d), valid3 bool [Z*Y*X], valid2 bool [Z*Y*X]); point order
    (iz*Y + iy)*X + ix; everything computed in float64, valid from the float64 values, grid cast at the end
    (raw coordinates: invalid points are NOT zeroed)."""
    P = np.asarray(P2, dtype=np.float64).reshape(3, 4)
    xs, ys, zs = (np.asarray(v, dtype=np.float64) for v in cfg.voxel_centres())
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel(), Z.ravel(), np.ones(X.size)], 0)
    uvw = P @ pts
    u = uvw[0] / uvw[2]
    v = uvw[1] / uvw[2]
    h, w = cfg.input_hw
    nu = 2.0 * u / (w - 1) - 1.0
    nv = 2.0 * v / (h - 1) - 1.0
    zmin, zmax = cfg.grid_z
    nd = 2.0 * (Z.ravel() - zmax) / (zmin - zmax) - 1.0
    inr = lambda a: (a >= -1.0) & (a <= 1.0)  # noqa: E731
    valid2 = inr(nu) & inr(nv)
    valid3 = valid2 & inr(nd)
    grid = np.stack([nu, nv, nd], 1).astype(np.float32)
    return grid, valid3, valid2


# ------------------------------------------------------------------------------------------------ the network
class MainNet(nn.Module):
    def __init__(self, cfg: MainConfig):
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        self.feature_extraction = FeatureExtraction(cfg)
        r = cfg.res_dim
        self.dres0 = nn.Sequential(convbn_3d(cfg, cfg.psv_channels(), r, 3, 1, 1), nn.ReLU(inplace=True),
                                   convbn_3d(cfg, r, r, 3, 1, 1), nn.ReLU(inplace=True))
        self.dres1 = nn.Sequential(convbn_3d(cfg, r, r, 3, 1, 1), nn.ReLU(inplace=True),
                                   convbn_3d(cfg, r, r, 3, 1, 1))
        self.dres2 = Hourglass(cfg, r, 3)
        self.classif1 = nn.Sequential(convbn_3d(cfg, r, r, 3, 1, 1), nn.ReLU(inplace=True),
                                      Conv3d(r, 1, 3, 1, 1, bias=False))
        c3 = cfg.conv3d_dim
        self.rpn3d_conv = nn.Sequential(convbn_3d(cfg, cfg.gv_raw_channels(), c3, 3, 1, 1), nn.ReLU(inplace=True))
        self.hg_rpn3d_conv = Hourglass(cfg, c3, 3)
        self.rpn3d_pool = nn.AvgPool3d((1, 4, 1), stride=(1, 4, 1))
        bd = cfg.bev_dim
        self.rpn3d_conv2 = nn.Sequential(convbn(cfg, cfg.bev_channels(), bd, 3, 1, 1, 1), nn.ReLU(inplace=True))
        self.rpn3d_conv3 = Hourglass(cfg, bd, 2)
        for name in ("rpn3d_cls_convs", "rpn3d_cls_convs2", "rpn3d_bbox_convs", "rpn3d_bbox_convs2"):
            setattr(self, name, nn.Sequential(convbn(cfg, bd, bd, 3, 1, 1, 1), nn.ReLU(inplace=True)))
        self.bbox_cls = nn.Conv2d(bd, cfg.cls_channels(), 3, 1, 1, bias=True)
        self.bbox_reg = nn.Conv2d(bd, cfg.reg_channels(), 3, 1, 1, bias=True)
        self.bbox_centerness = nn.Conv2d(bd, cfg.num_headings, 3, 1, 1, bias=True)
        self.register_buffer("depth_labels", torch.tensor(cfg.depth_labels(), dtype=torch.float32),
                             persistent=False)
        self.init_weights()

    def init_weights(self):
        """docs/spec/main_scale.md §3/§8: conv N(0, sqrt(2/(prod(k)*C_out))) (also for the transposed convs),
        norms 1/0, heads."""
        for m in self.modules():
            if isinstance(m, (nn.Conv2d, nn.Conv3d, nn.ConvTranspose2d, nn.ConvTranspose3d)):
                n = int(np.prod(m.kernel_size)) * m.out_channels
                m.weight.data.normal_(0, math.sqrt(2.0 / n))
                if m.bias is not None:
                    m.bias.data.zero_()
            elif isinstance(m, (nn.GroupNorm, nn.BatchNorm2d, nn.BatchNorm3d)):
                m.weight.data.fill_(1)
                m.bias.data.zero_()
        nn.init.normal_(self.bbox_cls.weight, std=0.1)
        nn.init.constant_(self.bbox_cls.bias, -math.log(99.0))
        nn.init.normal_(self.bbox_reg.weight, std=0.02)
        nn.init.constant_(self.bbox_reg.bias, 0.0)
        nn.init.normal_(self.bbox_centerness.weight, std=0.1)
        nn.init.constant_(self.bbox_centerness.bias, 0.0)

    def grids(self, P2):
        """Per-sample world grids as tensors: grid [N, Z*Y*X, 3] float32, valid3, valid2 [N, Z*Y*X] float32."""
        P2 = np.asarray(P2.detach().cpu().numpy() if torch.is_tensor(P2) else P2, dtype=np.float64)
        gs, v3s, v2s = [], [], []
        for b in range(P2.shape[0]):
            g, v3, v2 = world_grid(self.cfg, P2[b])
            gs.append(g)
            v3s.append(v3.astype(np.float32))
            v2s.append(v2.astype(np.float32))
        return torch.from_numpy(np.stack(gs)), torch.from_numpy(np.stack(v3s)), torch.from_numpy(np.stack(v2s))

    def forward(self, left, right, P2, fub, grids=None):
        """left, right [N,3,H,W] normalised + padded; P2 [N,3,4] network camera; fub [N] = f_u*b (network camera).
        grids: optional (grid, valid3, valid2) as returned by grids(P2)."""
        cfg = self.cfg
        ac = cfg.align_corners
        out = OrderedDict()
        n = left.shape[0]
        fst_l, fsem = self.feature_extraction(left, sem=True)
        # the right F_sem is never used (docs/spec/main_scale.md §3)
        fst_r, _ = self.feature_extraction(right, sem=False)
        out["feat_stereo_left"] = fst_l
        out["feat_stereo_right"] = fst_r
        out["feat_sem"] = fsem
        fub = torch.as_tensor(fub, dtype=torch.float64).reshape(n)
        psv0 = plane_sweep(cfg, fst_l, fst_r, fub)
        out["psv0"] = psv0
        a = self.dres0(psv0)
        a = self.dres1(a) + a
        psv = self.dres2(a) + a
        cost = self.classif1(psv)                                     # [N,1,Kc,H4,W4]
        out["cost"] = cost
        h, w = cfg.input_hw
        up = F.interpolate(cost, size=[cfg.depth_planes, h, w], mode="trilinear", align_corners=True)
        prob = F.softmax(up, dim=2)                                   # [N,1,D,H,W]
        out["depth_prob"] = prob[:, 0]
        out["depth"] = (prob[:, 0] * self.depth_labels.to(prob.dtype)[None, :, None, None]).sum(1)
        if grids is None:
            grids = self.grids(P2)
        grid, v3, v2 = (g.to(left.dtype) for g in grids)
        nz, ny, nx = cfg.grid_size()
        g5 = grid.reshape(n, nz, ny, nx, 3)
        m3 = v3.reshape(n, 1, nz, ny, nx)
        m2 = v2.reshape(n, 1, nz, ny, nx)
        s_psv = F.grid_sample(psv, g5, mode="bilinear", padding_mode="zeros", align_corners=ac) * m3
        s_cost = F.grid_sample(cost, g5, mode="bilinear", padding_mode="zeros", align_corners=ac) * m3
        p = F.grid_sample(prob, g5, mode="bilinear", padding_mode="zeros", align_corners=ac) * m3
        g4 = grid[..., :2].reshape(n, nz * ny, nx, 2)
        s_img = F.grid_sample(fsem, g4, mode="bilinear", padding_mode="zeros", align_corners=ac)
        s_img = s_img.reshape(n, -1, nz, ny, nx) * m2 * p
        gv_raw = torch.cat([s_psv, s_cost, s_img], 1)
        out["gv_raw"] = gv_raw
        gv0 = self.rpn3d_conv(gv_raw)
        gv = self.hg_rpn3d_conv(gv0) + gv0
        out["gv"] = gv
        pooled = self.rpn3d_pool(gv)                                  # [N,C,Z,Y/4,X]
        bev0 = pooled.permute(0, 1, 3, 2, 4).reshape(n, -1, nz, nx)   # channel c*(Y/4) + y'
        bev = self.rpn3d_conv3(self.rpn3d_conv2(bev0))
        out["bev"] = bev
        cls_f = self.rpn3d_cls_convs2(self.rpn3d_cls_convs(bev))
        box_f = self.rpn3d_bbox_convs2(self.rpn3d_bbox_convs(bev))
        out["bbox_cls"] = self.bbox_cls(cls_f)
        out["bbox_reg"] = self.bbox_reg(box_f)
        out["bbox_centerness"] = self.bbox_centerness(box_f)
        return out


# ------------------------------------------------------------------------------------------------ weight files
def expected_weight_shapes(cfg: MainConfig):
    """Ordered name -> shape of every tensor an snvc-m weight file holds (num_batches_tracked dropped)."""
    with torch.no_grad():
        sd = MainNet(cfg).state_dict()
    return OrderedDict((k, tuple(v.shape)) for k, v in sd.items() if not k.endswith("num_batches_tracked"))


def export_main_weights(model: MainNet, path, extra_metadata=None):
    meta = {st.CONFIG_KEY: model.cfg.to_json(), "snvc_format": "weights"}
    if extra_metadata:
        meta.update(extra_metadata)
    st.save(path, st.weight_tensors(model.state_dict()), meta)


def read_main_config(meta, where="file"):
    if st.CONFIG_KEY not in meta:
        raise st.SafetensorsError(f"{where}: __metadata__ has no '{st.CONFIG_KEY}'")
    return MainConfig.from_json(meta[st.CONFIG_KEY], where)


def load_main_weights(path):
    """snvc-m weight file -> (MainConfig, MainNet in eval mode); names and shapes checked strictly."""
    tensors, meta = st.load(path, check_finite=True)
    cfg = read_main_config(meta, str(path))
    model = MainNet(cfg)
    sd = model.state_dict()
    for k, v in sd.items():
        if k.endswith("num_batches_tracked"):
            continue
        if k not in tensors:
            raise st.SafetensorsError(f"{path}: missing tensor {k}")
        if tuple(tensors[k].shape) != tuple(v.shape):
            raise st.SafetensorsError(f"{path}: tensor {k} has shape {list(tensors[k].shape)}, "
                                      f"expected {list(v.shape)}")
    extra = [k for k in tensors if k not in sd or k.endswith("num_batches_tracked")]
    if extra:
        raise st.SafetensorsError(f"{path}: unexpected tensor {extra[0]}")
    new = OrderedDict((k, v.clone() if k.endswith("num_batches_tracked") else
                       torch.from_numpy(tensors[k].astype(np.float32))) for k, v in sd.items())
    model.load_state_dict(new, strict=True)
    return cfg, model.eval()


__all__ = ["MainNet", "world_grid", "plane_sweep", "STAGES", "expected_weight_shapes", "export_main_weights",
           "load_main_weights", "read_main_config", "MainConfigError"]
