"""PyTorch reference of the SNVC V-A network (vernier_type 'BEV_type3'), written from docs/spec/va_model.md §3.

Parameter names are exactly the official ones (docs/spec/va_model.md §7; the lists are
tests/model/fixtures/official_keys_{BN,GN}.tsv): at the paper config the official state_dict loads with strict=True.
Sizes follow the Config (generalised as docs/spec/va_model.md §6.2 / §8.8 say).
"""

import torch
import torch.nn as nn
import torch.nn.functional as F

from .config import Config, VS_MODEL_NAME

BN_MOMENTUM = 0.1


# ------------------------------------------------------------------------------------------------ building blocks
def make_norm(cfg: Config, c: int, dims: int) -> nn.Module:
    """Trunk/hourglass norm: BatchNorm (eps 1e-5) or GroupNorm(gn_groups) with affine (docs/spec/va_model.md §3.1)."""
    if cfg.norm == "gn":
        return nn.GroupNorm(cfg.gn_groups, c, eps=1e-5, affine=True)
    return nn.BatchNorm3d(c) if dims == 3 else nn.BatchNorm2d(c)


def convbn(cfg, cin, cout, k, s, p, d):
    return nn.Sequential(nn.Conv2d(cin, cout, k, s, padding=d if d > 1 else p, dilation=d, bias=False),
                         make_norm(cfg, cout, 2))


def convbn_3d(cfg, cin, cout, k, s, p, d=1):
    return nn.Sequential(nn.Conv3d(cin, cout, k, s, padding=p, dilation=d, bias=False), make_norm(cfg, cout, 3))


def deconv_norm(cfg, cin, cout, dims):
    ct = nn.ConvTranspose3d if dims == 3 else nn.ConvTranspose2d
    return nn.Sequential(ct(cin, cout, 3, padding=1, output_padding=1, stride=2, bias=False),
                         make_norm(cfg, cout, dims))


class Hourglass16(nn.Module):
    """hourglass_downsample_16 (3D) / hourglass2d_downsample_16 (2D), docs/spec/va_model.md §3.3 step 5 /
    §3.4 step 12."""

    def __init__(self, cfg, c, inner, dims):
        super().__init__()
        down = (lambda ci, co, s: nn.Sequential(convbn_3d(cfg, ci, co, 3, s, 1), nn.ReLU(inplace=True))) \
            if dims == 3 else (lambda ci, co, s: nn.Sequential(convbn(cfg, ci, co, 3, s, 1, 1), nn.ReLU(inplace=True)))
        self.conv1 = down(c, inner, 2)
        self.conv2 = down(inner, inner, 1)
        self.conv3 = down(inner, inner, 2)
        self.conv4 = down(inner, inner, 1)
        self.conv5 = down(inner, inner, 2)
        self.conv6 = down(inner, inner, 1)
        self.conv7 = down(inner, inner, 2)
        self.conv8 = down(inner, inner, 1)
        self.conv9 = deconv_norm(cfg, inner, inner, dims)
        self.conv10 = deconv_norm(cfg, inner, inner, dims)
        self.conv11 = deconv_norm(cfg, inner, inner, dims)
        self.conv12 = deconv_norm(cfg, inner, c, dims)

    def forward(self, x):
        c2 = self.conv2(self.conv1(x))
        c4 = self.conv4(self.conv3(c2))
        c6 = self.conv6(self.conv5(c4))
        c8 = self.conv8(self.conv7(c6))
        c9 = self.conv9(c8)
        c10 = self.conv10(c9 + c6)
        c11 = self.conv11(c10 + c4)
        return self.conv12(c11 + c2)   # no ReLU after the skip sums or after conv12


# ------------------------------------------------------------------------------------------------ HRNet
def conv3x3(cin, cout, stride=1):
    return nn.Conv2d(cin, cout, 3, stride, 1, bias=False)


class BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, inplanes, planes, stride=1, downsample=None):
        super().__init__()
        self.conv1 = conv3x3(inplanes, planes, stride)
        self.bn1 = nn.BatchNorm2d(planes, momentum=BN_MOMENTUM)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = conv3x3(planes, planes)
        self.bn2 = nn.BatchNorm2d(planes, momentum=BN_MOMENTUM)
        self.downsample = downsample

    def forward(self, x):
        residual = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + residual)


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, inplanes, planes, stride=1, downsample=None):
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes, momentum=BN_MOMENTUM)
        self.conv2 = nn.Conv2d(planes, planes, 3, stride, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes, momentum=BN_MOMENTUM)
        self.conv3 = nn.Conv2d(planes, planes * 4, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(planes * 4, momentum=BN_MOMENTUM)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = downsample

    def forward(self, x):
        residual = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.relu(self.bn2(self.conv2(out)))
        out = self.bn3(self.conv3(out))
        return self.relu(out + residual)


class HighResolutionModule(nn.Module):
    def __init__(self, num_branches, num_blocks, channels):
        super().__init__()
        self.num_branches = num_branches
        self.branches = nn.ModuleList(
            nn.Sequential(*[BasicBlock(channels[i], channels[i]) for _ in range(num_blocks)])
            for i in range(num_branches))
        fuse = []
        for i in range(num_branches):   # multi_scale_output=True everywhere (docs/spec/va_model.md §3.2)
            layer = []
            for j in range(num_branches):
                if j > i:
                    layer.append(nn.Sequential(
                        nn.Conv2d(channels[j], channels[i], 1, 1, 0, bias=False),
                        nn.BatchNorm2d(channels[i], momentum=BN_MOMENTUM),
                        nn.Upsample(scale_factor=2 ** (j - i), mode="nearest")))
                elif j == i:
                    layer.append(None)
                else:
                    convs = []
                    for k in range(i - j):
                        if k == i - j - 1:
                            convs.append(nn.Sequential(
                                nn.Conv2d(channels[j], channels[i], 3, 2, 1, bias=False),
                                nn.BatchNorm2d(channels[i], momentum=BN_MOMENTUM)))
                        else:
                            convs.append(nn.Sequential(
                                nn.Conv2d(channels[j], channels[j], 3, 2, 1, bias=False),
                                nn.BatchNorm2d(channels[j], momentum=BN_MOMENTUM),
                                nn.ReLU(inplace=True)))
                    layer.append(nn.Sequential(*convs))
            fuse.append(nn.ModuleList(layer))
        self.fuse_layers = nn.ModuleList(fuse)
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x, outputs=None):
        """outputs: how many fused outputs to compute (None = all); the values do not depend on it."""
        x = [self.branches[i](x[i]) for i in range(self.num_branches)]
        n_out = len(self.fuse_layers) if outputs is None else outputs
        fused = []
        for i in range(n_out):
            y = x[0] if i == 0 else self.fuse_layers[i][0](x[0])
            for j in range(1, self.num_branches):
                y = y + (x[j] if i == j else self.fuse_layers[i][j](x[j]))
            fused.append(self.relu(y))
        return fused


class HRNet(nn.Module):
    """HRNet with head_type 'default': output = branch-0 output of the last stage-4 module
    (docs/spec/va_model.md §3.2)."""

    def __init__(self, cfg: Config):
        super().__init__()
        ch = cfg.hrnet_channels()
        self.conv1 = nn.Conv2d(3, 64, 3, 2, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(64, momentum=BN_MOMENTUM)
        self.conv2 = nn.Conv2d(64, 64, 3, 2, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(64, momentum=BN_MOMENTUM)
        self.relu = nn.ReLU(inplace=True)
        ds = nn.Sequential(nn.Conv2d(64, 256, 1, 1, bias=False), nn.BatchNorm2d(256, momentum=BN_MOMENTUM))
        self.layer1 = nn.Sequential(Bottleneck(64, 64, downsample=ds), *[Bottleneck(256, 64) for _ in range(3)])
        self.transition1 = self._transition([256], ch[:2])
        self.stage2 = self._stage(cfg.hrnet_modules[0], 2, cfg.hrnet_blocks, ch)
        self.transition2 = self._transition(ch[:2], ch[:3])
        self.stage3 = self._stage(cfg.hrnet_modules[1], 3, cfg.hrnet_blocks, ch)
        self.transition3 = self._transition(ch[:3], ch[:4])
        self.stage4 = self._stage(cfg.hrnet_modules[2], 4, cfg.hrnet_blocks, ch)

    @staticmethod
    def _transition(pre, cur):
        layers = []
        for i in range(len(cur)):
            if i < len(pre):
                if cur[i] != pre[i]:
                    layers.append(nn.Sequential(nn.Conv2d(pre[i], cur[i], 3, 1, 1, bias=False),
                                                nn.BatchNorm2d(cur[i], momentum=BN_MOMENTUM), nn.ReLU(inplace=True)))
                else:
                    layers.append(None)
            else:
                convs = []
                for j in range(i + 1 - len(pre)):
                    cin = pre[-1]
                    cout = cur[i] if j == i - len(pre) else cin
                    convs.append(nn.Sequential(nn.Conv2d(cin, cout, 3, 2, 1, bias=False),
                                               nn.BatchNorm2d(cout, momentum=BN_MOMENTUM), nn.ReLU(inplace=True)))
                layers.append(nn.Sequential(*convs))
        return nn.ModuleList(layers)

    @staticmethod
    def _stage(num_modules, num_branches, num_blocks, ch):
        return nn.Sequential(*[HighResolutionModule(num_branches, num_blocks, ch[:num_branches])
                               for _ in range(num_modules)])

    @staticmethod
    def _run_stage(stage, xs, last_outputs=None):
        for m, module in enumerate(stage):
            xs = module(xs, last_outputs if m == len(stage) - 1 else None)
        return xs

    def forward(self, x):
        x = self.relu(self.bn1(self.conv1(x)))
        x = self.relu(self.bn2(self.conv2(x)))
        x = self.layer1(x)
        xs = [t(x) if t is not None else x for t in self.transition1]
        ys = self._run_stage(self.stage2, xs)
        xs = [t(ys[-1]) if t is not None else ys[i] for i, t in enumerate(self.transition2)]
        ys = self._run_stage(self.stage3, xs)
        xs = [t(ys[-1]) if t is not None else ys[i] for i, t in enumerate(self.transition3)]
        # Fused outputs 1..3 of the last module are unused by the head: skip them (values are identical).
        ys = self._run_stage(self.stage4, xs, last_outputs=1)
        return ys[0]


# ------------------------------------------------------------------------------------------------ the network
class VernierScale(nn.Module):
    """BEV_type3. Registration order = official order (docs/spec/va_model.md §7): vimg_feat, conv1..4, hg_conv3d,
    fg_cls_head, conv5, hm1, hm2, coord_head, feat_net."""

    def __init__(self, cfg: Config):
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        d, vc = cfg.dim, cfg.voxel_channels()
        relu = lambda: nn.ReLU(inplace=True)
        self.vimg_feat = nn.Sequential(convbn_3d(cfg, vc, d, 1, 1, 0), relu())
        self.conv1 = nn.Sequential(convbn_3d(cfg, vc, d, 7, 1, 3), relu())
        self.conv2 = nn.Sequential(convbn_3d(cfg, d, d, 5, 1, 2), relu())
        self.conv3 = nn.Sequential(convbn_3d(cfg, d, d, 5, 1, 4, 2), relu())
        self.conv4 = nn.Sequential(convbn_3d(cfg, 2 * d, d, 3, 1, 1), relu())
        self.hg_conv3d = Hourglass16(cfg, d, 2 * d, 3)
        self.sampled = cfg.model == VS_MODEL_NAME
        if not self.sampled:
            self.fg_cls_head = nn.Sequential(convbn_3d(cfg, d, d, 3, 1, 1), relu(),
                                             nn.Conv3d(d, 1, 3, 1, 1, bias=False), nn.Sigmoid())
        self.pool_3d = nn.AvgPool3d((4, 1, 1), stride=(4, 1, 1))
        self.conv5 = nn.Sequential(convbn(cfg, cfg.bev_channels(), 64, 3, 1, 1, 1), relu())
        self.hm1 = Hourglass16(cfg, 64, 128, 2)
        self.hm2 = nn.Conv2d(64, cfg.num_parts, 3, 1, 1, bias=False)
        np2 = 2 * cfg.num_parts
        blocks = [BasicBlock(cfg.num_parts + 2, np2, 2, nn.Sequential(
            nn.Conv2d(cfg.num_parts + 2, np2, 1, 2, bias=False), nn.BatchNorm2d(np2, momentum=BN_MOMENTUM)))]
        for _ in range(cfg.coord_blocks()):
            blocks.append(BasicBlock(np2, np2, 2, nn.Sequential(
                nn.Conv2d(np2, np2, 1, 2, bias=False), nn.BatchNorm2d(np2, momentum=BN_MOMENTUM))))
        self.coord_head = nn.Sequential(*blocks, nn.Conv2d(np2, np2, (6, 4), 1, 0, bias=True), nn.Sigmoid())
        if not self.sampled:
            self.feat_net = HRNet(cfg)
        nh, nw, nl = cfg.grid
        xmap = torch.linspace(0, 1, nw).view(1, nw).expand(nl, nw)   # xmap[k, j] = j / (N_w - 1)
        zmap = torch.linspace(0, 1, nl).view(nl, 1).expand(nl, nw)   # zmap[k, j] = k / (N_l - 1)
        self.register_buffer("coord_maps", torch.stack([xmap, zmap]).unsqueeze(0).contiguous(), persistent=False)

    def sample_voxel(self, feat, grid):
        """grid [N, P, 2] (x_n, y_n) in (i, j, k) C order -> [N, C, N_h, N_w, N_l] (docs/spec/va_model.md §2.5)."""
        n, c = feat.shape[:2]
        nh, nw, nl = self.cfg.grid
        g = grid.reshape(n, nh, nw * nl, 2)
        out = F.grid_sample(feat, g, mode="bilinear", padding_mode="zeros", align_corners=False)
        return out.reshape(n, c, nh, nw, nl)

    def forward(self, left_crop, right_crop, left_grid, right_grid, debug=False):
        """-> dict of stages (docs/spec/va_model.md §3.3-3.4); with debug, also every intermediate named in
        DEBUG_STAGES."""
        if self.sampled:
            raise TypeError("a V-S network (model snvc-vs) takes M's sampled GV: call forward_voxel")
        feat_left = self.feat_net(left_crop)
        feat_right = self.feat_net(right_crop)
        voxel = torch.cat([self.sample_voxel(feat_left, left_grid), self.sample_voxel(feat_right, right_grid)], 1)
        out = self.forward_voxel(voxel, debug)
        out.update(feat_left=feat_left, feat_right=feat_right)
        return out

    def forward_voxel(self, voxel, debug=False):
        """The trunk and heads on the input voxel [N, 2*hrnet_width, N_h, N_w, N_l]: V-A's left ++ right features,
        or V-S's GV samples. V-S has no foreground head (docs/spec/main_scale.md §14): conv4 takes
        cat(v, vimg_feat(F)) ungated, so every layer it keeps has V-A's name and shape."""
        cfg = self.cfg
        n = voxel.shape[0]
        dbg = {}
        f_img = self.vimg_feat(voxel)
        v = self.conv1(voxel)
        if debug:
            dbg.update(img_feat=f_img, conv1=v)
        v = self.conv2(v) + v
        if debug:
            dbg["conv2_res"] = v
        v = self.conv3(v) + v
        if debug:
            dbg["conv3_res"] = v
        h = self.hg_conv3d(v)
        if debug:
            dbg["hourglass3d"] = h
        v = h + v
        occ = None if self.sampled else self.fg_cls_head(v)
        u = self.conv4(torch.cat([v, f_img if occ is None else f_img * occ], 1))
        pooled = self.pool_3d(u)
        nh, nw, nl = cfg.grid
        bev = pooled.reshape(n, cfg.dim * (nh // 4), nw, nl)   # channel = c * (N_h/4) + h'
        c5 = self.conv5(bev)
        b = self.hm1(c5)
        ncf = self.hm2(b.permute(0, 1, 3, 2))                    # [N, parts, N_l, N_w]
        coord_in = torch.cat([ncf, self.coord_maps.expand(n, -1, -1, -1)], 1)
        q = self.coord_head(coord_in)
        coords = q.reshape(n, cfg.num_parts, 2)
        out = {"voxel": voxel, "trunk": v, "ncf": ncf, "coordinates": coords}
        if occ is not None:
            out["occupancy"] = occ
        if debug:
            dbg.update(conv4=u, bev=bev, conv5=c5, hm1=b, coord_in=coord_in)
            out.update(dbg)
        return out


# Extra intermediates of forward(debug=True), in order:
#   img_feat  vimg_feat(voxel)              [N, dim, Nh, Nw, Nl]
#   conv1     conv1(voxel)                  [N, dim, Nh, Nw, Nl]
#   conv2_res conv2(v) + v                  [N, dim, Nh, Nw, Nl]
#   conv3_res conv3(v) + v                  [N, dim, Nh, Nw, Nl]
#   hourglass3d hg_conv3d(v) (before + v)   [N, dim, Nh, Nw, Nl]
#   conv4     conv4(cat(v, img_feat*occ))   [N, dim, Nh, Nw, Nl]
#   bev       pooled + reshaped             [N, dim*Nh/4, Nw, Nl]
#   conv5     conv5(bev)                    [N, 64, Nw, Nl]
#   hm1       hm1(conv5) (before permute)   [N, 64, Nw, Nl]
#   coord_in  cat(ncf, xmap, zmap)          [N, parts+2, Nl, Nw]
DEBUG_STAGES = ("img_feat", "conv1", "conv2_res", "conv3_res", "hourglass3d", "conv4", "bev", "conv5", "hm1",
                "coord_in")


def official_state_dict(model: nn.Module):
    """state_dict in the official layout (includes num_batches_tracked)."""
    return model.state_dict()
