#!/usr/bin/env bash
# The README's first command: installs the Debian packages, builds, then refines the bundled synthetic sample
# (tests/data/sample: 8 stereo frames and their ESA-noised proposals) with the shipped weights, evaluates the
# proposals and the refined boxes with the KITTI metrics, and draws a bird's-eye view per frame and the left image
# of frame 000000 with the boxes projected; then the cascade on the same frames: the main-scale network M alone and
# M + V-A under the shipped cascade policy (weights/cascade-policy-va-tiny.json: the 6 best boxes of each frame
# refined, V's box taken beyond 15 m, M's kept nearer) and M + stereo alignment under its shipped policy
# (weights/cascade-policy-align-tiny.json), all evaluated, with a bird's-eye view per frame.
# Last, snvc track on the bundled sequence (tests/data/sample_sequence), its tracking metrics and an MP4 video.
# Everything it writes goes to build/demo/.
set -euo pipefail
cd "$(dirname "$0")/../.."
bash tools/setup/build.sh
SAMPLE=tests/data/sample
OUT=build/demo
rm -rf "$OUT"
mkdir -p "$OUT"
evaluate() {  # title, detections folder
  echo
  echo "== $1"
  ./build/snvc eval --gt "$SAMPLE/training/label_2" --det "$2" --classes Car
}
echo "== snvc refine (weights/snvc-va-tiny-synthetic.safetensors, lavapipe unless a GPU is present)"
./build/snvc refine --data "$SAMPLE/training" --proposals "$SAMPLE/proposals" --out "$OUT/refined"
evaluate "before: the proposals" "$SAMPLE/proposals"
evaluate "after: the refined boxes" "$OUT/refined"
echo
./build/snvc draw --data "$SAMPLE/training" --proposals "$SAMPLE/proposals" --refined "$OUT/refined" \
  --out "$OUT/pictures" --left 000000
echo "pictures: $OUT/pictures/<id>_bev.png (green ground truth, yellow proposal, red refined) and $OUT/pictures/000000_left.png"
echo
echo "== the cascade: M alone, then M + V-A and M + stereo alignment under their shipped cascade policies"
./build/snvc detect --data "$SAMPLE/training" --out "$OUT/m"
./build/snvc detect --data "$SAMPLE/training" --out "$OUT/m_va" --refine va --bev-out "$OUT/cascade"
./build/snvc detect --data "$SAMPLE/training" --out "$OUT/m_align" --refine align --bev-out "$OUT/cascade_align"
evaluate "M alone" "$OUT/m"
evaluate "M + V-A (cascade policy)" "$OUT/m_va"
evaluate "M + stereo alignment (cascade policy)" "$OUT/m_align"
echo "pictures: $OUT/cascade/<id>_bev.png (green ground truth, yellow M + V-A), $OUT/cascade_align/<id>_bev.png"
echo "(yellow M + stereo alignment)"
echo "8 frames are too few to measure the cascade's gain (the devkit's AP needs >= 40 matches per difficulty). On"
echo "held-out frames M + stereo alignment gains +5.1 (323 frames, cross-fitted) to +6.8 and +7.1 (two fresh sets of"
echo "320) AP_3D moderate over M alone: docs/cascade.md"
echo
echo "== snvc track on the bundled sequence (tests/data/sample_sequence: 20 frames at 10 Hz, 9 cars): M on every"
echo "   5th frame, stereo and temporal alignment following every track in between; then its tracking metrics"
echo "   and a video"
SEQ=tests/data/sample_sequence/training
./build/snvc track --data "$SEQ" --out "$OUT/track"
./build/snvc eval --tracking --gt "$SEQ" --det "$OUT/track"
./build/snvc draw --video "$OUT/track/0000.mp4" --data "$SEQ" --sequence 0000 --tracks "$OUT/track/0000.txt"
echo "video: $OUT/track/0000.mp4 (left image with the tracks' boxes and ids, beside the bird's-eye view with trails)"
