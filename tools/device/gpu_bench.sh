#!/usr/bin/env bash
# The GPU benchmark (README.md here): on a machine with a Vulkan driver (a lent NVIDIA machine: driver, CMake and
# PyTorch, none of this project's libraries), from the repository root, with the kit build_kit.sh made:
#   bash tools/device/gpu_bench.sh [--quick] [KIT]          (KIT default build-kit; results in $OUT or KIT/results)
# Runs `snvc devices`, the op tests, `snvc bench ops`, `snvc bench model` for tiny (batch 1 and 16, Winograd and
# direct, and with the conv kernels that exchange through shared memory) and paper (batch 1), and the PyTorch reference on the same inputs on CUDA (CPU where torch has no CUDA)
# for the ratio. Here, against lavapipe, --quick (tiny only, fewer runs) is its test (ctest device.gpu_bench).
set -uo pipefail
cd "$(dirname "$0")/../.."
QUICK=0
[[ "${1:-}" == "--quick" ]] && { QUICK=1; shift; }
KIT=${1:-build-kit}
RES=${OUT:-$KIT/results}
[[ -x "$KIT/bin/snvc-kit" ]] || { echo "gpu_bench: no kit in $KIT (run bash tools/device/build_kit.sh)" >&2; exit 1; }
KIT=$(cd "$KIT" && pwd)
mkdir -p "$RES"
export LD_LIBRARY_PATH="$KIT/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
# NVIDIA's container images keep the Vulkan ICD outside the loader's default folders.
nv=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [[ -z "${VK_DRIVER_FILES:-}" && -f "$nv" ]] && ! ls /usr/share/vulkan/icd.d/nvidia* /etc/vulkan/icd.d/nvidia* >/dev/null 2>&1; then
  export VK_DRIVER_FILES=$nv
fi
glibc=$(ldd --version 2>/dev/null | head -1 | grep -o '[0-9]*\.[0-9]*$')
if [[ -n "$glibc" ]] && [[ "$(printf '%s\n2.35\n' "$glibc" | sort -V | head -1)" != "2.35" ]]; then
  echo "gpu_bench: glibc $glibc is older than the 2.35 the kit was built against" >&2
  exit 1
fi
PY=${PYTHON:-python3}
fail=0
step() {  # step NAME TIMEOUT_S COMMAND...: runs it, its output to the log and RES/NAME.txt
  local name=$1 t=$2
  shift 2
  echo "== $name: $*" | tee -a "$RES/log.txt"
  timeout "$t" "$@" >"$RES/$name.txt" 2>&1
  local rc=$?
  tail -n 40 "$RES/$name.txt" | tee -a "$RES/log.txt"
  echo "== $name: exit $rc" | tee -a "$RES/log.txt"
  [[ $rc -eq 0 ]] || fail=1
}
K="$KIT/bin/snvc-kit"
: >"$RES/log.txt"
step devices 60 "$K" devices
step op_tests 300 env SNVC_SOURCE_DIR="$PWD" "$KIT/bin/snvc_tests_ops" --gtest_brief=1
if [[ $QUICK -eq 1 ]]; then
  step tiny 300 "$K" bench model --preset tiny --batch 1,16 --reps 1 --load-inputs "$KIT/inputs/tiny" --json "$RES/tiny.json"
  step peers_tiny 300 "$PY" tools/bench/bench_peers.py --snvc "$K" --inputs "$KIT/inputs/tiny" --preset tiny \
    --batch 16 --rounds 1 --reps 1 --no-onnx --torch-device cuda
else
  step ops 120 "$K" bench ops --reps 5
  step tiny 120 "$K" bench model --preset tiny --batch 1,16 --reps 5 --load-inputs "$KIT/inputs/tiny" --json "$RES/tiny.json"
  step tiny_direct 120 env SNVC_CONV=direct "$K" bench model --preset tiny --batch 1,16 --reps 5 \
    --load-inputs "$KIT/inputs/tiny" --json "$RES/tiny_direct.json"
  step tiny_shared 120 env SNVC_CONV_EXCHANGE=shared "$K" bench model --preset tiny --batch 1,16 --reps 5 \
    --load-inputs "$KIT/inputs/tiny" --json "$RES/tiny_shared.json"
  step paper 150 "$K" bench model --preset paper --batch 1 --reps 3 --load-inputs "$KIT/inputs/paper" --json "$RES/paper.json"
  step peers_tiny 150 "$PY" tools/bench/bench_peers.py --snvc "$K" --inputs "$KIT/inputs/tiny" --preset tiny \
    --batch 16 --rounds 3 --reps 5 --no-onnx --torch-device cuda --with-direct
  step peers_paper 150 "$PY" tools/bench/bench_peers.py --snvc "$K" --inputs "$KIT/inputs/paper" --preset paper \
    --batch 1 --rounds 3 --reps 3 --no-onnx --torch-device cuda
fi
echo "gpu_bench: results in $RES ($([[ $fail -eq 0 ]] && echo 'every step passed' || echo 'a step FAILED'))"
exit $fail
