#!/usr/bin/python3
"""Train the main-scale network M (the PyTorch reference tools/snvc_ref/main_model.py) on a KITTI-layout dataset.

usage: /usr/bin/python3 tools/train_m.py --data DIR --out RUN_DIR [--preset tiny] [--iters N] [--resume] ...

DIR holds training/{image_2,image_3,calib,label_2} with depth_2/ (snvc-synth --depth) or velodyne/ (sparse depth
from the scan) and ImageSets/{train,val}.txt. Every iteration takes --batch frames (a seeded permutation per pass);
inputs, depth and anchor targets as tools/snvc_train/m_sample.py documents, losses as m_losses.py. RUN_DIR gets
checkpoint.pt (every --checkpoint-minutes and at the end), model.safetensors (an snvc weight file of model
"snvc-m", what `snvc detect --weights` reads) and train_log.jsonl. Deterministic given --seed; continues with
--resume after a stop or --max-minutes; --init starts a new run (a new schedule, e.g. on a larger data set) from a
finished one's weights. Exit status 0 on success, 1 on a data or training error, 2 on bad usage.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_ref.main_config import MainConfigError, main_preset  # noqa: E402
from snvc_train.kitti import DataError, read_split  # noqa: E402
from snvc_train.m_trainer import MainTrainer  # noqa: E402


def parse(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="dataset root (training/, ImageSets/)")
    ap.add_argument("--out", required=True, help="run directory (created)")
    ap.add_argument("--preset", default="tiny", help="model preset: tiny (default), S or D")
    ap.add_argument("--train-split", default="train", help="ImageSets/<name>.txt to train on (default train)")
    ap.add_argument("--val-split", default="val", help="ImageSets/<name>.txt to validate on (default val)")
    ap.add_argument("--iters", type=int, default=2000, help="iterations of the whole schedule (default 2000)")
    ap.add_argument("--batch", type=int, default=2, help="frames per iteration (default 2)")
    ap.add_argument("--lr", type=float, default=1e-3, help="peak Adam learning rate (default 1e-3)")
    ap.add_argument("--warmup", type=int, default=100, help="linear warm-up iterations (default 100)")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--workers", type=int, default=1, help="data-loading worker processes (default 1)")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="torch threads (default: all cores)")
    ap.add_argument("--val-frames", type=int, default=16, help="validation frames (default 16, 0 = none)")
    ap.add_argument("--val-every", type=int, default=500, help="validate every N iterations (default 500, 0 = end)")
    ap.add_argument("--log-every", type=int, default=10, help="progress line every N iterations (default 10)")
    ap.add_argument("--checkpoint-minutes", type=float, default=5.0, help="checkpoint period (default 5)")
    ap.add_argument("--max-minutes", type=float, default=0.0,
                    help="stop (with a checkpoint) after this many minutes of this invocation; 0 = no limit")
    ap.add_argument("--stop-at", type=int, default=0,
                    help="stop (with a checkpoint) after this iteration, keeping the schedule of --iters; 0 = no")
    ap.add_argument("--resume", action="store_true", help="continue RUN_DIR/checkpoint.pt")
    ap.add_argument("--init", help="start from these weights with a new schedule: another run's checkpoint.pt "
                                   "(its Adam moments too) or an snvc-m .safetensors; the preset must match")
    a = ap.parse_args(argv)
    for name in ("iters", "batch", "warmup", "log_every"):
        if getattr(a, name) <= 0:
            ap.error(f"--{name.replace('_', '-')} must be positive")
    if a.workers < 0 or a.threads <= 0 or a.val_every < 0 or a.val_frames < 0:
        ap.error("--workers, --val-every and --val-frames must be >= 0, --threads > 0")
    return a, ap


def main(argv=None):
    a, ap = parse(argv)
    try:
        cfg = main_preset(a.preset)
    except (MainConfigError, KeyError, ValueError) as e:
        ap.error(str(e))
    try:
        train_ids = read_split(os.path.join(a.data, "ImageSets", a.train_split + ".txt"))
        val_ids = read_split(os.path.join(a.data, "ImageSets", a.val_split + ".txt"))
        overlap = sorted(set(train_ids) & set(val_ids))
        if overlap:
            raise DataError(f"splits {a.train_split} and {a.val_split} share frame {overlap[0]} ({len(overlap)} in all)")
        if a.init and not os.path.exists(a.init):
            raise DataError(f"--init: {a.init} does not exist")
        if a.resume and not os.path.exists(os.path.join(a.out, "checkpoint.pt")):
            raise DataError(f"--resume: {os.path.join(a.out, 'checkpoint.pt')} does not exist")
        if not a.resume and os.path.exists(os.path.join(a.out, "checkpoint.pt")):
            raise DataError(f"{a.out} already holds a checkpoint: pass --resume or choose another --out")
        print(f"train-m: {len(train_ids)} train frames, {len(val_ids)} val frames; preset {a.preset}, batch {a.batch}, "
              f"{a.iters} iterations", flush=True)
        MainTrainer(a, cfg, train_ids, val_ids, log=lambda m: print(m, flush=True)).run()
    except (DataError, ValueError, FloatingPointError, OSError) as e:
        print(f"train-m: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
