#!/usr/bin/python3
"""Train the SNVC V-A network (the PyTorch reference, tools/snvc_ref) on a KITTI-layout dataset with ESA proposals;
with --m-weights, train V-S instead: V's trunk and heads on the trained, frozen M's geometric volume.

usage: /usr/bin/python3 tools/train_va.py --data DIR --out RUN_DIR [--preset tiny] [--iters N] [--resume] ...
       /usr/bin/python3 tools/train_va.py --m-weights M.safetensors --gv-cache GV_DIR --data DIR --out RUN_DIR ...

DIR holds training/{image_2,image_3,calib,label_2,velodyne} and ImageSets/{train,val}.txt (what snvc-synth writes,
and the KITTI object layout). Every iteration draws --batch ground-truth cars of the train split at random and
perturbs each by independent Gaussian noise (the ESA proposals; --noise-* in metres, rotation in degrees); crops,
grids and targets are built as tools/snvc_train/sample.py documents. RUN_DIR gets checkpoint.pt (every
--checkpoint-minutes and at the end), model.safetensors (the snvc weight file, exported with every checkpoint)
and train_log.jsonl. A run is deterministic given --seed (sample s depends only on the seed and s) and continues
with --resume after a stop or --max-minutes. V-S (docs/spec/main_scale.md §14): each frame's GV is computed once by M
(PyTorch reference, inference mode) and cached in GV_DIR as float16 (tools/snvc_train/gv_cache.py); V-S has no
foreground head, so it needs no LiDAR and its loss is ncf + coordinates. Exit status 0 on success, 1 on a data or
training error, 2 on bad usage.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_ref.config import VS_MODEL_NAME, ConfigError, preset  # noqa: E402
from snvc_train.kitti import DataError, read_split  # noqa: E402
from snvc_train.losses import DEFAULT_WEIGHTS  # noqa: E402
from snvc_train.sample import DEFAULT_NOISE, InstanceDB  # noqa: E402
from snvc_train.trainer import Trainer  # noqa: E402


def parse(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="dataset root (training/, ImageSets/)")
    ap.add_argument("--out", required=True, help="run directory (created)")
    ap.add_argument("--preset", default="tiny", help="model preset: tiny (default) or paper")
    ap.add_argument("--train-split", default="train", help="ImageSets/<name>.txt to train on (default train)")
    ap.add_argument("--val-split", default="val", help="ImageSets/<name>.txt to validate on (default val)")
    ap.add_argument("--iters", type=int, default=3000, help="iterations of the whole schedule (default 3000)")
    ap.add_argument("--batch", type=int, default=4, help="proposals per iteration (default 4)")
    ap.add_argument("--lr", type=float, default=1e-3, help="peak Adam learning rate (default 1e-3)")
    ap.add_argument("--weight-decay", type=float, default=0.0, help="Adam weight decay (default 0)")
    ap.add_argument("--warmup", type=int, default=100, help="linear warm-up iterations (default 100)")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    for k in ("x", "y", "z", "h", "w", "l"):
        ap.add_argument(f"--noise-{k}", type=float, default=DEFAULT_NOISE[k],
                        help=f"proposal noise sigma on {k}, metres (default {DEFAULT_NOISE[k]})")
    ap.add_argument("--noise-ry", type=float, default=DEFAULT_NOISE["ry_deg"],
                    help=f"proposal noise sigma on rotation_y, degrees (default {DEFAULT_NOISE['ry_deg']})")
    ap.add_argument("--noise-depth-q", type=float, default=0.0,
                    help="the x and z sigmas grow with the car's depth z as (1 + Q z^2), at most 6x (M's stereo "
                         "error does: docs/vernier_error_budget.md); default 0 = the same at every depth")
    ap.add_argument("--sigma", type=int, default=1, help="part heatmap Gaussian sigma in grid cells (default 1)")
    for k, v in DEFAULT_WEIGHTS.items():
        ap.add_argument(f"--w-{k}", type=float, default=v, help=f"weight of the {k} loss (default {v})")
    ap.add_argument("--w-mask", type=float, default=0.0,
                    help="weight of the silhouette loss (default 0 = off): a 1x1 probe on HRNet's features of each "
                         "crop predicts which feature pixels' nearest LiDAR point lies in the ground-truth car "
                         "(training only; needs velodyne)")
    ap.add_argument("--workers", type=int, default=1, help="data-loading worker processes (default 1)")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="torch threads (default: all cores)")
    ap.add_argument("--val-samples", type=int, default=64, help="fixed validation proposals (default 64)")
    ap.add_argument("--val-every", type=int, default=500, help="validate every N iterations (default 500, 0 = end)")
    ap.add_argument("--log-every", type=int, default=20, help="progress line every N iterations (default 20)")
    ap.add_argument("--checkpoint-minutes", type=float, default=5.0, help="checkpoint period (default 5)")
    ap.add_argument("--max-minutes", type=float, default=0.0,
                    help="stop (with a checkpoint) after this many minutes of this invocation; 0 = no limit")
    ap.add_argument("--bn-batches", type=int, default=100,
                    help="after the last iteration, recompute the BatchNorm statistics over this many batches "
                         "(precise BN; default 100, 0 = keep the running averages)")
    ap.add_argument("--init", help="start from these weights (another run's checkpoint.pt or an snvc .safetensors)")
    ap.add_argument("--freeze-bn", action="store_true",
                    help="BatchNorm layers use fixed statistics (recomputed once at the start over --bn-batches "
                         "batches) instead of each batch's: training then computes what inference computes. "
                         "Use it to fine-tune a model trained with batch statistics (see docs/training.md)")
    ap.add_argument("--batch-renorm", action="store_true",
                    help="Batch Renormalization in every BatchNorm (training then normalises as inference does, "
                         "with BatchNorm's gradients); statistics re-estimated at the start over --bn-batches")
    ap.add_argument("--fixed-samples", type=int, default=0,
                    help="train on the first N samples only, over and over (the same proposals and noise): a check "
                         "that the network can fit its targets at all; 0 = the normal stream (default)")
    ap.add_argument("--stop-at", type=int, default=0,
                    help="stop (with a checkpoint) after this iteration, keeping the schedule of --iters; 0 = no")
    ap.add_argument("--resume", action="store_true", help="continue RUN_DIR/checkpoint.pt")
    ap.add_argument("--coordinate-prior", action="store_true",
                    help="initialise the coordinate head at the copy-the-proposal answer (its last conv's bias = "
                         "the parts of a box equal to its proposal, weights 0) instead of Kaiming's random one")
    ap.add_argument("--m-weights", help="train V-S on the GV of this trained M (an snvc-m .safetensors), M frozen")
    ap.add_argument("--gv-cache", help="with --m-weights: directory of the cached per-frame GVs (made on first use; "
                                       "default RUN_DIR/gv-cache)")
    a = ap.parse_args(argv)
    for name in ("iters", "batch", "warmup", "val_samples", "log_every", "sigma"):
        if getattr(a, name) <= 0:
            ap.error(f"--{name.replace('_', '-')} must be positive")
    if a.workers < 0 or a.threads <= 0 or a.val_every < 0 or a.bn_batches < 0 or a.fixed_samples < 0:
        ap.error("--workers, --val-every, --bn-batches and --fixed-samples must be >= 0, --threads > 0")
    if a.freeze_bn and a.batch_renorm:
        ap.error("--freeze-bn and --batch-renorm exclude each other")
    a.noise = {k: getattr(a, f"noise_{k}") for k in ("x", "y", "z", "h", "w", "l")}
    a.noise["ry_deg"] = a.noise_ry
    if a.noise_depth_q:  # only when set: runs without it keep their recorded noise (and --resume) as before
        a.noise["depth_q"] = a.noise_depth_q
    if any(v < 0 for v in a.noise.values()):
        ap.error("noise sigmas must be >= 0")
    a.loss_weights = {k: getattr(a, f"w_{k}") for k in DEFAULT_WEIGHTS}
    if a.w_mask < 0:
        ap.error("--w-mask must be >= 0")
    if a.w_mask and a.m_weights:
        ap.error("--w-mask is for V-A (V-S has no image features)")
    if a.gv_cache and not a.m_weights:
        ap.error("--gv-cache needs --m-weights")
    if a.m_weights:
        a.gv_cache = a.gv_cache or os.path.join(a.out, "gv-cache")
        del a.loss_weights["occupancy"]   # V-S has no foreground head
    return a, ap


def main(argv=None):
    a, ap = parse(argv)
    try:
        cfg = preset(a.preset)
    except ConfigError as e:
        ap.error(str(e))
    if a.m_weights:
        cfg.model = VS_MODEL_NAME
    a.config_json = json.dumps(cfg.to_dict(), sort_keys=True)
    root = os.path.join(a.data, "training")
    try:
        train_ids = read_split(os.path.join(a.data, "ImageSets", a.train_split + ".txt"))
        val_ids = read_split(os.path.join(a.data, "ImageSets", a.val_split + ".txt"))
        overlap = sorted(set(train_ids) & set(val_ids))
        if overlap:
            raise DataError(f"splits {a.train_split} and {a.val_split} share frame {overlap[0]} "
                            f"({len(overlap)} in all)")
        train_db = InstanceDB(root, train_ids)
        val_db = InstanceDB(root, val_ids)
        if not len(train_db) or not len(val_db):
            raise DataError(f"{root}: no trainable cars in split {a.train_split if not len(train_db) else a.val_split}")
        print(f"train: {len(train_db)} cars in {len(train_ids)} train frames, {len(val_db)} cars in "
              f"{len(val_ids)} val frames; {'V-S' if a.m_weights else 'V-A'} preset {a.preset}, batch {a.batch}, {a.iters} iterations", flush=True)
        if a.m_weights and not os.path.exists(a.m_weights):
            raise DataError(f"--m-weights: {a.m_weights} does not exist")
        if a.init and not os.path.exists(a.init):
            raise DataError(f"--init: {a.init} does not exist")
        if a.resume and not os.path.exists(os.path.join(a.out, "checkpoint.pt")):
            raise DataError(f"--resume: {os.path.join(a.out, 'checkpoint.pt')} does not exist")
        if not a.resume and os.path.exists(os.path.join(a.out, "checkpoint.pt")):
            raise DataError(f"{a.out} already holds a checkpoint: pass --resume or choose another --out")
        Trainer(a, train_db, val_db, log=lambda m: print(m, flush=True)).run()
    except (DataError, ValueError, FloatingPointError, OSError) as e:
        print(f"train: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
