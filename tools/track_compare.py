#!/usr/bin/env python3
"""The tracking comparison of docs/tracking.md: on held-out sequences,
  (a) M on every frame + association,
  (b) M every k frames + stereo and temporal alignment following the tracks (snvc track's default), and
      M every k frames + V-A following them (optionally only above a sigma: --refine-above),
  (c) M every k frames + the motion model only,
scored by `snvc eval --tracking` (HOTA / MOTA / IDF1, 2D and 3D IoU), with each variant's network time per frame.

M runs once per frame first, with --detections-out (WORK/m, WORK/detections); every variant then reads those boxes
on its key frames (M is deterministic per frame, so they are the boxes M would give there) and is charged M's
measured mean network time per run for each key frame, plus its own V time (V-A or the alignment). Every `snvc track` call handles one sequence and leaves WORK/<variant>/<seq>.txt and
<seq>.summary.json; a rerun skips what exists (resumable: M on 2,000 frames takes about an hour on 2 cores); delete a variant's folder to rerun it.

usage: track_compare.py --data DIR/training --work DIR [--sequences 0000,0001,...] [--ks 2,5,10]
                        [--align-ks 2,5,10] [--v-sequences 0000,0001] [--v-ks 5] [--refine-above 0,0.5]
                        [--snvc build/snvc]
                        [--markdown FILE]
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time

SUMMARY = re.compile(
    r"tracked (\d+) sequences?, (\d+) frames \(([\d.]+) frames/s\): (\d+) tracks, (\d+) rows; (\d+) key frames "
    r"\((M|detections read), (\d+) ms per frame in M\), (\d+) (?:V-A|alignment) proposals \((\d+) failed, (\d+) ms "
    r"per frame in (?:V-A|alignment)\)")


def parse_summary(line):
    """The numbers of `snvc track`'s summary line (its format: tools/snvc/cmd_track.cpp)."""
    m = SUMMARY.search(line)
    if not m:
        raise ValueError("not an snvc track summary line: %r" % line)
    g = m.groups()
    return {"frames": int(g[1]), "tracks": int(g[3]), "rows": int(g[4]), "key_frames": int(g[5]),
            "m_ran": g[6] == "M", "m_ms_per_frame": float(g[7]), "v_proposals": int(g[8]), "v_failed": int(g[9]),
            "v_ms_per_frame": float(g[10])}


def track_sequence(snvc, data, out_dir, seq, extra):
    """One `snvc track` run for one sequence, unless its output and summary exist."""
    summary_path = os.path.join(out_dir, seq + ".summary.json")
    if os.path.exists(summary_path) and os.path.exists(os.path.join(out_dir, seq + ".txt")):
        with open(summary_path) as f:
            return json.load(f)
    cmd = [snvc, "track", "--data", data, "--out", out_dir, "--sequences", seq] + extra
    t0 = time.time()
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("track_compare: %s failed (exit %d):\n%s%s" % (" ".join(cmd), r.returncode, r.stdout, r.stderr))
    s = parse_summary(r.stdout)
    s["command"] = " ".join(cmd)
    s["wall_s"] = time.time() - t0
    tmp = summary_path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(s, f)
    os.replace(tmp, summary_path)
    return s


def evaluate(snvc, data, det_dir, seqs, similarity):
    out = det_dir.rstrip("/") + ".%s.json" % similarity
    cmd = [snvc, "eval", "--tracking", "--gt", data, "--det", det_dir, "--sequences", ",".join(seqs),
           "--similarity", similarity, "--json", out]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("track_compare: %s failed:\n%s%s" % (" ".join(cmd), r.stdout, r.stderr))
    with open(out) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True, help="tracking split folder (snvc-synth --sequences OUT: OUT/training)")
    ap.add_argument("--work", required=True, help="folder for every variant's outputs (reused when rerun)")
    ap.add_argument("--sequences", default="", help="comma-separated; default every sequence of the seqmap")
    ap.add_argument("--ks", default="2,5,10", help="key-frame intervals of (c)")
    ap.add_argument("--align-ks", default="2,5,10", help="key-frame intervals of (b) with the alignment")
    ap.add_argument("--v-sequences", default="", help="the sequences (b) with V-A runs on (default: --sequences)")
    ap.add_argument("--v-ks", default="5", help="key-frame intervals of (b) with V-A (empty: none)")
    ap.add_argument("--refine-above", default="0", help="comma-separated --refine-above values of (b)")
    ap.add_argument("--snvc", default="build/snvc")
    ap.add_argument("--markdown", default="", help="also write the table to this file")
    a = ap.parse_args()

    seqmap = os.path.join(a.data, "evaluate_tracking.seqmap.training")
    all_seqs = [line.split()[0] for line in open(seqmap) if line.strip()]
    seqs = a.sequences.split(",") if a.sequences else all_seqs
    v_seqs = a.v_sequences.split(",") if a.v_sequences else seqs
    det = os.path.join(a.work, "detections")

    runs = {}  # variant name -> (folder, sequences, summaries)

    def variant(name, folder, sequences, extra):
        summaries = []
        for i, s in enumerate(sequences):
            print("[%s] sequence %s (%d/%d)" % (name, s, i + 1, len(sequences)), file=sys.stderr, flush=True)
            summaries.append(track_sequence(a.snvc, a.data, folder, s, extra))
        runs[name] = (folder, sequences, summaries)

    # M on every frame once (its boxes to WORK/detections, its network time measured), then every variant from them.
    variant("M", os.path.join(a.work, "m"), seqs, ["--key-every", "1", "--refine", "none", "--detections-out", det])
    m_runs = sum(s["key_frames"] for s in runs["M"][2])
    m_ms = sum(s["m_ms_per_frame"] * s["frames"] for s in runs["M"][2]) / max(m_runs, 1)
    del runs["M"]
    variant("(a) M every frame", os.path.join(a.work, "a"), seqs,
            ["--key-every", "1", "--refine", "none", "--detections", det])
    for k in a.ks.split(","):
        variant("(c) M every %s + motion" % k, os.path.join(a.work, "c%s" % k), seqs,
                ["--key-every", k, "--refine", "none", "--detections", det])
    for k in filter(None, a.align_ks.split(",")):
        variant("(b) M every %s + alignment" % k, os.path.join(a.work, "al%s" % k), seqs,
                ["--key-every", k, "--refine", "align", "--detections", det])
    for k in filter(None, a.v_ks.split(",")):
        for tau in a.refine_above.split(","):
            name = "(b) M every %s + V-A" % k + ("" if float(tau) == 0 else " above %s m" % tau)
            variant(name, os.path.join(a.work, "b%s_%s" % (k, tau)), v_seqs,
                    ["--key-every", k, "--refine", "va", "--refine-above", tau, "--detections", det])

    def table(sequences):
        frames = None
        lines = ["| variant | frames | M runs / frame | V proposals / frame | network ms / frame (M + V) | "
                 "× (a) | HOTA | DetA | AssA | MOTA | IDF1 | ID sw. | HOTA 3D | MOTA 3D |",
                 "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        base = None
        for name, (folder, sq, summaries) in runs.items():
            if set(sequences) - set(sq):
                continue
            chosen = [s for s, q in zip(summaries, sq) if q in sequences]
            frames = sum(s["frames"] for s in chosen)
            keys = sum(s["key_frames"] for s in chosen)
            props = sum(s["v_proposals"] for s in chosen)
            v_ms = sum(s["v_ms_per_frame"] * s["frames"] for s in chosen)
            cost = (keys * m_ms + v_ms) / frames
            base = cost if base is None else base
            e2, e3 = (evaluate(a.snvc, a.data, folder, sequences, sim) for sim in ("2d", "3d"))
            lines.append("| %s | %d | %.2f | %.2f | %.0f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %d | %.2f | %.2f |" % (
                name, frames, keys / frames, props / frames, cost, cost / base, 100 * e2["HOTA"], 100 * e2["DetA"],
                100 * e2["AssA"], 100 * e2["MOTA"], 100 * e2["IDF1"], e2["IDSW"], 100 * e3["HOTA"], 100 * e3["MOTA"]))
        return "\n".join(lines)

    out = ["M: %.0f ms per run (mean over %d runs of (a))." % (m_ms, m_runs), "",
           "%d sequences (%s):" % (len(seqs), ",".join(seqs)), "", table(seqs)]
    if v_seqs != seqs:
        out += ["", "%d sequences (%s), where (b) ran:" % (len(v_seqs), ",".join(v_seqs)), "", table(v_seqs)]
    text = "\n".join(out) + "\n"
    print(text)
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
