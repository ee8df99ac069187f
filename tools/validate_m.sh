#!/usr/bin/env bash
# The cascade's report: M alone, M + V-A / M + V-S (all boxes) and under two budgets on a held-out split, with the
# KITTI Car AP table and the per-frame time of each.
#
# usage: bash tools/validate_m.sh DATA M_WEIGHTS OUT [VA_WEIGHTS [VS_WEIGHTS]]
#   DATA        dataset root with training/{image_2,image_3,calib,label_2} and ImageSets/val.txt
#   M_WEIGHTS   snvc-m weight file (tools/train_m.py's RUN/model.safetensors)
#   OUT         output folder (created)
#   VA_WEIGHTS  snvc-va weight file (default: the shipped weights/snvc-va-tiny-synthetic.safetensors)
#   VS_WEIGHTS  snvc-vs weight file (default: the shipped weights/snvc-vs-tiny-synthetic.safetensors)
# VALIDATE_M_SPLIT: the frame list (default DATA/ImageSets/val.txt; e.g. a head of it for a quicker report).
# VALIDATE_M_RUNS picks the runs (default "m m_va_all m_va_top5 m_va_beyond20 m_vs_all m_vs_top5 m_vs_beyond20";
# the *_all runs refine up to 30 boxes a frame, the slowest; m_va_time3s / m_vs_time3s: batches of 2 while the
# frame's V time stays under 3 s). Writes OUT/<run>/ (labels), OUT/<run>.log (snvc detect's summary), OUT/eval/<run>.json,
# OUT/report.md. Needs build/snvc and Debian's python3 (tools/va_report.py).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 3 || $# -gt 5 ]]; then sed -n 5,14p "$0"; exit 2; fi
DATA=$1 MW=$2 OUT=$3 VA=${4:-weights/snvc-va-tiny-synthetic.safetensors} VS=${5:-weights/snvc-vs-tiny-synthetic.safetensors}
SPLIT=${VALIDATE_M_SPLIT:-$DATA/ImageSets/val.txt}
[[ -f $SPLIT ]] || { echo "validate_m: no split file $SPLIT" >&2; exit 2; }
mkdir -p "$OUT/eval"
log() { echo "[validate_m $(date +%H:%M:%S)] $*" >&2; }
run() {  # name, extra detect options...
  local name=$1; shift
  log "detect: $name"
  ./build/snvc detect --data "$DATA/training" --split "$SPLIT" --weights "$MW" --out "$OUT/$name" "$@" | tee "$OUT/$name.log"
  ./build/snvc eval --gt "$DATA/training/label_2" --det "$OUT/$name" --split "$SPLIT" --classes Car \
    --json "$OUT/eval/$name.json" > "$OUT/eval/$name.txt"
}
RUNS=${VALIDATE_M_RUNS:-m m_va_all m_va_top5 m_va_beyond20 m_vs_all m_vs_top5 m_vs_beyond20}
declare -A OPTS=([m]="")
declare -A NAMES=([m]="M alone")
for v in va vs; do
  V=V-${v#v}; V=${V^^}
  OPTS[m_${v}_all]="--refine $v"; NAMES[m_${v}_all]="M + $V (all)"
  OPTS[m_${v}_top5]="--refine $v --refine-budget top:5"; NAMES[m_${v}_top5]="M + $V (top 5)"
  OPTS[m_${v}_beyond20]="--refine $v --refine-budget beyond:20"; NAMES[m_${v}_beyond20]="M + $V (beyond 20 m)"
  OPTS[m_${v}_time3s]="--refine $v --refine-budget time:3000 --refine-batch 2"; NAMES[m_${v}_time3s]="M + $V (3 s a frame)"
done
for r in $RUNS; do
  [[ -n "${NAMES[$r]:-}" ]] || { echo "validate_m: unknown run '$r'" >&2; exit 2; }
  read -r -a extra <<< "${OPTS[$r]}"
  case $r in m_va_*) extra+=(--refine-weights "$VA") ;; m_vs_*) extra+=(--refine-weights "$VS") ;; esac
  run "$r" "${extra[@]}"
done
APS=()
for r in $RUNS; do APS+=(--ap "${NAMES[$r]}=$OUT/eval/$r.json"); done
{
  echo "# M and the cascade on $(wc -l < "$SPLIT") frames of $DATA"
  echo
  echo "M: \`$MW\`; V-A: \`$VA\`; V-S: \`$VS\`. Car, IoU 0.7."
  echo
  /usr/bin/python3 tools/va_report.py --split "$SPLIT" "${APS[@]}"
  echo
  echo "Per run, snvc detect's summary line:"
  echo
  for n in $RUNS; do echo "- $n: \`$(tail -1 "$OUT/$n.log")\`"; done
} > "$OUT/report.md"
log "wrote $OUT/report.md"
