#!/usr/bin/env bash
# Fuzzes one target with libFuzzer under AddressSanitizer and UndefinedBehaviorSanitizer:
#   bash tools/fuzz/run.sh TARGET SECONDS [JOBS]      TARGET: safetensors | label | calib | image_crop
# Builds build-fuzz/TARGET/fuzz_TARGET with clang (Debian clang-14 and its libclang-rt-14-dev, or clang-15 with
# libfuzzer-15-dev), starts from the committed corpus tools/fuzz/corpus/TARGET (new inputs go to
# build-fuzz/TARGET/corpus, never into the repository), 1 s timeout per input, and stops after SECONDS. Prints
# libFuzzer's last status line (executions, coverage); exits non-zero on a crash, a hang or a sanitizer report,
# leaving the reproducer in build-fuzz/TARGET/ (crash-*, timeout-*, leak-*).
set -euo pipefail
cd "$(dirname "$0")/../.."
target=${1:?usage: tools/fuzz/run.sh TARGET SECONDS [JOBS]}
seconds=${2:?usage: tools/fuzz/run.sh TARGET SECONDS [JOBS]}
jobs=${3:-1}
case "$target" in
  safetensors) src=(engine/model/safetensors.cpp engine/model/config.cpp engine/model/main_config.cpp) ;;
  label) src=(engine/kitti/label.cpp engine/kitti/tracking.cpp) ;;
  calib) src=(engine/kitti/calib.cpp) ;;
  image_crop) src=(engine/util/image_io.cpp engine/geometry/roi.cpp engine/geometry/angles.cpp engine/model/config.cpp
                   engine/kitti/label.cpp engine/kitti/calib.cpp) ;;
  *) echo "run.sh: unknown target '$target' (safetensors, label, calib, image_crop)" >&2; exit 2 ;;
esac
src+=(engine/kitti/text.cpp engine/util/file_io.cpp)
cxx=""
for c in clang++-15 clang++-14 clang++; do command -v "$c" > /dev/null && { cxx=$c; break; }; done
[[ -n "$cxx" ]] || { echo "run.sh: no clang++ (apt-get install clang-14 libclang-rt-14-dev)" >&2; exit 2; }
# One working folder per target: libFuzzer writes its reproducers and, with several jobs, its fuzz-<job>.log files
# into the current folder, so runs of two targets at once must not share one.
work=build-fuzz/$target
mkdir -p "$work"/corpus
bin=$work/fuzz_$target
"$cxx" -std=c++20 -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
  -Iinclude -Iengine -I/usr/include/eigen3 $(pkg-config --cflags opencv4) tools/fuzz/fuzz_"$target".cpp "${src[@]}" \
  $(pkg-config --libs opencv4) -o "$bin"
echo "run.sh: $bin built with $cxx; fuzzing for $seconds s ($jobs job(s))"
cd "$work"
log=fuzz.log
par=()
[[ "$jobs" -gt 1 ]] && par=(-jobs="$jobs" -workers="$jobs")  # job mode: each worker logs to fuzz-<job>.log
set +e
UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ./fuzz_"$target" -max_total_time="$seconds" -timeout=1 \
  -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 ${par[@]+"${par[@]}"} \
  corpus ../../tools/fuzz/corpus/"$target" > "$log" 2>&1
rc=$?
set -e
cat fuzz-*.log >> "$log" 2> /dev/null || true
grep -E "^#[0-9]+.*(DONE|pulse|NEW|REDUCE)" "$log" | tail -1 || true
grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$log" || true
if [[ $rc -ne 0 ]]; then
  echo "run.sh: FINDING (exit $rc): see $work/$log" >&2
  grep -E "ERROR|SUMMARY|runtime error|crash-|timeout-" "$log" | head -20 >&2
fi
exit $rc
