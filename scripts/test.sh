#!/usr/bin/env bash
# Sets up (scripts/bootstrap.sh) and runs every test: the C++ suite under
# ctest and the Python suite under pytest. Fails if either fails.
set -uo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh || exit 1

status=0
echo "== ctest (C++ core) =="
cmake -S . -B build/ctest -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE="$PWD/.venv/bin/python" >/dev/null \
  && cmake --build build/ctest -j "$(nproc)" >/dev/null \
  && ctest --test-dir build/ctest --output-on-failure || status=1

echo "== pytest (Python layer, against the installed package) =="
.venv/bin/python -m pytest -q tests || status=1
exit $status
