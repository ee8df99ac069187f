#!/usr/bin/env bash
# Installs the Debian packages (tools/setup/install-deps.sh), configures and builds snvc into build/.
set -euo pipefail
cd "$(dirname "$0")/../.."
bash tools/setup/install-deps.sh "$@"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > build.cmake.log 2>&1 || { cat build.cmake.log; exit 1; }
cmake --build build -j"$(nproc)"
