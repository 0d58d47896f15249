#!/usr/bin/env bash
# Sets up (scripts/bootstrap.sh) and runs the main job: plan the bundled demo
# scene with plain A*, LLM-A* and MMP-A* on offline providers (no key, no
# network), print the summary and write the comparison picture.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
mkdir -p out
.venv/bin/mmp plan --demo --out-image out/demo.png "$@"
