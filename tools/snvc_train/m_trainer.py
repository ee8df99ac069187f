"""The training loop of the main-scale network M: frames built in worker processes (m_sample), Adam with warm-up
and cosine decay (trainer.lr_at), validation losses, atomic checkpoints every few minutes, --resume, export to the
snvc weight format (model "snvc-m").

A run directory holds checkpoint.pt (model, optimiser, iteration, settings), model.safetensors (the latest export)
and train_log.jsonl (one JSON line per log / validation event). Sample s is frame ids[perm[s % n]] with a
permutation fixed by the seed per pass, so a run is deterministic given the seed and continues exactly on --resume.
"""
import json
import os
import time

import numpy as np
import torch

from snvc_ref.main_model import MainNet, export_main_weights, load_main_weights

from .m_losses import total_loss
from .m_sample import FrameSampleBuilder
from .trainer import RangeSampler, atomic_torch_save, log_progress, lr_at

VERSION = "snvc-train-m 1"


class FrameDataset(torch.utils.data.Dataset):
    def __init__(self, builder, seed, shuffle=True):
        self.b, self.seed, self.shuffle = builder, seed, shuffle

    def __len__(self):
        return 1 << 40

    def __getitem__(self, s):
        n = len(self.b.ids)
        if not self.shuffle:
            return self.b.build(s % n)
        perm = np.random.default_rng([self.seed, s // n]).permutation(n)
        return self.b.build(int(perm[s % n]))


def collate(items):
    out = {}
    for k in ("left", "right", "P2", "depth", "cls"):
        out[k] = torch.from_numpy(np.stack([it[k] for it in items]))
    out["fub"] = torch.tensor([float(it["fub"]) for it in items], dtype=torch.float64)
    out["pos"] = [torch.from_numpy(it["pos"]) for it in items]
    out["corners"] = [torch.from_numpy(it["corners"]) for it in items]
    out["centerness"] = [torch.from_numpy(it["centerness"]) for it in items]
    out["ids"] = [it["id"] for it in items]
    return out


def forward(model, batch):
    return model(batch["left"], batch["right"], batch["P2"].double(), batch["fub"])


class MainTrainer:
    def __init__(self, args, cfg, train_ids, val_ids, log=print):
        self.a, self.cfg, self.train_ids, self.val_ids, self.log = args, cfg, train_ids, val_ids, log

    def settings(self):
        a = self.a
        return dict(config=self.cfg.to_json(), seed=a.seed, batch=a.batch, iters=a.iters, lr=a.lr, warmup=a.warmup,
                    data=os.path.abspath(a.data), train_split=a.train_split, n_train=len(self.train_ids),
                    init=a.init and os.path.abspath(a.init))

    def load_init(self, model, opt, path):
        """Weights of another run: its checkpoint.pt (with Adam's moments, so the first steps do not jolt every
        weight by the learning rate) or an snvc-m weight file; a different config is refused by name."""
        if path.endswith(".safetensors"):
            cfg, src = load_main_weights(path)
            if cfg.to_json() != self.cfg.to_json():
                raise ValueError(f"--init {path}: its config differs from preset {self.a.preset}'s")
            model.load_state_dict(src.state_dict(), strict=True)
            return
        ck = torch.load(path)
        if ck.get("settings", {}).get("config") != self.cfg.to_json():
            raise ValueError(f"--init {path}: its config differs from preset {self.a.preset}'s")
        model.load_state_dict(ck["model"], strict=True)
        opt.load_state_dict(ck["optimizer"])

    def run(self):
        a, cfg = self.a, self.cfg
        os.makedirs(a.out, exist_ok=True)
        ckpt_path = os.path.join(a.out, "checkpoint.pt")
        torch.manual_seed(a.seed)
        torch.set_num_threads(a.threads)
        model = MainNet(cfg)
        opt = torch.optim.Adam(model.parameters(), lr=a.lr)
        start_it, elapsed_before = 0, 0.0
        if a.resume:
            ck = torch.load(ckpt_path)
            diff = [k for k in ck["settings"] if ck["settings"][k] != self.settings().get(k)]
            if diff:
                raise ValueError(f"{ckpt_path}: was made with different settings ({', '.join(diff)}); "
                                 "start a new --out or pass the same options")
            model.load_state_dict(ck["model"])
            opt.load_state_dict(ck["optimizer"])
            start_it, elapsed_before = ck["iteration"], ck["elapsed_s"]
            self.log(f"train-m: resumed {ckpt_path} at iteration {start_it} ({elapsed_before / 60:.1f} min trained)")
        elif a.init:
            self.load_init(model, opt, a.init)
            self.log(f"train-m: starting from {a.init}")
        model.train()
        train_b = FrameSampleBuilder(os.path.join(a.data, "training"), self.train_ids, cfg)
        val_b = FrameSampleBuilder(os.path.join(a.data, "training"), self.val_ids[:a.val_frames], cfg)
        loader = torch.utils.data.DataLoader(
            FrameDataset(train_b, a.seed), batch_size=a.batch, sampler=RangeSampler(start_it * a.batch, a.iters * a.batch),
            num_workers=a.workers, collate_fn=collate, prefetch_factor=2 if a.workers else 2)
        logf = open(os.path.join(a.out, "train_log.jsonl"), "a")
        t0 = last_ckpt = time.time()
        it = start_it
        sums, n, tr = {}, 0, time.time()

        def elapsed():
            return elapsed_before + time.time() - t0

        def save(final=False):
            atomic_torch_save(dict(model=model.state_dict(), optimizer=opt.state_dict(), iteration=it,
                                   elapsed_s=elapsed(), settings=self.settings(), version=VERSION), ckpt_path)
            meta = {"snvc_training": json.dumps(dict(tool=VERSION, iterations=it, batch=a.batch, seed=a.seed,
                                                     wall_time_s=round(elapsed(), 1), train_frames=len(self.train_ids),
                                                     torch=torch.__version__, data=os.path.abspath(a.data),
                                                     init=a.init and os.path.basename(a.init)))}
            export_main_weights(model, os.path.join(a.out, "model.safetensors"), meta)
            self.log(f"train-m: {'final ' if final else ''}checkpoint at iteration {it} -> {ckpt_path}")

        def validate():
            model.eval()
            vsum, vn = {}, 0
            with torch.no_grad():
                for s in range(len(val_b.ids)):
                    b = collate([val_b.build(s)])
                    _, parts = total_loss(cfg, forward(model, b), b)
                    for k, v in parts.items():
                        vsum[k] = vsum.get(k, 0.0) + v
                    vn += 1
            model.train()
            res = {k: v / max(vn, 1) for k, v in vsum.items()}
            logf.write(json.dumps(dict(event="val", iteration=it, elapsed_s=round(elapsed(), 1), **res)) + "\n")
            logf.flush()
            self.log(f"train-m: val @ {it} ({vn} frames): " + " ".join(f"{k} {v:.4f}" for k, v in res.items()))

        stopped = False
        for batch in loader:
            for g in opt.param_groups:
                g["lr"] = lr_at(it, a.lr, a.iters, a.warmup)
            loss, parts = total_loss(cfg, forward(model, batch), batch)
            if not torch.isfinite(loss):
                raise FloatingPointError(f"loss is {float(loss)} at iteration {it} ({parts}; frames {batch['ids']})")
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            it += 1
            for k, v in dict(parts, total=float(loss.detach())).items():
                sums[k] = sums.get(k, 0.0) + v
            n += 1
            if it % a.log_every == 0 or it == a.iters:
                log_progress(self.log, logf, "train-m", "frames", it, a.iters, sums, n, time.time() - tr, a.batch,
                             opt.param_groups[0]["lr"], elapsed())
                sums, n, tr = {}, 0, time.time()
            if a.val_every and it % a.val_every == 0 and it < a.iters:
                validate()
            if time.time() - last_ckpt >= a.checkpoint_minutes * 60:
                save()
                last_ckpt = time.time()
            if it < a.iters and ((a.max_minutes and time.time() - t0 >= a.max_minutes * 60) or it == a.stop_at):
                stopped = True
                break
        if a.val_frames:
            validate()
        save(final=not stopped)
        if stopped:
            self.log(f"train-m: stopped at iteration {it} (--max-minutes / --stop-at); continue with --resume")
        logf.close()
        return it
