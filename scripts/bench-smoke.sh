#!/usr/bin/env bash
# CI smoke of every benchmark in its quick mode (the figures in docs/benchmarks.md come from the full
# modes). Outputs go to a temporary folder.
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(mktemp -d)
pbd=.venv/bin/pbd
$pbd bench run --quick --out "$out/run"
if [ -n "${PBD_MOSD:-}" ] || [ -d ../shared/data/mosd ]; then
  $pbd bench segment --quick --out "$out/segment"
  $pbd bench segment-cv --quick --out "$out/segment-cv"
  $pbd bench open3d --quick --out "$out/open3d"
  # the PCL anchor is optional: it runs when libpcl-dev is installed and says why it is skipped otherwise
  $pbd bench segment --quick --segmenter euclidean --pcl --out "$out/segment-pcl"
else
  echo "skipping pbd bench segment --quick and segment-cv --quick: no mOSD dataset (set PBD_MOSD or put shared/ beside the clone)"
fi
$pbd bench rank --quick
$pbd bench retrain --quick
$pbd bench grasp --quick --out "$out/grasp"
$pbd bench learn --quick --out "$out/learn"
$pbd bench replay --quick --out "$out/replay"
if .venv/bin/python -c "import ray" 2>/dev/null; then
  # the same replays on a Ray started for the run on this machine (2 actors): the rows must be the same
  $pbd bench replay --quick --executor ray --jobs 2 --out "$out/replay-ray"
  .venv/bin/python - "$out/replay" "$out/replay-ray" <<'PY'
import csv, sys
def rows(folder):
    with open(f"{folder}/trials.csv", newline="") as f:
        return sorted(({k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)),
                      key=lambda r: (r["program"], r["level"], r["trial"], r["strategy"]))
local, ray = rows(sys.argv[1]), rows(sys.argv[2])
if local != ray:
    sys.exit(f"pbd bench replay --quick: {len(ray)} rows on ray differ from the {len(local)} local ones")
print(f"replay --quick: the {len(ray)} rows on ray equal the local ones")
PY
else
  echo "skipping pbd bench replay --quick --executor ray: Ray is not installed (pip install -e '.[ray]')"
fi
$pbd bench reliability --quick --out "$out/reliability"
$pbd bench clear --quick --out "$out/clear"
$pbd format --check programs/*.yaml
echo "benchmark smoke runs passed (outputs in $out)"
