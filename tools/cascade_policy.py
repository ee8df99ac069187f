#!/usr/bin/python3
"""Calibrates the cascade's policy: which share of V's move each of M's boxes takes, and how V's disagreement
with M lowers the box's score (issue "a Vernier scale finer than M": "never make a good box worse").

Policy (a JSON file `snvc detect --refine-policy` reads; the same arithmetic in engine/detect/cascade_policy.cpp):
  - budget: which boxes V refines (`--refine-budget` syntax, e.g. "top:6");
  - a refined box is *uncertain* when M's score < score_below or its depth z > depth_beyond, else *certain*;
  - blend: x = x_M + w (x_V - x_M), z likewise, rotation_y = ry_M + w wrap_pi(ry_V - ry_M), with w = blend_certain
    or blend_uncertain (0 keeps M's box, 1 takes V's); alpha is recomputed from the result;
  - rescore: score = score_M * exp(-(d / rescore_tau)^2), d = the BEV distance between M's and V's centres
    (metres; V moving a box far says M's box is off); rescore_tau = 0 leaves the score;
  - hidden_score (stereo alignment only): the score factor of a box the frame's other detections hide from both
    cameras. V's files do not say which boxes were hidden, so this tool does not fit it: --hidden-score writes a
    value chosen elsewhere (docs/cascade.md) and the tables below are without it.
Boxes outside the budget, and those V passed through or filtered, keep M's box and score.

Calibration: an exhaustive search over a grid of (score_below, depth_beyond, blend_certain, blend_uncertain), then
rescore_tau, maximising AP_3D@0.7 R40 moderate (Car) as `snvc eval` computes it. With --folds 2 the frames are split
into even and odd positions of the split file; each half's policy is fitted on the other half and applied to it,
so the cross-fitted AP is measured on frames its policy never saw. The policy written to --out is fitted on all
frames (its in-sample AP is printed too, and labelled as such).

usage: /usr/bin/python3 tools/cascade_policy.py --gt DIR/label_2 --m OUT/m --v OUT/v --split FILE --out POLICY.json
       [--budget top:6] [--folds 2] [--eval build/snvc] [--m-weights FILE --v-weights FILE] [--v-name TEXT] [--report FILE.md]

--m: M's boxes (`snvc detect`, no --refine). --v: V's refinement of the budget's boxes, one file per frame with the
first lines of --m in the same order (`snvc refine` or tools/refine_reference.py on the budget's proposals: see
--write-budget). Exit status 0, 1 on a data error, 2 on bad usage.
"""
import argparse
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from snvc_ref.safetensors_io import file_sha256  # noqa: E402
from snvc_train.kitti import DataError, read_labels, read_split  # noqa: E402

GRID_SCORE = (0.0, 0.3, 0.4, 0.5, 0.6, 2.0)          # 0: no box uncertain by score; 2: every box
GRID_DEPTH = (10.0, 15.0, 20.0, 25.0, 30.0, 1e9)      # 1e9: no box uncertain by depth
GRID_BLEND = (0.0, 0.5, 1.0)
GRID_TAU = (0.0, 0.1, 0.15, 0.2, 0.3, 0.5)


def wrap_pi(a):
    """To [-pi, pi] as the engine's refine::wrap_pi (engine/refine/postprocess.cpp) does it, bit for bit."""
    if abs(a) > 8 * math.pi:
        a = math.remainder(a, 2 * math.pi)
    while a > math.pi:
        a -= 2 * math.pi
    while a < -math.pi:
        a += 2 * math.pi
    return a


def read_lines(path):
    """A detection file as [(type, the 15 numbers after it)] (snvc_train.kitti.read_labels' checks; a score
    required)."""
    out = []
    for d in read_labels(path):
        if "score" not in d:
            raise DataError(f"{path}:{d['line']}: expected 16 fields (a detection with a score), got 15")
        out.append((d["type"], [d["truncated"], d["occluded"], d["alpha"], *d["bbox"], d["h"], d["w"], d["l"],
                                d["x"], d["y"], d["z"], d["ry"], d["score"]]))
    return out


def budget_count(budget, n):
    """How many of a frame's n boxes (descending score) the budget selects; only all and top:K are calibrated."""
    if budget == "all":
        return n
    if budget.startswith("top:"):
        return min(n, int(budget[4:]))
    raise DataError(f"budget '{budget}': the policy is calibrated for 'all' or 'top:K' only")


def load(m_dir, v_dir, ids, budget):
    """-> {id: [(type, m_fields, v_fields or None)]}; V's lines must repeat M's apart from x, z, ry, alpha."""
    frames = {}
    for fid in ids:
        ms = read_lines(os.path.join(m_dir, fid + ".txt"))
        k = budget_count(budget, len(ms))
        vs = read_lines(os.path.join(v_dir, fid + ".txt")) if k else []
        if len(vs) < k:
            raise DataError(f"{os.path.join(v_dir, fid + '.txt')}: {len(vs)} lines, the budget selects {k} of M's")
        rows = []
        for i, (t, m) in enumerate(ms):
            v = None
            if i < k:
                tv, v = vs[i]
                same = [0, 1, 3, 4, 5, 6, 7, 8, 9, 11, 14]  # every field but alpha, x, z, ry
                if tv != t or any(abs(v[j] - m[j]) > 1e-6 for j in same):
                    raise DataError(f"{os.path.join(v_dir, fid + '.txt')}:{i + 1}: not a refinement of "
                                    f"{os.path.join(m_dir, fid + '.txt')}:{i + 1} (other fields differ)")
            rows.append((t, m, v))
        frames[fid] = rows
    return frames


def apply(policy, t, m, v):
    """One box through the policy -> the fields (alpha, ..., score). m, v: the 15 numbers after the type."""
    if v is None:
        return list(m)
    out = list(m)
    uncertain = m[14] < policy["score_below"] or m[12] > policy["depth_beyond"]
    w = policy["blend_uncertain"] if uncertain else policy["blend_certain"]
    x = m[10] + w * (v[10] - m[10])
    z = m[12] + w * (v[12] - m[12])
    ry = wrap_pi(m[13] + w * wrap_pi(v[13] - m[13]))
    out[10], out[12], out[13] = x, z, ry
    out[2] = wrap_pi(ry - math.atan2(x, z))
    tau = policy["rescore_tau"]
    if tau > 0:
        d = math.hypot(v[10] - m[10], v[12] - m[12])
        out[14] = m[14] * math.exp(-(d / tau) ** 2)
    return out


def format_line(t, f):
    """The engine's label format (engine/kitti/label.cpp): 2 decimals, 4 for the score."""
    return (f"{t} {f[0]:.2f} {int(f[1])} {f[2]:.2f} {f[3]:.2f} {f[4]:.2f} {f[5]:.2f} {f[6]:.2f} {f[7]:.2f} "
            f"{f[8]:.2f} {f[9]:.2f} {f[10]:.2f} {f[11]:.2f} {f[12]:.2f} {f[13]:.2f} {f[14]:.4f}")


def write_dets(frames, ids, policy_of, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    for fid in ids:
        pol = policy_of(fid)
        rows = [(t, apply(pol, t, m, v)) for t, m, v in frames[fid]]
        rows.sort(key=lambda r: -r[1][14])
        with open(os.path.join(out_dir, fid + ".txt"), "w") as f:
            f.write("".join(format_line(t, r) + "\n" for t, r in rows))


def evaluate(eval_bin, gt, det_dir, ids, work):
    """-> snvc eval's Car metrics {metric: {difficulty: AP R40}} on the frames `ids`."""
    split = os.path.join(work, "split.txt")
    with open(split, "w") as f:
        f.write("".join(i + "\n" for i in ids))
    js = os.path.join(work, "eval.json")
    r = subprocess.run([eval_bin, "eval", "--gt", gt, "--det", det_dir, "--split", split, "--classes", "Car",
                        "--json", js], capture_output=True, text=True)
    if r.returncode != 0:
        raise DataError(f"{eval_bin} eval failed: {r.stderr.strip()}")
    with open(js) as f:
        car = json.load(f)["classes"]["Car"]["metrics"]
    return {k: car[k]["ap_r40"] for k in ("3d", "bev")}


def policy_dict(s, z, wc, wu, tau):
    return dict(score_below=s, depth_beyond=z, blend_certain=wc, blend_uncertain=wu, rescore_tau=tau)


def fit(frames, ids, a, work, log, grid_score=GRID_SCORE, grid_depth=GRID_DEPTH, grid_blend=GRID_BLEND,
        grid_tau=GRID_TAU):
    """Grid search on `ids` -> (policy, AP_3D moderate); a.eval is the snvc program, a.gt the label folder."""
    det = os.path.join(work, "det")

    def score(p):
        shutil.rmtree(det, ignore_errors=True)
        write_dets(frames, ids, lambda _: p, det)
        return evaluate(a.eval, a.gt, det, ids, work)["3d"]["moderate"]

    best, best_ap = None, -1.0
    grid, seen = [], set()
    for s, z, wc, wu in itertools.product(grid_score, grid_depth, grid_blend, grid_blend):
        key = (0.0, 1e9, wc, wu) if wc == wu else (s, z, wc, wu)  # equal blends: the split does not matter
        if key not in seen:
            seen.add(key)
            grid.append(key)
    for n, (s, z, wc, wu) in enumerate(grid, 1):
        p = policy_dict(s, z, wc, wu, 0.0)
        ap = score(p)
        if ap > best_ap + 1e-9:
            best, best_ap = p, ap
        if n % 50 == 0:
            log(f"  {n}/{len(grid)} policies, best AP_3D moderate {best_ap:.2f}")
    for tau in [t for t in grid_tau if t > 0]:
        p = dict(best, rescore_tau=tau)
        ap = score(p)
        if ap > best_ap + 1e-9:
            best, best_ap = p, ap
    return best, best_ap


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gt", required=True, help="ground-truth label_2 folder")
    ap.add_argument("--m", required=True, help="M's detections (snvc detect without --refine)")
    ap.add_argument("--v", help="V's refinement of the budget's boxes (see --write-budget)")
    ap.add_argument("--split", required=True, help="frame ids to calibrate on (held-out frames)")
    ap.add_argument("--budget", default="top:6", help="all or top:K (default top:6)")
    ap.add_argument("--folds", type=int, default=2, help="cross-fitting folds: 1 (none) or 2 (default)")
    ap.add_argument("--eval", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "build",
                                                   "snvc"), help="the snvc program (default build/snvc)")
    ap.add_argument("--out", help="write the policy fitted on all frames here (JSON)")
    ap.add_argument("--m-weights", help="M's weight file (its SHA-256 goes into the policy)")
    ap.add_argument("--v-weights", help="V's weight file (its SHA-256 goes into the policy)")
    ap.add_argument("--v-name", help="what V is, in words, for the policy's calibration record (e.g. a V without "
                                     "weights: 'stereo alignment (snvc detect --refine align)')")
    ap.add_argument("--hidden-score", type=float, default=1.0,
                    help="with stereo alignment as V: the policy's hidden_score, written as given, not fitted "
                         "(default 1: not written)")
    ap.add_argument("--write-budget", metavar="DIR",
                    help="only write the budget's boxes of --m as proposal files into DIR (what V must refine), "
                         "then exit")
    a = ap.parse_args(argv)
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    try:
        ids = read_split(a.split)
        if a.write_budget:
            os.makedirs(a.write_budget, exist_ok=True)
            for fid in ids:
                ms = read_lines(os.path.join(a.m, fid + ".txt"))
                k = budget_count(a.budget, len(ms))
                with open(os.path.join(a.write_budget, fid + ".txt"), "w") as f:
                    f.write("".join(format_line(t, m) + "\n" for t, m in ms[:k]))
            print(f"wrote the {a.budget} proposals of {len(ids)} frames to {a.write_budget}")
            return 0
        if not a.v:
            ap.error("--v is required (unless --write-budget)")
        if a.folds not in (1, 2):
            ap.error("--folds must be 1 or 2")
        if not 0.0 <= a.hidden_score <= 1.0:
            ap.error(f"--hidden-score {a.hidden_score:g}: expected a factor in [0, 1]")
        frames = load(a.m, a.v, ids, a.budget)
        work = tempfile.mkdtemp(prefix="cascade_policy_")
        try:
            rows = []
            m_only = policy_dict(0.0, 1e9, 0.0, 0.0, 0.0)
            v_all = policy_dict(0.0, 1e9, 1.0, 1.0, 0.0)
            for name, p in (("M alone", m_only), (f"M + V ({a.budget}, V's boxes)", v_all)):
                d = os.path.join(work, "fixed")
                shutil.rmtree(d, ignore_errors=True)
                write_dets(frames, ids, lambda _, p=p: p, d)
                rows.append((name, evaluate(a.eval, a.gt, d, ids, work)))
            folds = {}
            if a.folds == 2:
                halves = (ids[0::2], ids[1::2])
                for k in (0, 1):
                    log(f"fold {k + 1}/2: fitting on {len(halves[1 - k])} frames")
                    p, apk = fit(frames, halves[1 - k], a, work, log)
                    log(f"fold {k + 1}/2: {p} (AP_3D moderate {apk:.2f} on its own frames)")
                    for fid in halves[k]:
                        folds[fid] = p
                d = os.path.join(work, "cross")
                write_dets(frames, ids, lambda fid: folds[fid], d)
                rows.append(("M + V, cross-fitted policy (held-out halves)", evaluate(a.eval, a.gt, d, ids, work)))
            log(f"fitting on all {len(ids)} frames")
            p_all, _ = fit(frames, ids, a, work, log)
            d = os.path.join(work, "all")
            write_dets(frames, ids, lambda _: p_all, d)
            rows.append(("M + V, policy fitted on these frames (in-sample)", evaluate(a.eval, a.gt, d, ids, work)))
        finally:
            shutil.rmtree(work, ignore_errors=True)
        print(f"{len(ids)} frames, budget {a.budget}; Car, IoU 0.7, R40")
        print("| boxes | AP_3D easy / mod / hard | AP_BEV easy / mod / hard |")
        print("|---|---|---|")
        for name, r in rows:
            f3, fb = r["3d"], r["bev"]
            print(f"| {name} | {f3['easy']:.2f} / {f3['moderate']:.2f} / {f3['hard']:.2f} | "
                  f"{fb['easy']:.2f} / {fb['moderate']:.2f} / {fb['hard']:.2f} |")
        if folds:
            print("fold policies:", json.dumps(sorted({json.dumps(p, sort_keys=True) for p in folds.values()})))
        print("policy (all frames):", json.dumps(p_all, sort_keys=True))
        if a.out:
            doc = {"format": "snvc-cascade-policy", "version": 1, "budget": a.budget, **p_all,
                   "calibration": {"frames": len(ids), "split": os.path.basename(a.split),
                                   "table": {name: r for name, r in rows}}}
            if a.hidden_score != 1.0:
                doc["hidden_score"] = a.hidden_score
            if a.v_name:
                doc["calibration"]["v"] = a.v_name
            if a.m_weights:
                doc["m_sha256"] = file_sha256(a.m_weights)
            if a.v_weights:
                doc["v_sha256"] = file_sha256(a.v_weights)
            tmp = a.out + ".tmp"
            with open(tmp, "w") as f:
                json.dump(doc, f, indent=1, sort_keys=True)
                f.write("\n")
            os.replace(tmp, a.out)
            print(f"wrote {a.out}")
    except (DataError, OSError) as e:
        print(f"cascade_policy: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
