#!/usr/bin/python3
"""The tracking-metric fixture of tests/eval (snvc eval --tracking against TrackEval, the reference implementation
of HOTA / CLEAR / Identity): a hand-made world of KITTI tracking files and TrackEval's numbers on it.

Writes OUT/gt/label_02/SSSS.txt, OUT/gt/evaluate_tracking.seqmap.training, OUT/<tracker>/SSSS.txt for each tracker
and OUT/expected.json ({tracker: {metric: value}}, TrackEval's Kitti2DBox "car" results combined over sequences,
HOTA-family values as means over the 19 alphas). The world (seeded, deterministic): 4 sequences of 40 frames with
boxes moving linearly in the image; Cars (some occluded, truncated or smaller than 25 px), Vans, Pedestrians and
DontCare regions; the last sequence has no cars. Trackers: the ground truth itself ("perfect"); jittered boxes,
dropped boxes, an identity swap, fragmented ids, false positives (some small, some inside DontCare regions, some
on Vans) ("noisy"); a tracker that outputs nothing for one sequence and every box twice under new ids in another
("odd").

TrackEval comes from PyPI (trackeval 1.3.0 was used): /usr/bin/python3 -m venv --system-site-packages V &&
V/bin/pip install trackeval; then V/bin/python tools/make_tracking_fixtures.py --out tests/eval/fixtures/tracking
"""
import argparse
import json
import os
import random
import sys

SEQS, FRAMES = 4, 40


def line(frame, tid, typ, trunc, occ, box, score=None):
    x0, y0, x1, y1 = box
    s = (f"{frame} {tid} {typ} {trunc} {occ} -1.000000 {x0:.6f} {y0:.6f} {x1:.6f} {y1:.6f} 1.500000 1.600000 "
         f"3.900000 1.000000 1.600000 20.000000 0.500000")
    return s + (f" {score:.4f}" if score is not None else "")


def world(rnd):
    """-> {seq: [(frame, id, type, trunc, occ, box)]}"""
    out = {}
    for q in range(SEQS):
        rows = []
        if q == SEQS - 1:  # a sequence without cars: a pedestrian and a DontCare region only
            for f in range(FRAMES):
                rows.append((f, 0, "Pedestrian", 0, 0, (100 + f, 150, 130 + f, 230)))
                rows.append((f, -1, "DontCare", -1, -1, (600, 160, 700, 200)))
            out[q] = rows
            continue
        for tid in range(9):
            typ = rnd.choices(["Car", "Van", "Pedestrian"], [0.75, 0.15, 0.1])[0]
            start, end = sorted(rnd.sample(range(FRAMES + 1), 2))
            x, y = rnd.uniform(0, 1100), rnd.uniform(120, 250)
            w, h = rnd.uniform(15, 200), rnd.uniform(12, 120)
            vx, vy, vs = rnd.uniform(-8, 8), rnd.uniform(-1, 1), rnd.uniform(-0.01, 0.02)
            occ0 = rnd.choice([0, 0, 0, 1, 2, 3])
            for f in range(start, end):
                k = f - start
                s = 1 + vs * k
                box = (x + vx * k, y + vy * k, x + vx * k + w * s, y + vy * k + h * s)
                occ = occ0 if rnd.random() > 0.1 else rnd.choice([0, 1, 2, 3])
                trunc = 0 if rnd.random() > 0.08 else rnd.choice([1, 2])
                rows.append((f, tid, typ, trunc, occ, box))
        for f in range(0, FRAMES, 3):
            rows.append((f, -1, "DontCare", -1, -1, (rnd.uniform(0, 1000), 150, rnd.uniform(1040, 1240), 260)))
        rows.sort(key=lambda r: (r[0], r[1]))
        out[q] = rows
    return out


def noisy(rnd, gt):
    out = {}
    for q, rows in gt.items():
        res = []
        cars = [r for r in rows if r[2] in ("Car", "Van") and r[1] >= 0]
        swap_at = rnd.randrange(FRAMES)
        for (f, tid, typ, trunc, occ, box) in cars:
            if rnd.random() < 0.15:
                continue  # missed
            j = rnd.uniform(0.0, 0.25) * (box[2] - box[0])
            b = (box[0] + rnd.uniform(-j, j), box[1] + rnd.uniform(-j, j), box[2] + rnd.uniform(-j, j),
                 box[3] + rnd.uniform(-j, j))
            t = tid
            if f >= swap_at and tid in (0, 1):
                t = 1 - tid  # identity swap between tracks 0 and 1
            if tid == 2 and f % 10 >= 5:
                t = 100 + f // 10  # fragmented: a new id every 10 frames
            res.append((f, t, "Car", 0, 0, b, rnd.uniform(0.3, 1.0)))
        for f in range(FRAMES):
            if rnd.random() < 0.5:
                x, y = rnd.uniform(0, 1100), rnd.uniform(100, 300)
                h = rnd.choice([10, 20, 24, 26, 60])  # some at most 25 px high (dropped when unmatched)
                res.append((f, 200 + f, "Car", 0, 0, (x, y, x + 1.4 * h, y + h), rnd.uniform(0.1, 0.9)))
        res.sort(key=lambda r: (r[0], r[1]))
        out[q] = res
    return out


def odd(gt):
    out = {}
    for q, rows in gt.items():
        if q == 0:
            out[q] = []  # nothing at all
        elif q == 1:
            res = []
            for (f, tid, typ, trunc, occ, box) in rows:
                if typ == "Car" and tid >= 0:
                    res.append((f, tid, "Car", 0, 0, box, 0.9))
                    res.append((f, 1000 + tid, "Car", 0, 0, box, 0.5))  # every box twice
            out[q] = res
        else:
            out[q] = [(f, tid, "Car", 0, 0, box, 1.0) for (f, tid, typ, trunc, occ, box) in rows
                      if typ == "Car" and tid >= 0]
    return out


def write(folder, seqs, tracker):
    os.makedirs(folder, exist_ok=True)
    for q, rows in seqs.items():
        with open(os.path.join(folder, f"{q:04d}.txt"), "w") as fh:
            for r in rows:
                fh.write(line(*r[:6], r[6] if tracker else None) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=5)
    a = ap.parse_args(argv)
    import trackeval  # noqa: E402  (the reference; only this script needs it)
    rnd = random.Random(a.seed)
    gt = world(rnd)
    trackers = {"perfect": {q: [r + (1.0,) for r in rows if r[1] >= 0 and r[2] == "Car"] for q, rows in gt.items()},
                "noisy": noisy(rnd, gt), "odd": odd(gt)}
    write(os.path.join(a.out, "gt", "label_02"), gt, False)
    with open(os.path.join(a.out, "gt", "evaluate_tracking.seqmap.training"), "w") as fh:
        fh.write("".join(f"{q:04d} empty 000000 {FRAMES:06d}\n" for q in gt))
    for name, seqs in trackers.items():
        write(os.path.join(a.out, "trackers", name, "data"), seqs, True)
    ev = trackeval.Evaluator({"USE_PARALLEL": False, "PRINT_RESULTS": False, "PRINT_CONFIG": False,
                              "TIME_PROGRESS": False, "OUTPUT_SUMMARY": False, "OUTPUT_DETAILED": False,
                              "PLOT_CURVES": False})
    ds = trackeval.datasets.Kitti2DBox({"GT_FOLDER": os.path.join(a.out, "gt"),
                                        "TRACKERS_FOLDER": os.path.join(a.out, "trackers"), "CLASSES_TO_EVAL": ["car"],
                                        "SPLIT_TO_EVAL": "training", "PRINT_CONFIG": False})
    metrics = [trackeval.metrics.HOTA(), trackeval.metrics.CLEAR({"PRINT_CONFIG": False}),
               trackeval.metrics.Identity({"PRINT_CONFIG": False})]
    res, _ = ev.evaluate([ds], metrics)
    expected = {}
    for tr, r in res["Kitti2DBox"].items():
        c = r["COMBINED_SEQ"]["car"]
        e = {k: float(c["HOTA"][k].mean()) for k in ("HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA")}
        e.update({k: float(c["CLEAR"][k]) for k in ("MOTA", "MOTP", "MODA", "CLR_Re", "CLR_Pr", "IDSW", "MT", "PT",
                                                    "ML", "Frag", "CLR_TP", "CLR_FN", "CLR_FP")})
        e.update({k: float(c["Identity"][k]) for k in ("IDF1", "IDR", "IDP", "IDTP", "IDFN", "IDFP")})
        expected[tr] = e
    with open(os.path.join(a.out, "expected.json"), "w") as fh:
        json.dump({"source": f"TrackEval {getattr(trackeval, '__version__', '1.3.0')} Kitti2DBox car, "
                             f"tools/make_tracking_fixtures.py --seed {a.seed}", "trackers": expected}, fh, indent=1,
                  sort_keys=True)
        fh.write("\n")
    for tr, e in expected.items():
        print(tr, " ".join(f"{k} {v:.4f}" for k, v in sorted(e.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
