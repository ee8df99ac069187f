#!/usr/bin/env bash
# Installs the build in BUILD_DIR into a fresh prefix, then configures and builds tests/consumer (a separate project
# using find_package(snvc CONFIG REQUIRED) -> snvc::snvc) against it, runs it on a frame of the installed sample,
# and checks the installed program finds its shipped weights there (not in the source tree) and the pkg-config file.
# usage: bash tools/setup/consumer_test.sh BUILD_DIR
set -euo pipefail
SRC="$(cd "$(dirname "$0")/../.." && pwd)"
BUILD="$(cd "${1:?usage: consumer_test.sh BUILD_DIR}" && pwd)"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/snvc_consumer.XXXXXX")"
trap 'rm -rf "$WORK"' EXIT
P="$WORK/prefix"
cmake --install "$BUILD" --prefix "$P" >"$WORK/install.log"
for f in bin/snvc bin/snvc-synth include/snvc/snvc.hpp include/snvc/refine/box_refiner.hpp share/snvc/weights/snvc-va-tiny-synthetic.safetensors \
         share/snvc/weights/cascade-policy-va-tiny.json share/snvc/weights/cascade-policy-align-tiny.json \
         share/snvc/sample/training/calib/000000.txt; do
  [[ -e "$P/$f" ]] || { echo "consumer_test: $P/$f was not installed" >&2; exit 1; }
done
LIBDIR="$(dirname "$(find "$P" -name snvcConfig.cmake -print -quit)")"
[[ -n "$LIBDIR" ]] || { echo "consumer_test: no snvcConfig.cmake installed" >&2; exit 1; }
cmake -S "$SRC/tests/consumer" -B "$WORK/build" -DCMAKE_PREFIX_PATH="$P" -DCMAKE_BUILD_TYPE=Release >"$WORK/configure.log"
cmake --build "$WORK/build" -j2 >"$WORK/build.log" || { cat "$WORK/build.log" >&2; exit 1; }
out="$("$WORK/build/refine_one" "$P/share/snvc/sample/training" 000000)"
echo "$out"
[[ "$out" == *"(refined)"* ]] || { echo "consumer_test: the car was not refined" >&2; exit 1; }
# The installed program looks for its default weights in the prefix, never in the source tree: with the prefix's
# copy moved away, its error names the prefix's path.
mv "$P/share/snvc/weights/snvc-va-tiny-synthetic.safetensors" "$WORK/va.safetensors"
set +e
msg="$("$P/bin/snvc" refine --data "$P/share/snvc/sample/training" --proposals "$P/share/snvc/sample/proposals" \
        --out "$WORK/out" 2>&1)"
set -e
mv "$WORK/va.safetensors" "$P/share/snvc/weights/snvc-va-tiny-synthetic.safetensors"
[[ "$msg" == *"$P/share/snvc/weights/snvc-va-tiny-synthetic.safetensors does not exist"* ]] ||
  { echo "consumer_test: the installed snvc did not look for its weights in the prefix: $msg" >&2; exit 1; }
export PKG_CONFIG_PATH="$(dirname "$(find "$P" -name snvc.pc -print -quit)")"
pkg-config --cflags --libs snvc >/dev/null
inc="$(pkg-config --variable=includedir snvc)"
lib="$(pkg-config --variable=libdir snvc)"
[[ -f "$inc/snvc/refine/box_refiner.hpp" && -f "$lib/libsnvc_engine.a" ]] ||
  { echo "consumer_test: pkg-config snvc points to $inc and $lib, not into the prefix" >&2; exit 1; }
# The same consumer built with pkg-config alone (its Libs: every layer in link order, then the dependencies).
# shellcheck disable=SC2046
g++ -O1 -DSNVC_WEIGHTS_DIR="\"$(pkg-config --variable=weightsdir snvc)\"" "$SRC/tests/consumer/refine_one.cpp" \
  -o "$WORK/refine_one_pc" $(pkg-config --cflags --libs snvc) 2>"$WORK/pc_build.log" ||
  { cat "$WORK/pc_build.log" >&2; echo "consumer_test: building with pkg-config snvc failed" >&2; exit 1; }
out="$("$WORK/refine_one_pc" "$P/share/snvc/sample/training" 000000)"
[[ "$out" == *"(refined)"* ]] || { echo "consumer_test: the pkg-config build did not refine the car" >&2; exit 1; }
echo "consumer_test: installed to a fresh prefix, tests/consumer built (CMake package and pkg-config) and ran against it"
