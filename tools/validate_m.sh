#!/usr/bin/env bash
# The cascade's report: M alone, M + V-A (all boxes) and M + V-A under two budgets on a held-out split, with the
# KITTI Car AP table and the per-frame time of each.
#
# usage: bash tools/validate_m.sh DATA M_WEIGHTS OUT [VA_WEIGHTS]
#   DATA        dataset root with training/{image_2,image_3,calib,label_2} and ImageSets/val.txt
#   M_WEIGHTS   snvc-m weight file (tools/train_m.py's RUN/model.safetensors)
#   OUT         output folder (created)
#   VA_WEIGHTS  snvc-va weight file (default: the shipped weights/snvc-va-tiny-synthetic.safetensors)
# Writes OUT/<run>/ (labels), OUT/<run>.log (snvc detect's summary), OUT/eval/<run>.json, OUT/report.md. Needs
# build/snvc and Debian's python3 (tools/va_report.py).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 3 || $# -gt 4 ]]; then sed -n 5,11p "$0"; exit 2; fi
DATA=$1 MW=$2 OUT=$3 VA=${4:-weights/snvc-va-tiny-synthetic.safetensors}
SPLIT=$DATA/ImageSets/val.txt
mkdir -p "$OUT/eval"
log() { echo "[validate_m $(date +%H:%M:%S)] $*" >&2; }
run() {  # name, extra detect options...
  local name=$1; shift
  log "detect: $name"
  ./build/snvc detect --data "$DATA/training" --split "$SPLIT" --weights "$MW" --out "$OUT/$name" "$@" | tee "$OUT/$name.log"
  ./build/snvc eval --gt "$DATA/training/label_2" --det "$OUT/$name" --split "$SPLIT" --classes Car \
    --json "$OUT/eval/$name.json" > "$OUT/eval/$name.txt"
}
run m
run m_va_all --refine va --refine-weights "$VA"
run m_va_top5 --refine va --refine-weights "$VA" --refine-budget top:5
run m_va_beyond20 --refine va --refine-weights "$VA" --refine-budget beyond:20
{
  echo "# M and the cascade on $(wc -l < "$SPLIT") frames of $DATA"
  echo
  echo "M: \`$MW\`; V-A: \`$VA\`. Car, IoU 0.7."
  echo
  /usr/bin/python3 tools/va_report.py --split "$SPLIT" --ap "M alone=$OUT/eval/m.json" \
    --ap "M + V-A (all)=$OUT/eval/m_va_all.json" --ap "M + V-A (top 5)=$OUT/eval/m_va_top5.json" \
    --ap "M + V-A (beyond 20 m)=$OUT/eval/m_va_beyond20.json"
  echo
  echo "Per run, snvc detect's summary line:"
  echo
  for n in m m_va_all m_va_top5 m_va_beyond20; do echo "- $n: \`$(tail -1 "$OUT/$n.log")\`"; done
} > "$OUT/report.md"
log "wrote $OUT/report.md"
