#!/usr/bin/env python3
"""Per-proposal latency of snvc against CPU peers on the same model, same batch, measured in one run.

Peers: the PyTorch reference (tools/snvc_ref, written with the official layer names) on the CPU with
torch.inference_mode and torch.set_num_threads(cores), and, when `onnxruntime` is importable, ONNX Runtime's CPU
provider on the same model exported to ONNX (opset 16, grid_sample included). Ours: `snvc bench model`.
Every engine runs `--rounds` times, alternating (ours, [ours with direct convs,] torch, onnx, ours, ...); each round is a fresh
measurement of `--reps` warm runs (median). The ratio ours/peer is reported per round, with its spread.
Weights are random (same architecture and cost as trained ones); inputs are the crops and grid coordinates of real
boxes (the bundled sample's Car labels) that `snvc bench model` builds and saves (--save-inputs) in its first round,
so all engines sample the same realistic patterns.

Usage (Debian's interpreter, or a venv made with --system-site-packages that adds onnxruntime / a newer torch):
  /usr/bin/python3 tools/bench/bench_peers.py --preset tiny --batch 1 [--rounds 3] [--reps 3] [--snvc build/snvc]
Not part of CI (the peers are not dependencies of the engine).
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import shutil
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import torch  # noqa: E402

from snvc_ref.config import preset  # noqa: E402
from snvc_ref.model import VernierScale  # noqa: E402


def load_inputs(folder):
    """The inputs `snvc bench model --save-inputs` wrote: left/right crops [N,3,S,S], left/right grids [N,P,2]."""
    import numpy as np
    return tuple(torch.from_numpy(np.load(os.path.join(folder, n + ".npy")))
                 for n in ("left_crops", "right_crops", "left_grid", "right_grid"))


def time_torch(model, x, reps):
    cuda = x[0].is_cuda
    with torch.inference_mode():
        model(*x)  # warm-up
        ts = []
        for _ in range(reps):
            if cuda:
                torch.cuda.synchronize()
            t0 = time.perf_counter()
            model(*x)
            if cuda:
                torch.cuda.synchronize()  # the kernels are asynchronous: time until they finish
            ts.append(time.perf_counter() - t0)
    return statistics.median(ts) * 1e3


class OnnxPeer:
    def __init__(self, model, x, threads):
        import onnxruntime as ort

        class Wrap(torch.nn.Module):
            def __init__(self, m):
                super().__init__()
                self.m = m

            def forward(self, a, b, c, d):
                out = self.m(a, b, c, d)
                return out["ncf"], out["coordinates"]

        self.path = os.path.join(tempfile.mkdtemp(prefix="snvc_onnx_"), "va.onnx")
        torch.onnx.export(Wrap(model).eval(), x, self.path, opset_version=16,
                          input_names=["left_crop", "right_crop", "left_grid", "right_grid"],
                          output_names=["ncf", "coordinates"])
        so = ort.SessionOptions()
        so.intra_op_num_threads = threads
        self.sess = ort.InferenceSession(self.path, so, providers=["CPUExecutionProvider"])
        self.feed = {n: t.numpy() for n, t in zip(["left_crop", "right_crop", "left_grid", "right_grid"], x)}
        self.version = ort.__version__
        # The exported model must compute what the reference computes (else its timing means nothing).
        with torch.inference_mode():
            want = model(*x)["ncf"]
        got = torch.from_numpy(self.sess.run(None, self.feed)[0])
        self.rel_err = float((got - want).norm() / want.norm())
        if not self.rel_err < 1e-4:
            raise RuntimeError(f"ONNX Runtime's ncf differs from the reference by {self.rel_err:.2e} (relative)")

    def time(self, reps):
        self.sess.run(None, self.feed)
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            self.sess.run(None, self.feed)
            ts.append(time.perf_counter() - t0)
        return statistics.median(ts) * 1e3


def time_snvc(exe, preset_name, batch, reps, extra=(), conv="auto"):
    """`snvc bench model`'s median ms of the batch; conv = SNVC_CONV (auto: Winograd where a layer allows it)."""
    out = subprocess.run([exe, "bench", "model", "--preset", preset_name, "--batch", str(batch), "--reps", str(reps),
                          *extra], check=True, capture_output=True, text=True,
                         env={**os.environ, "SNVC_CONV": conv}).stdout
    for line in out.splitlines():
        f = line.split()
        if len(f) >= 3 and f[0] == str(batch) and re.match(r"^[0-9.]+$", f[2]):
            return float(f[2])  # median ms of the batch
    raise RuntimeError("could not parse `snvc bench model` output:\n" + out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="tiny", choices=["tiny", "paper"])
    ap.add_argument("--batch", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--snvc", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "build", "snvc"))
    ap.add_argument("--no-onnx", action="store_true")
    ap.add_argument("--inputs", help="read the inputs from this folder (what `snvc bench model --save-inputs` "
                    "wrote) instead of saving them in snvc's first round; the GPU kit's snvc-kit reads no images")
    ap.add_argument("--torch-device", default="cpu", help="cpu (default) or cuda (falls back to cpu with a note)")
    ap.add_argument("--with-direct", action="store_true",
                    help="also time snvc with every conv direct (SNVC_CONV=direct) in each round, as 'snvc-direct'")
    a = ap.parse_args()
    if not os.path.exists(a.snvc):
        sys.exit(f"bench_peers: {a.snvc} not found (build first, or pass --snvc)")
    torch.set_num_threads(a.threads)
    dev = a.torch_device
    if dev == "cuda" and not torch.cuda.is_available():
        print("bench_peers: no CUDA device for torch; its rows run on the CPU", file=sys.stderr)
        dev = "cpu"
    cfg = preset(a.preset)
    model = VernierScale(cfg).eval()
    if a.inputs:
        first_snvc = time_snvc(a.snvc, a.preset, a.batch, a.reps, ["--load-inputs", a.inputs]) / a.batch
        x = load_inputs(a.inputs)
    else:
        tmp = tempfile.mkdtemp(prefix="bench_peers_")
        first_snvc = time_snvc(a.snvc, a.preset, a.batch, a.reps, ["--save-inputs", tmp]) / a.batch  # round 1's
        x = load_inputs(tmp)
        shutil.rmtree(tmp)
    # The batch from the saved proposals, repeated as snvc repeats them.
    reps_needed = -(-a.batch // x[0].shape[0])
    x = tuple(t.repeat((reps_needed,) + (1,) * (t.dim() - 1))[:a.batch].contiguous() for t in x)
    extra = ["--load-inputs", a.inputs] if a.inputs else []
    onnx = None
    if not a.no_onnx and dev == "cpu":
        try:
            onnx = OnnxPeer(model, x, a.threads)
        except ImportError as e:
            print(f"ONNX Runtime peer skipped: {e}", file=sys.stderr)
    if dev != "cpu":
        model = model.to(dev)
        x = tuple(t.to(dev) for t in x)
    print(f"preset {a.preset}, batch {a.batch}, threads {a.threads}; torch {torch.__version__} on {dev}"
          + (f", onnxruntime {onnx.version} (ncf rel. difference to torch {onnx.rel_err:.1e})" if onnx else ""),
          flush=True)
    rows = {"snvc": [], "snvc-direct": [], "torch": [], "onnxruntime": []}
    for r in range(a.rounds):
        rows["snvc"].append(first_snvc if r == 0 else time_snvc(a.snvc, a.preset, a.batch, a.reps, extra) / a.batch)
        if a.with_direct:
            rows["snvc-direct"].append(time_snvc(a.snvc, a.preset, a.batch, a.reps, extra, conv="direct") / a.batch)
        rows["torch"].append(time_torch(model, x, a.reps) / a.batch)
        if onnx:
            rows["onnxruntime"].append(onnx.time(a.reps) / a.batch)
        print(f"round {r + 1}: " + ", ".join(f"{k} {v[-1]:.1f} ms/proposal" for k, v in rows.items() if v), flush=True)
    print(f"{'engine':<12} {'median ms/proposal':>20} {'min':>10} {'max':>10} {'ratio snvc/peer (median, range)':>34}")
    for k, v in rows.items():
        if not v:
            continue
        ratios = [s / p for s, p in zip(rows["snvc"], v)]
        rr = "" if k == "snvc" else f"{statistics.median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f})"
        print(f"{k:<12} {statistics.median(v):>20.1f} {min(v):>10.1f} {max(v):>10.1f} {rr:>34}")


if __name__ == "__main__":
    main()
