#!/usr/bin/env bash
# The README's first command: installs the Debian packages, builds, then refines the bundled synthetic sample
# (tests/data/sample: 8 stereo frames and their ESA-noised proposals) with the shipped weights, evaluates the
# proposals and the refined boxes with the KITTI metrics, and draws a bird's-eye view per frame and the left image
# of frame 000000 with the boxes projected. Everything it writes goes to build/demo/.
set -euo pipefail
cd "$(dirname "$0")/../.."
bash tools/setup/build.sh
SAMPLE=tests/data/sample
OUT=build/demo
rm -rf "$OUT"
mkdir -p "$OUT"
echo "== snvc refine (weights/snvc-va-tiny-synthetic.safetensors, lavapipe unless a GPU is present)"
./build/snvc refine --data "$SAMPLE/training" --proposals "$SAMPLE/proposals" --out "$OUT/refined"
echo
echo "== before: the proposals"
./build/snvc eval --gt "$SAMPLE/training/label_2" --det "$SAMPLE/proposals" --classes Car
echo
echo "== after: the refined boxes"
./build/snvc eval --gt "$SAMPLE/training/label_2" --det "$OUT/refined" --classes Car
echo
./build/snvc draw --data "$SAMPLE/training" --proposals "$SAMPLE/proposals" --refined "$OUT/refined" \
  --out "$OUT/pictures" --left 000000
echo "pictures: $OUT/pictures/<id>_bev.png (green ground truth, yellow proposal, red refined) and $OUT/pictures/000000_left.png"
