#!/usr/bin/env bash
# The test command: installs what is needed, builds, and runs the default test suite (ctest, lavapipe).
# Exits non-zero when any test fails. Extra arguments go to ctest (e.g. -R Conv, -L slow).
# --portability instead runs tools/setup/portability.sh: the fixture steps and every test that depends on them under
# other PyTorch kernel paths, thread counts and lavapipe vector widths (what another x86-64 CPU would do).
set -euo pipefail
cd "$(dirname "$0")/../.."
if [[ "${1:-}" == "--portability" ]]; then
  shift
  exec bash tools/setup/portability.sh "$@"
fi
bash tools/setup/build.sh --python
ctest --test-dir build --output-on-failure -LE slow -j1 "$@" 2>&1 | /usr/bin/python3 tools/setup/not_run_summary.py
