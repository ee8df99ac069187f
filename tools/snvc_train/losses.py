"""Training losses of V-A (docs/spec/va_model.md §5.4) and their default weights.

total = w_ncf * ncf + w_occ * occupancy + w_coord * coordinates, with
  ncf          per part, 0.5 * (MSE over target > 0 pixels + MSE over target == 0 pixels), mean over parts
               (the official VoxelMSELossWeighted; plain MSE over the mostly-zero maps learns the peaks slowly);
  occupancy    focal loss on the sigmoid output, gamma 2, alpha 0.25, mean over voxels whose label is not -1;
  coordinates  L1 between predicted and target normalised part coordinates, mean.
Default weights 1 / 1 / 1: the official combination used w_coord 0.1, but the refined box is decoded from the
coordinates alone (docs/spec/va_model.md §4.2), and with a CPU's training budget the coordinates are what must
converge first.
"""
import torch

DEFAULT_WEIGHTS = dict(ncf=1.0, occupancy=1.0, coordinates=1.0)


def ncf_loss(pred, target):
    """pred, target [N, K, N_l, N_w]."""
    pos = (target > 0).float()
    neg = 1.0 - pos
    err = (pred - target) ** 2
    dims = (0, 2, 3)
    pos_mse = (err * pos).sum(dims) / pos.sum(dims).clamp(min=1.0)
    neg_mse = (err * neg).sum(dims) / neg.sum(dims).clamp(min=1.0)
    return (0.5 * (pos_mse + neg_mse)).mean()


def focal_loss(prob, label, gamma=2.0, alpha=0.25, eps=1e-7):
    """prob [N, 1, H, W, L] sigmoid output; label [N, H, W, L] in {-1, 0, 1}."""
    p = prob[:, 0]
    pos = (label == 1).float()
    neg = (label == 0).float()
    lp = -alpha * (1 - p) ** gamma * torch.log(p + eps)
    ln = -(1 - alpha) * p ** gamma * torch.log(1 - p + eps)
    n = (pos + neg).sum().clamp(min=1.0)
    return (lp * pos + ln * neg).sum() / n


def coordinate_loss(pred, target):
    return (pred - target).abs().mean()


def mask_loss(logits, label):
    """Silhouette probe (with --w-mask): logits [N, 1, h, w], label [N, h, w] in {-1, 0, 1}; binary cross-entropy,
    0.5 * (mean over label 1 + mean over label 0), so the few car pixels of a far car weigh as much as the rest."""
    x = logits[:, 0]
    pos, neg = (label == 1).float(), (label == 0).float()
    bce = torch.nn.functional.binary_cross_entropy_with_logits(x, pos, reduction="none")
    return 0.5 * ((bce * pos).sum() / pos.sum().clamp(min=1.0) + (bce * neg).sum() / neg.sum().clamp(min=1.0))


def total_loss(out, batch, weights):
    parts = dict(ncf=ncf_loss(out["ncf"], batch["ncf"]),
                 coordinates=coordinate_loss(out["coordinates"], batch["coords"]))
    if "occ" in batch:
        parts["occupancy"] = focal_loss(out["occupancy"], batch["occ"])
    total = sum(weights[k] * v for k, v in parts.items())
    return total, {k: float(v.detach()) for k, v in parts.items()}
