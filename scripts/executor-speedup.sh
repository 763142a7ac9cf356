#!/usr/bin/env bash
# pbd bench grasp --quick on Ray with 1 and 2 workers and locally with 2 and 1, one after the other, each
# in a fresh folder; prints the wall time of each run and of its phases (from summary.json: the executor's
# start, i.e. starting or joining Ray, then the demonstrations with training, then the trials), the
# speed-up of 2 Ray workers over 1, and Ray's overhead against local processes at the same worker count:
# over the whole command, and per trial (the phases, without the executor's start).
# Needs both cores free for the 1.7x figure (docs/benchmarks.md); prints the load average beside each run.
#   bash scripts/executor-speedup.sh [OUT] [cluster]
# OUT: the output folder (default: a temporary one). "cluster": start a 2-CPU Ray head first (ray start
# --head, on 127.0.0.1) and run with --ray-address 127.0.0.1:6379, as on a cluster that is already up; stopped at the end.
# SPEEDUP_ARGS: the workload (default "--quick"), e.g. SPEEDUP_ARGS="--objects quick --poses 8" for a longer one.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-$(mktemp -d)}
mode=${2:-}
mkdir -p "$out"
rm -f "$out/walls.txt"
py=${PYTHON:-.venv/bin/python}
address=()
if [ "$mode" = cluster ]; then
  export RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0  # Ray on 127.0.0.1 only, the driver too
  .venv/bin/ray start --head --num-cpus 2 --node-ip-address 127.0.0.1 \
    --include-dashboard false --disable-usage-stats > "$out/ray-start.log" 2>&1
  trap '.venv/bin/ray stop --force > /dev/null 2>&1' EXIT
  address=(--ray-address 127.0.0.1:6379)
fi
for spec in "ray 1" "ray 2" "local 2" "local 1"; do
  set -- $spec
  dir="$out/$1-j$2"
  rm -rf "$dir"
  extra=()
  [ "$1" = ray ] && extra=("${address[@]}")
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  start=$(date +%s.%N)
  # shellcheck disable=SC2086  # SPEEDUP_ARGS is a list of options
  "$py" -m pbd.cli bench grasp ${SPEEDUP_ARGS:---quick} --executor "$1" "${extra[@]}" --jobs "$2" --out "$dir" > "$dir.log" 2>&1
  end=$(date +%s.%N)
  echo "$1 $2 $(echo "$end - $start" | bc) $load" >> "$out/walls.txt"
done
"$py" - "$out" <<'PY'
import json, sys
from pathlib import Path
out = Path(sys.argv[1])
runs = {}
for line in (out / "walls.txt").read_text().splitlines():
    kind, jobs, wall, *load = line.split()
    phases = json.loads((out / f"{kind}-j{jobs}" / "summary.json").read_text())["meta"]["timings_s"]
    runs[(kind, int(jobs))] = (float(wall), phases, " / ".join(load))
for (kind, jobs), (wall, phases, load) in runs.items():
    print(f"{kind:5} --jobs {jobs}: {wall:6.1f} s wall (executor start {phases.get('executor_start', 0):.1f} s, "
          f"demonstrations and training {phases['training']:.1f} s, trials {phases['trials']:.1f} s), "
          f"load average at the start {load}")
def work(key):
    phases = runs[key][1]
    return phases["training"] + phases["trials"]
r1, r2, l2 = runs[("ray", 1)][0], runs[("ray", 2)][0], runs[("local", 2)][0]
print(f"speed-up, 2 Ray workers over 1: {r1 / r2:.2f}x of the command's wall time (target: at least 1.7x); "
      f"{work(('ray', 1)) / work(('ray', 2)):.2f}x of its phases")
print(f"Ray's overhead against local at 2 workers: {100 * (r2 - l2) / l2:+.1f} % of the command's wall time; "
      f"per trial (the phases, without Ray's start): {100 * (work(('ray', 2)) - work(('local', 2))) / work(('local', 2)):+.1f} % "
      f"(target: under 5 %)")
PY
