"""Training losses of the main-scale network M (docs/spec/main_scale.md §13.1), all weights 1:
  depth        smooth-L1 (beta 1), mean over the pixels whose target is known (m_sample.depth_target);
  cls          sigmoid focal loss (gamma 2, alpha 0.25) over every (heading, class, cell) output, summed and divided
               by (number of positives in the batch + 10);
  reg          the 8 corners decoded from the anchor and bbox_reg (as detect/postprocess decodes: centre offsets in
               metres, log size ratios, heading 2 pi a / A + (pi / A) tanh r) against the assigned box's corners, both
               relative to the anchor point; smooth-L1 (beta 1/9) mean over the 24 values, then the mean over the
               positives weighted by their centerness targets (DSGN's corner-8 sine quirk is dropped);
  centerness   binary cross-entropy with logits at the positives' heading channel, mean.
"""
import math

import torch
import torch.nn.functional as F


def focal_sum(logits, labels, gamma=2.0, alpha=0.25, eps=1e-7):
    p = torch.sigmoid(logits)
    pos = -alpha * (1 - p) ** gamma * torch.log(p + eps)
    neg = -(1 - alpha) * p ** gamma * torch.log(1 - p + eps)
    return (labels * pos + (1 - labels) * neg).sum()


def decode_corners(cfg, reg, c, a):
    """reg [P, 6 + A] of the positives' class, c, a [P] -> corners [P, 8, 3] relative to the anchor points."""
    A = cfg.num_headings
    sizes = torch.tensor(cfg.anchor_sizes, dtype=reg.dtype)[c]            # [P, 3] h, w, l
    ay = torch.zeros_like(c, dtype=reg.dtype)                             # anchor point y is the anchor's centre
    r = reg[torch.arange(len(a)), 6 + a]
    theta = 2 * math.pi * a.to(reg.dtype) / A + (math.pi / A) * torch.tanh(r)
    h, w, l = (sizes[:, k] * torch.exp(reg[:, 3 + k]) for k in range(3))
    x, yc, z = reg[:, 0], ay + reg[:, 1], reg[:, 2]
    cs, sn = torch.cos(theta), torch.sin(theta)
    out = []
    for yo in (h / 2, -h / 2):
        for sx, sz in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
            xo, zo = sx * l / 2, sz * w / 2
            out.append(torch.stack([x + cs * xo + sn * zo, yc + yo, z - sn * xo + cs * zo], -1))
    return torch.stack(out, 1)


def total_loss(cfg, out, batch):
    """out: MainNet's dict (bbox_cls, bbox_reg, bbox_centerness, depth); batch: collated m_sample items (pos, corners,
    centerness are lists per sample). Returns (total, dict of floats)."""
    A = cfg.num_headings
    d_t = batch["depth"]
    known = d_t > 0
    depth = F.smooth_l1_loss(out["depth"][known], d_t[known], beta=1.0) if known.any() else out["depth"].sum() * 0
    npos = sum(len(p) for p in batch["pos"])
    cls = focal_sum(out["bbox_cls"], batch["cls"]) / (npos + 10)
    regs, ctrs = [], []
    for n, (pos, tgt, ctr) in enumerate(zip(batch["pos"], batch["corners"], batch["centerness"])):
        if len(pos) == 0:
            continue
        c, a, i, j = pos.T
        ch = (c[:, None] * (6 + A) + torch.arange(6 + A)[None, :])           # [P, 6 + A] channels
        reg = out["bbox_reg"][n][ch, i[:, None], j[:, None]]                # [P, 6 + A]
        pred = decode_corners(cfg, reg, c, a)
        per = F.smooth_l1_loss(pred, tgt, beta=1.0 / 9, reduction="none").mean((1, 2))   # [P]
        regs.append((per, ctr))
        logit = out["bbox_centerness"][n][a, i, j]
        ctrs.append(F.binary_cross_entropy_with_logits(logit, ctr, reduction="none"))
    if regs:
        per = torch.cat([r for r, _ in regs])
        wts = torch.cat([w for _, w in regs])
        reg_l = (per * wts).sum() / wts.sum().clamp(min=1e-6)
        ctr_l = torch.cat(ctrs).mean()
    else:
        reg_l = out["bbox_reg"].sum() * 0
        ctr_l = out["bbox_centerness"].sum() * 0
    total = depth + cls + reg_l + ctr_l
    parts = dict(depth=depth, cls=cls, reg=reg_l, centerness=ctr_l)
    return total, dict({k: float(v.detach()) for k, v in parts.items()}, positives=npos)
