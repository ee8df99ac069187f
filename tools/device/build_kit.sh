#!/usr/bin/env bash
# Builds the GPU benchmark kit (README.md here) into KIT (default build-kit, an ignored folder to carry to the
# device machine): snvc-kit and the op tests (no OpenCV: they need only libc, libstdc++ and a Vulkan loader, which
# come along), and the benchmark's inputs (the bundled sample's boxes, tiny batch 16 and paper batch 1, as .npy).
# Needs a build folder: BUILD (default build; bash tools/setup/build.sh makes it); SKIP_BUILD=1 uses it as it is
# (ctest's device.gpu_bench, which runs inside a finished build).
set -euo pipefail
cd "$(dirname "$0")/../.."
KIT=${1:-build-kit}
BUILD=${BUILD:-build}
[[ "${SKIP_BUILD:-0}" == 1 ]] || cmake --build "$BUILD" --target snvc snvc-kit snvc_tests_ops -j"$(nproc)" >/dev/null
rm -rf "$KIT"
mkdir -p "$KIT/bin" "$KIT/lib" "$KIT/inputs"
cp "$BUILD/tools/device/snvc-kit" "$BUILD/snvc_tests_ops" "$KIT/bin/"
# The loader and the C++ runtime of this machine (the kit's binaries need GLIBC 2.35 and GLIBCXX 3.4.29).
for lib in libvulkan.so.1 libstdc++.so.6 libgcc_s.so.1; do
  path=$(ldconfig -p | awk -v l="$lib" '$1 == l && /x86-64/ && !f {print $NF; f = 1}')
  [[ -n "$path" ]] || { echo "build_kit: $lib not found on this machine" >&2; exit 1; }
  cp -L "$path" "$KIT/lib/"
done
"$BUILD/snvc" bench model --preset tiny --batch 16 --save-inputs "$KIT/inputs/tiny" --no-run
"$BUILD/snvc" bench model --preset paper --batch 1 --save-inputs "$KIT/inputs/paper" --no-run
echo "kit: $KIT ($(du -sh "$KIT" | cut -f1); carry it with the tree: run's carry [\"$KIT\"])"
