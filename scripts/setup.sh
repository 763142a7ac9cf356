#!/usr/bin/env bash
# The first command for a new user: install everything, then run the bundled pick-and-place program
# headless in the simulator (pybullet DIRECT mode), printing each step and a summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
exec .venv/bin/pbd run programs/pick-and-place.yaml "$@"
