#!/usr/bin/env bash
# Installs the Debian packages snvc needs to build, test and run (idempotent; needs root or sudo).
# --python also installs what the Python tools (reference model, converter, training) need.
set -euo pipefail

build_pkgs=(
  cmake g++ make pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  glslang-tools
  libeigen3-dev libopencv-dev
  libgtest-dev nlohmann-json3-dev
  pybind11-dev python3-dev
)
python_pkgs=(python3 python3-numpy python3-opencv python3-torch)

want=("${build_pkgs[@]}")
if [[ "${1:-}" == "--python" ]]; then want+=("${python_pkgs[@]}"); fi

missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#want[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
