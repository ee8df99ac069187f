#!/usr/bin/env bash
# The V-A validation report: ESA-noised ground-truth proposals of a held-out split, refined, evaluated before and
# after, per depth bin, the part-count ablation, 2x noise, and the engine against the PyTorch reference.
#
# usage: bash tools/validate_va.sh DATA WEIGHTS OUT [--ablations engine|reference]
#   DATA     dataset root with training/{image_2,image_3,calib,label_2} and ImageSets/val.txt
#   WEIGHTS  snvc weight file
#   OUT      output folder (created; existing results in it are replaced)
#   --ablations  who refines for the ablation and 2x-noise runs: engine (snvc refine, default) or reference
#            (tools/refine_reference.py: the same numbers to ~1e-6 m, as the agreement check shows, in a fraction
#            of the time on a 2-core CPU)
# SNVC_VALIDATE_REUSE=1 keeps refined folders that a previous run finished (their .log holds the summary).
# Writes OUT/report.md (tables), OUT/depth_bins.png, OUT/*.json, and the refined folders. Needs build/snvc and
# Debian's python3-torch, python3-opencv.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 3 ]]; then sed -n 5,15p "$0"; exit 2; fi
DATA=$1 WEIGHTS=$2 OUT=$3
ABL=engine
if [[ $# -gt 3 ]]; then
  [[ $# -eq 5 && $4 == --ablations && ( $5 == engine || $5 == reference ) ]] || { echo "usage: see $0" >&2; exit 2; }
  ABL=$5
fi
PY=/usr/bin/python3
SPLIT=$DATA/ImageSets/val.txt
GT=$DATA/training/label_2
mkdir -p "$OUT/eval"
log() { echo "[validate_va $(date +%H:%M:%S)] $*" >&2; }

for s in 1 2; do
  $PY tools/make_proposals.py --data "$DATA/training" --split "$SPLIT" --out "$OUT/proposals_x$s" --seed 2027 --scale $s
done

refine() {  # runner noise parts
  local dir="$OUT/$1_x$2_$3"
  if [[ -n "${SNVC_VALIDATE_REUSE:-}" && -s "$dir.log" ]]; then log "reusing $dir"; return; fi
  log "refine: $1, noise x$2, parts $3"
  if [[ $1 == engine ]]; then
    ./build/snvc refine --data "$DATA/training" --proposals "$OUT/proposals_x$2" --split "$SPLIT" --out "$dir" \
      --weights "$WEIGHTS" --parts "$3" | tee "$dir.log"
  else
    $PY tools/refine_reference.py --data "$DATA/training" --proposals "$OUT/proposals_x$2" --split "$SPLIT" \
      --out "$dir" --weights "$WEIGHTS" --parts "$3" | tee "$dir.log"
  fi
}
refine engine 1 all
refine reference 1 all
refine "$ABL" 1 center
refine "$ABL" 2 all
refine "$ABL" 2 center

evaluate() {  # name folder
  ./build/snvc eval --gt "$GT" --det "$2" --split "$SPLIT" --classes Car --json "$OUT/eval/$1.json" > "$OUT/eval/$1.txt"
}
evaluate proposals_x1 "$OUT/proposals_x1"
evaluate proposals_x2 "$OUT/proposals_x2"
evaluate engine_x1_all "$OUT/engine_x1_all"
for run in x1_center x2_all x2_center; do evaluate "${ABL}_$run" "$OUT/${ABL}_$run"; done

{
  echo "# V-A validation: $(basename "$WEIGHTS") on $DATA ($(wc -l < "$SPLIT") val frames)"
  echo
  echo "## KITTI metrics (Car, IoU 0.7), before and after refinement"
  echo
  $PY tools/va_report.py --split "$SPLIT" --json "$OUT/ap.json" \
    --ap "proposals (sigma x1)=$OUT/eval/proposals_x1.json" \
    --ap "refined, 9 parts (engine)=$OUT/eval/engine_x1_all.json" \
    --ap "refined, centre only ($ABL)=$OUT/eval/${ABL}_x1_center.json" \
    --ap "proposals (sigma x2)=$OUT/eval/proposals_x2.json" \
    --ap "refined x2, 9 parts ($ABL)=$OUT/eval/${ABL}_x2_all.json" \
    --ap "refined x2, centre only ($ABL)=$OUT/eval/${ABL}_x2_center.json"
  echo
  echo "## Errors per depth bin (sigma x1)"
  echo
  $PY tools/va_report.py --gt "$GT" --split "$SPLIT" --proposals "$OUT/proposals_x1" --json "$OUT/depth_bins.json" \
    --plot "$OUT/depth_bins.png" --refined "refined (9 parts)=$OUT/engine_x1_all" --refined "refined (centre only)=$OUT/${ABL}_x1_center"
  echo
  echo "## Errors per depth bin (sigma x2)"
  echo
  $PY tools/va_report.py --gt "$GT" --split "$SPLIT" --proposals "$OUT/proposals_x2" --json "$OUT/depth_bins_x2.json" \
    --plot "$OUT/depth_bins_x2.png" --refined "refined (9 parts)=$OUT/${ABL}_x2_all" --refined "refined (centre only)=$OUT/${ABL}_x2_center"
  echo
  echo "## Engine (snvc refine) vs PyTorch reference (tools/refine_reference.py), sigma x1, K = 9"
  echo
  $PY tools/va_report.py --split "$SPLIT" --compare "$OUT/engine_x1_all" "$OUT/reference_x1_all"
  echo
  echo "Timing: $(tail -1 "$OUT/engine_x1_all.log")"
} > "$OUT/report.md"
cat "$OUT/report.md"
