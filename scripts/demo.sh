#!/usr/bin/env bash
# Sets up what the main job needs and runs it: a virtual environment in .venv
# with the package built by `pip install .` (a C++17 compiler and Python >= 3.9
# with venv; the build tools come from PyPI), then plans the bundled demo
# scene with plain A*, LLM-A* and MMP-A* on offline providers (no key, no
# network at run time), prints the summary and writes the comparison picture.
# The test tools (doctest, clang, linters) are scripts/bootstrap.sh's, not this.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check .
mkdir -p out
.venv/bin/mmp plan --demo --out-image out/demo.png "$@"
