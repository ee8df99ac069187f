#!/usr/bin/env bash
# The host-only suites under AddressSanitizer + UndefinedBehaviorSanitizer: configures build-asan/ with
# -DSNVC_SANITIZE=address,undefined, builds the test programs they need, and runs the KITTI readers and writers,
# the evaluator (tracking metrics too), the tracker, the geometry, image decoding and V-A's crops (fuzz corpus), the weight and config loading, M's decoding and NMS, the cascade
# policy, the commands' input-error tests (they fail before any network is built) and the fuzz corpus replay.
# Any sanitizer finding aborts its test. ~15 min on 2 cores, most of it the build.
# usage: bash tools/setup/sanitize.sh [--all] [extra ctest arguments]
#   --all: the whole default suite under the sanitizers, lavapipe included (the snvc program and every test
#          program instrumented; Mesa and the Vulkan loader are not). Leak checking stays off:
#          the loader and Mesa keep allocations until exit by design (with it on, a test program using lavapipe
#          reports one 128-byte leak allocated from a module already unloaded at exit, no snvc frame, so no
#          suppression can name it). python.test_python_api is left out (the module is not built here: an
#          instrumented extension would need the ASan runtime preloaded into Python), and install.consumer (below).
#          Extra arguments go to ctest (e.g. -j2). 2026-12-18: its 263 tests all passed, 848.6 s of tests with -j2
#          on 2 cores after the build (fixtures copied from a normal build first; see docs/testing.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
all=0
if [[ "${1:-}" == "--all" ]]; then all=1; shift; fi
bash tools/setup/install-deps.sh --python
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSNVC_SANITIZE=address,undefined -DSNVC_PYTHON_MODULE=OFF \
  > build-asan.cmake.log 2>&1 || { cat build-asan.cmake.log; exit 1; }
if [[ $all -eq 1 ]]; then
  cmake --build build-asan -j"$(nproc)"
  export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
  # install.consumer is left out too: it installs the instrumented static libraries and builds tests/consumer
  # against them as a user would, without -fsanitize, which cannot link (__asan_* / __ubsan_* undefined).
  ctest --test-dir build-asan --output-on-failure -j1 -LE slow -E '^(python\.test_python_api|install\.consumer)$' \
    --timeout 7200 "$@"
  exit
fi
cmake --build build-asan -j"$(nproc)" --target snvc snvc_tests_kitti snvc_tests_eval snvc_tests_geometry \
  snvc_tests_util snvc_tests_model snvc_tests_detect snvc_tests_refine snvc_tests_track snvc-fuzz-replay-safetensors \
  snvc-fuzz-replay-label snvc-fuzz-replay-calib snvc-fuzz-replay-image_crop
# detect_leaks=0: the Vulkan loader and Mesa keep allocations until exit by design; the host-only tests below do
# not create a device, but the refine/detect CLI tests start the snvc program, which may.
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# -FS parity_fixtures: none of the selected tests reads the generated fixtures (their generation is Python); -E: the
# RefineErrors test that does (its error comes from a network run on the fixture's weights).
ctest --test-dir build-asan --output-on-failure -j1 -FS parity_fixtures \
  -E '^RefineErrors\.BrokenWeights$' \
  -R '^((ApConventions|BevCorners|BevOverlap|Box3dOverlap|DevkitFixture|ImageOverlap|KittiAp|RecallThresholds|Report|LoadFrames|KittiCalib|KittiLabel|KittiProblems|KittiText|KittiTracking|TrackingAssignment|TrackingEval|SplitFile|Velodyne|Geometry|ImageIo|SafeTensorsFile|ModelConfig|MainConfig|WeightLoading|CascadePolicy|DetectDecode|DetectNms|DetectPostprocess|Postprocess|RefineErrors|TrackKalman|Tracker|ImageBox)\.|DetectCli\.(UsageErrorsExitTwo|BadInputFailsCleanly)$|TrackCli\.(UsageErrorsExitTwo|BadInputFailsCleanly|GroundTruthDetectionsGiveTracksTheEvaluatorScores)$|fuzz\.replay_)' "$@"
