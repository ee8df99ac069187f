#!/usr/bin/env bash
# Creates .venv (with Debian's torch 1.13 visible through --system-site-packages) and installs the benchmark
# peers from PyPI: onnxruntime, and with --current-torch the current PyTorch release (CPU wheel) as well.
# Only tools/bench/bench_peers.py uses it; the engine, its tests and CI do not.
set -euo pipefail
cd "$(dirname "$0")/../.."
if ! /usr/bin/python3 -c "import ensurepip" 2>/dev/null; then
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq python3-venv
fi
[[ -x .venv/bin/python ]] || /usr/bin/python3 -m venv --system-site-packages .venv
.venv/bin/pip install -q --upgrade pip
# numpy < 2: Debian's torch 1.13 is built against the numpy 1.x ABI.
.venv/bin/pip install -q onnxruntime "numpy<2"
if [[ "${1:-}" == "--current-torch" ]]; then
  # --upgrade: Debian's torch 1.13 (visible through --system-site-packages) would otherwise satisfy "torch".
  .venv/bin/pip install -q --upgrade torch  # large: the PyPI wheel pulls its CUDA libraries too
  .venv/bin/pip install -q onnx onnxscript  # torch 2's ONNX exporter needs them
fi
.venv/bin/python -c "import onnxruntime, torch; print('onnxruntime', onnxruntime.__version__, '/ torch', torch.__version__)"
