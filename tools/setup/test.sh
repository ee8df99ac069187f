#!/usr/bin/env bash
# The test command: installs what is needed, builds, and runs the default test suite (ctest, lavapipe).
# Exits non-zero when any test fails. Extra arguments go to ctest (e.g. -R Conv, -L slow).
set -euo pipefail
cd "$(dirname "$0")/../.."
bash tools/setup/build.sh --python
ctest --test-dir build --output-on-failure -LE slow -j1 "$@"
