"""The V-A training loop: data in worker processes, Adam with warm-up + cosine decay, periodic validation,
checkpoints every few minutes (atomic), --resume, export to the snvc weight format.

A run directory holds checkpoint.pt (model, optimiser, iteration, settings), model.safetensors (the latest export)
and train_log.jsonl (one JSON line per log/validation event).
"""
import json
import math
import os
import time

import numpy as np
import torch

import snvc_ref_geometry as geo
from snvc_ref import safetensors_io as st
from snvc_ref.config import Config
from snvc_ref.model import VernierScale
from snvc_ref.safetensors_io import file_sha256

from .gv_cache import GVCache
from .losses import mask_loss, total_loss
from .sample import SampleBuilder, part_targets

VERSION = "snvc-train 1"
BOX_KEYS = ("h", "w", "l", "x", "y", "z", "ry")


class SampleDataset(torch.utils.data.Dataset):
    """Index = global sample number; see SampleBuilder. cycle > 0: sample s is sample s % cycle (a fixed set of
    proposals, noise included, seen over and over: the overfitting check of --fixed-samples)."""

    def __init__(self, builder, fixed=None, cycle=0):
        self.builder = builder
        self.fixed = fixed      # for validation: a list of (sample number, instance index)
        self.cycle = cycle

    def __len__(self):
        return len(self.fixed) if self.fixed is not None else 1 << 40

    def __getitem__(self, s):
        if self.fixed is not None:
            num, idx = self.fixed[s]
            return self.builder.build(num, idx)
        return self.builder.build(s % self.cycle if self.cycle else s)


class RangeSampler(torch.utils.data.Sampler):
    def __init__(self, start, stop):
        self.start, self.stop = start, stop

    def __iter__(self):
        return iter(range(self.start, self.stop))

    def __len__(self):
        return self.stop - self.start


def collate(items):
    out = {}
    for k in items[0]:
        a = np.stack([it[k] for it in items])
        out[k] = torch.from_numpy(a.astype(np.int64) if k in ("occ", "left_mask", "right_mask") else a)
    return out


def run_model(model, batch):
    """V-A on its crops and grids, or V-S on its sampled voxel."""
    if "voxel" in batch:
        return model.forward_voxel(batch["voxel"])
    return model(batch["left_crop"], batch["right_crop"], batch["left_grid"], batch["right_grid"])


def kaiming_init(model):
    """docs/spec/va_model.md §5.4: Conv2d/Conv3d kaiming-normal (fan_out, relu), norm gamma 1 beta 0."""
    for m in model.modules():
        if isinstance(m, (torch.nn.Conv2d, torch.nn.Conv3d, torch.nn.ConvTranspose2d, torch.nn.ConvTranspose3d)):
            torch.nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            if m.bias is not None:
                torch.nn.init.zeros_(m.bias)
        elif isinstance(m, (torch.nn.BatchNorm2d, torch.nn.BatchNorm3d, torch.nn.GroupNorm)):
            torch.nn.init.ones_(m.weight)
            torch.nn.init.zeros_(m.bias)


def init_coordinate_prior(model, cfg, db):
    """Start the coordinate head at the copy-the-proposal answer: its last conv's bias = logit of the normalised
    part coordinates of a box that equals its proposal (the train split's mean car size), its weights 0 (they
    get gradients from the first step; the layers below from the second).
    From Kaiming initialisation the sigmoid outputs start scattered over (0, 1), an L1 of ~0.25 against targets
    that the prior already meets within the proposal noise (~0.07); from the prior every step refines."""
    dims = np.mean([[lab[k] for k in ("h", "w", "l")] for _, lab in db.items], axis=0)
    box = dict(h=float(dims[0]), w=float(dims[1]), l=float(dims[2]), x=0.0, y=1.6, z=15.0, ry=0.0)
    _, q, _ = part_targets(box, box, cfg.to_dict(), cfg.num_parts, 1)
    q = np.clip(q.reshape(-1).astype(np.float64), 1e-3, 1 - 1e-3)       # channel 2p + c = part p, coordinate c
    last = model.coord_head[-2]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(torch.from_numpy(np.log(q / (1 - q))).to(last.bias.dtype))


def lr_at(it, base, iters, warmup):
    if it < warmup:
        return base * (it + 1) / warmup
    t = (it - warmup) / max(1, iters - warmup)
    return base * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * min(t, 1.0))))


def box_of(a):
    return {k: float(v) for k, v in zip(BOX_KEYS, a)}


def bev_errors(box, gt):
    return math.hypot(box["x"] - gt["x"], box["z"] - gt["z"]), abs(geo.wrap_pi(box["ry"] - gt["ry"]))


def set_train_mode(model, freeze_bn):
    """Training mode; with freeze_bn every BatchNorm stays in eval mode (normalises with its stored statistics, which
    no longer change; its affine weight and bias still learn), so training computes exactly what inference does."""
    model.train()
    if freeze_bn:
        for m in model.modules():
            if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
                m.eval()


def use_batch_renorm(model, rmax=3.0, dmax=5.0):
    """Batch Renormalization (Ioffe 2017) in every BatchNorm: in training, x_hat = (x - mu_B) / sigma_B * r + d with
    r = sigma_B / sigma, d = (mu_B - mu) / sigma (no gradient through r, d; clipped to [1/rmax, rmax], [-dmax, dmax]),
    mu, sigma the running statistics. Unclipped, that is (x - mu) / sigma, what inference computes, while the
    gradients still see the batch statistics as in BatchNorm, so training at BatchNorm's learning rates stays stable
    with batches of a few proposals. Parameters and buffers are unchanged (the state_dict is the model's)."""
    import types

    def forward(self, x):
        if not self.training:
            return torch.nn.functional.batch_norm(x, self.running_mean, self.running_var, self.weight, self.bias,
                                                  False, 0.0, self.eps)
        dims = [0] + list(range(2, x.dim()))
        shape = [1, -1] + [1] * (x.dim() - 2)
        var, mu = torch.var_mean(x, dims, unbiased=False)
        sigma = (var + self.eps).sqrt()
        run_sigma = (self.running_var + self.eps).sqrt()
        r = (sigma.detach() / run_sigma).clamp(1.0 / rmax, rmax)
        d = ((mu.detach() - self.running_mean) / run_sigma).clamp(-dmax, dmax)
        y = (x - mu.view(shape)) / sigma.view(shape) * r.view(shape) + d.view(shape)
        with torch.no_grad():
            n = x.numel() / x.size(1)
            m = self.momentum
            self.running_mean.mul_(1 - m).add_(m * mu)
            self.running_var.mul_(1 - m).add_(m * var * n / max(n - 1, 1))
        return y * self.weight.view(shape) + self.bias.view(shape)

    for mod in model.modules():
        if isinstance(mod, torch.nn.modules.batchnorm._BatchNorm):
            mod.forward = types.MethodType(forward, mod)


def load_init(model, opt, path):
    """Weights to start from: a checkpoint.pt of another run (its Adam moments too: a fresh Adam's first steps move
    every weight by about the learning rate, which a network with frozen BatchNorm does not survive) or an snvc
    weight file."""
    if path.endswith(".safetensors"):
        _, src = st.load_weights(path)
        model.load_state_dict(src.state_dict(), strict=True)
        return
    ck = torch.load(path)
    model.load_state_dict(ck["model"], strict=True)
    if "optimizer" in ck:
        opt.load_state_dict(ck["optimizer"])


def validate(model, loader, cfg, weights, freeze_bn=False):
    """Mean losses and the BEV centre / rotation error before and after decoding + registration
    (docs/spec/va_model.md §4)."""
    model.eval()
    sums, n = {}, 0
    before_c, after_c, before_r, after_r = [], [], [], []
    cdict = cfg.to_dict()
    with torch.inference_mode():
        for batch in loader:
            out = run_model(model, batch)
            _, parts = total_loss(out, batch, weights)
            b = len(batch["ncf"])
            for k, v in parts.items():
                sums[k] = sums.get(k, 0.0) + v * b
            n += b
            if cfg.num_parts == 9:
                for i in range(b):
                    prop, gt = box_of(batch["proposal"][i]), box_of(batch["gt"][i])
                    r = geo.refine(prop, cdict, out["ncf"][i].numpy(), out["coordinates"][i].numpy())
                    ref = dict(prop, x=r["x"], z=r["z"], ry=r["ry"])
                    c0, r0 = bev_errors(prop, gt)
                    c1, r1 = bev_errors(ref, gt)
                    before_c.append(c0), after_c.append(c1), before_r.append(r0), after_r.append(r1)
    set_train_mode(model, freeze_bn)
    res = {k: v / max(n, 1) for k, v in sums.items()}
    if before_c:
        res.update(centre_before_m=float(np.mean(before_c)), centre_after_m=float(np.mean(after_c)),
                   centre_after_median_m=float(np.median(after_c)),
                   ry_before_deg=math.degrees(float(np.mean(before_r))), ry_after_deg=math.degrees(float(np.mean(after_r))))
    return res


def recalibrate_bn(model, loader, log):
    """Precise BN: replace every BatchNorm's running statistics by their average over the loader's batches, the
    weights frozen (forward passes in training mode, no gradients). The running averages of training lag the moving
    weights (momentum 0.1 over batches of a few proposals), and inference folds exactly these statistics."""
    bns = [m for m in model.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    saved = [m.momentum for m in bns]
    for m in bns:
        m.reset_running_stats()
        m.momentum = None        # cumulative average over the batches seen
    model.train()
    n = 0
    with torch.no_grad():
        for batch in loader:
            run_model(model, batch)
            n += 1
    for m, mom in zip(bns, saved):
        m.momentum = mom
    log(f"train: BatchNorm statistics recalibrated over {n} batches ({len(bns)} layers)")


def log_progress(log, logf, prefix, unit, it, iters, sums, n, dt, batch, lr, elapsed_s):
    """The progress line (means of the running sums, rate, ETA) and its train_log.jsonl event."""
    means = {k: v / n for k, v in sums.items()}
    rate = n * batch / dt
    log(f"{prefix}: it {it}/{iters} " + " ".join(f"{k} {v:.4f}" for k, v in means.items()) +
        f" lr {lr:.2e} {rate:.2f} {unit}/s eta {(iters - it) * batch / rate / 60:.1f} min")
    logf.write(json.dumps(dict(event="train", iteration=it, elapsed_s=round(elapsed_s, 1),
                               **{f"{unit}_per_s": rate}, lr=lr, **means)) + "\n")
    logf.flush()


def atomic_torch_save(obj, path):
    tmp = path + ".tmp"
    torch.save(obj, tmp)
    os.replace(tmp, path)


class Trainer:
    def __init__(self, args, train_db, val_db, log=print):
        self.a = args
        self.log = log
        self.cfg = Config.from_dict(json.loads(args.config_json)) if args.config_json else None
        self.train_db, self.val_db = train_db, val_db
        self.bn_done = False

    def run(self):
        a = self.a
        os.makedirs(a.out, exist_ok=True)
        ckpt_path = os.path.join(a.out, "checkpoint.pt")
        torch.manual_seed(a.seed)
        torch.set_num_threads(a.threads)
        cfg = self.cfg
        model = VernierScale(cfg)
        kaiming_init(model)
        if a.coordinate_prior:
            init_coordinate_prior(model, cfg, self.train_db)
        opt = torch.optim.Adam(model.parameters(), lr=a.lr, weight_decay=a.weight_decay)
        # --w-mask: the silhouette probe, a 1x1 conv on HRNet's features (training only, not exported), with its
        # own Adam so that --init can bring another run's optimiser state for the network alone.
        probe = probe_opt = None
        if a.w_mask > 0:
            probe = torch.nn.Conv2d(cfg.voxel_channels() // 2, 1, 1)
            probe_opt = torch.optim.Adam(probe.parameters(), lr=a.lr)
        if a.init and not a.resume:
            load_init(model, opt, a.init)
            self.log(f"train: initialised from {a.init}")
        start_it, elapsed_before = 0, 0.0
        if a.resume:
            ck = torch.load(ckpt_path)
            # Keys a checkpoint of an older tool version lacks are not compared.
            diff = [k for k in ck["settings"] if ck["settings"][k] != self.settings().get(k)]
            if diff:
                raise ValueError(f"{ckpt_path}: was made with different settings ({', '.join(diff)}); "
                                 "start a new --out or pass the same options")
            model.load_state_dict(ck["model"])
            opt.load_state_dict(ck["optimizer"])
            if probe is not None:
                probe.load_state_dict(ck["mask_probe"])
                probe_opt.load_state_dict(ck["mask_probe_optimizer"])
            start_it, elapsed_before = ck["iteration"], ck["elapsed_s"]
            self.bn_done = bool(ck.get("bn_recalibrated", False))
            self.log(f"train: resumed {ckpt_path} at iteration {start_it} ({elapsed_before / 60:.1f} min trained)")
        gv = None
        if a.m_weights:
            gv = GVCache(self.train_db.root, a.gv_cache, a.m_weights)
            ch = gv.get(self.train_db.items[0][0]).shape[0]
            if ch != cfg.voxel_channels():
                raise ValueError(f"{a.m_weights}: M's GV has {ch} channels, V-S preset {a.preset} takes "
                                 f"{cfg.voxel_channels()} (2 * hrnet_width)")
            todo = sorted({f for f, _ in self.train_db.items} | {f for f, _ in self.val_db.items})
            if gv.fill(todo, self.log):
                self.log(f"train: GV cache {a.gv_cache} complete")
        builder = SampleBuilder(self.train_db, cfg, a.noise, a.seed, a.sigma, gv is None, gv, probe is not None)
        if (a.freeze_bn or a.batch_renorm) and not a.resume and a.bn_batches > 0:
            # The statistics the frozen layers will use from now on: precise BN over samples past the schedule's.
            start = (a.iters + a.bn_batches) * a.batch
            recalibrate_bn(model, torch.utils.data.DataLoader(
                SampleDataset(builder), batch_size=a.batch, sampler=RangeSampler(start, start + a.bn_batches * a.batch),
                num_workers=a.workers, collate_fn=collate), self.log)
            self.bn_done = True
        if a.batch_renorm:
            use_batch_renorm(model)
        set_train_mode(model, a.freeze_bn)
        loader = torch.utils.data.DataLoader(
            SampleDataset(builder, cycle=a.fixed_samples), batch_size=a.batch,
            sampler=RangeSampler(start_it * a.batch, a.iters * a.batch),
            num_workers=a.workers, collate_fn=collate, persistent_workers=False, prefetch_factor=4 if a.workers else 2)
        vbuilder = SampleBuilder(self.val_db, cfg, a.noise, a.seed + 1_000_003, a.sigma, gv is None, gv)
        vrng = np.random.default_rng(a.seed + 7)
        fixed = [(i, int(vrng.integers(len(self.val_db)))) for i in range(a.val_samples)]
        vloader = torch.utils.data.DataLoader(SampleDataset(vbuilder, fixed), batch_size=a.batch, num_workers=0,
                                              collate_fn=collate)
        log_path = os.path.join(a.out, "train_log.jsonl")
        logf = open(log_path, "a")
        t0 = time.time()
        last_ckpt = t0
        it = start_it
        run_sums, run_n, run_t = {}, 0, time.time()

        def elapsed():
            return elapsed_before + time.time() - t0

        def save(final=False):
            extra = {} if probe is None else dict(mask_probe=probe.state_dict(),
                                                  mask_probe_optimizer=probe_opt.state_dict())
            atomic_torch_save(dict(model=model.state_dict(), optimizer=opt.state_dict(), iteration=it,
                                   elapsed_s=elapsed(), settings=self.settings(), version=VERSION,
                                   bn_recalibrated=self.bn_done, **extra), ckpt_path)
            st.export_weights(model, os.path.join(a.out, "model.safetensors"), self.export_metadata(it, elapsed()))
            self.log(f"train: {'final ' if final else ''}checkpoint at iteration {it} -> {ckpt_path}, "
                     f"{os.path.join(a.out, 'model.safetensors')}")

        def do_validate():
            res = validate(model, vloader, cfg, a.loss_weights, a.freeze_bn)
            res.update(event="val", iteration=it, elapsed_s=round(elapsed(), 1))
            logf.write(json.dumps(res) + "\n")
            logf.flush()
            msg = " ".join(f"{k} {v:.4f}" for k, v in res.items() if k not in ("event", "iteration", "elapsed_s"))
            self.log(f"train: val @ {it}: {msg}")

        stopped_early = False
        for batch in loader:
            for g in opt.param_groups + (probe_opt.param_groups if probe_opt else []):
                g["lr"] = lr_at(it, a.lr, a.iters, a.warmup)
            out = run_model(model, batch)
            loss, parts = total_loss(out, batch, a.loss_weights)
            if probe is not None:
                m = 0.5 * (mask_loss(probe(out["feat_left"]), batch["left_mask"]) +
                           mask_loss(probe(out["feat_right"]), batch["right_mask"]))
                parts["mask"] = float(m.detach())
                loss = loss + a.w_mask * m
            if not torch.isfinite(loss):
                raise FloatingPointError(f"loss is {float(loss)} at iteration {it} ({parts})")
            opt.zero_grad(set_to_none=True)
            if probe is not None:
                probe_opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            if probe is not None:
                probe_opt.step()
            it += 1
            for k, v in dict(parts, total=float(loss.detach())).items():
                run_sums[k] = run_sums.get(k, 0.0) + v
            run_n += 1
            if it % a.log_every == 0 or it == a.iters:
                log_progress(self.log, logf, "train", "samples", it, a.iters, run_sums, run_n, time.time() - run_t,
                             a.batch, opt.param_groups[0]["lr"], elapsed())
                run_sums, run_n, run_t = {}, 0, time.time()
            if a.val_every and it % a.val_every == 0 and it < a.iters:
                do_validate()
            if time.time() - last_ckpt >= a.checkpoint_minutes * 60:
                save()
                last_ckpt = time.time()
            if it < a.iters and ((a.max_minutes and time.time() - t0 >= a.max_minutes * 60) or it == a.stop_at):
                stopped_early = True
                break
        if not stopped_early and a.bn_batches > 0 and not a.freeze_bn and not a.batch_renorm:
            if self.bn_done:
                self.log("train: BatchNorm statistics already recalibrated in this checkpoint")
            else:
                start = a.iters * a.batch   # samples never used for a gradient step
                recalibrate_bn(model, torch.utils.data.DataLoader(
                    SampleDataset(builder), batch_size=a.batch, sampler=RangeSampler(start, start + a.bn_batches * a.batch),
                    num_workers=a.workers, collate_fn=collate), self.log)
                self.bn_done = True
        do_validate()
        save(final=not stopped_early)
        if stopped_early:
            self.log(f"train: stopped at iteration {it} (--max-minutes / --stop-at); continue with --resume")
        logf.close()
        return it

    def settings(self):
        """What a resumed run must share with the checkpoint."""
        a = self.a
        return dict(config=a.config_json, seed=a.seed, batch=a.batch, iters=a.iters, lr=a.lr, warmup=a.warmup,
                    noise=a.noise, sigma=a.sigma, loss_weights=a.loss_weights, weight_decay=a.weight_decay,
                    data=os.path.abspath(a.data), train_split=a.train_split, n_train=len(self.train_db),
                    init=a.init and os.path.abspath(a.init), freeze_bn=a.freeze_bn, bn_batches=a.bn_batches,
                    batch_renorm=a.batch_renorm, fixed_samples=a.fixed_samples,
                    m_weights=a.m_weights and file_sha256(a.m_weights), coordinate_prior=a.coordinate_prior,
                    mask_weight=a.w_mask)

    def export_metadata(self, it, elapsed_s):
        a = self.a
        return {"snvc_training": json.dumps(dict(tool=VERSION, iterations=it, batch=a.batch, seed=a.seed,
                                                 wall_time_s=round(elapsed_s, 1), noise=a.noise, sigma=a.sigma,
                                                 loss_weights=a.loss_weights, train_instances=len(self.train_db),
                                                 init=a.init and os.path.basename(a.init), freeze_bn=a.freeze_bn,
                                                 batch_renorm=a.batch_renorm, coordinate_prior=a.coordinate_prior,
                                                 mask_weight=a.w_mask,
                                                 torch=torch.__version__,
                                                 m_weights=a.m_weights and os.path.basename(a.m_weights),
                                                 m_weights_sha256=a.m_weights and file_sha256(a.m_weights),
                                                 data=os.path.abspath(a.data)))}
