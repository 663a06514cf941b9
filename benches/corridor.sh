#!/usr/bin/env bash
# The 100-cell corridor (benches/corridor-100.json) as a whole process: `splinetrack solve` (release
# build, both cores) against the same program in CVXPY with the Clarabel solver
# (benches/corridor_cvxpy.py), each run $RUNS times; prints both medians and their ratio.
#
#   bash benches/corridor.sh [scenario.json]
#   PYTHON=target/cvxpy-venv/bin/python bash benches/corridor.sh
#
# The baseline needs a Python with cvxpy (pip install cvxpy clarabel); without one it is skipped,
# with a message, and only splinetrack's figure is printed.
set -euo pipefail
cd "$(dirname "$0")/.."
SCENARIO="${1:-benches/corridor-100.json}"
RUNS="${RUNS:-15}"
PY_RUNS="${PY_RUNS:-5}"
PYTHON="${PYTHON:-python3}"
TARGET_DIR="${CARGO_TARGET_DIR:-target}"
cargo build --release --quiet --bin splinetrack
BIN="$TARGET_DIR/release/splinetrack"

# median_ms CMD...: the median wall time of $N runs of CMD, in ms (output discarded)
median_ms() {
  local n="$1"; shift
  for _ in $(seq 1 "$n"); do
    local t0 t1
    t0=$(date +%s%N)
    "$@" > /dev/null
    t1=$(date +%s%N)
    echo $(( (t1 - t0) / 1000 ))
  done | sort -n | awk '{ v[NR] = $1 } END { m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2; printf "%.1f", m / 1000 }'
}

echo "== $SCENARIO: $(nproc) cores, load average: $(cut -d' ' -f1-3 /proc/loadavg)"
certified=$("$BIN" solve "$SCENARIO" | grep -Eo '"status": ?"certified"' | wc -l)
echo "  splinetrack: $certified of the cells certified (and the scenario)"
ours=$(median_ms "$RUNS" "$BIN" solve "$SCENARIO")
echo "  splinetrack solve, whole process: median $ours ms of $RUNS runs"

if ! "$PYTHON" -c 'import cvxpy, clarabel' 2>/dev/null; then
  echo "  CVXPY baseline skipped: $PYTHON has no cvxpy and clarabel (pip install cvxpy clarabel, then PYTHON=...)"
  exit 0
fi
"$PYTHON" benches/corridor_cvxpy.py "$SCENARIO" | sed 's/^/  CVXPY + Clarabel, one run: /'
theirs=$(median_ms "$PY_RUNS" "$PYTHON" benches/corridor_cvxpy.py "$SCENARIO")
echo "  CVXPY + Clarabel, whole process: median $theirs ms of $PY_RUNS runs"
awk -v a="$theirs" -v b="$ours" 'BEGIN { printf "  ratio: %.0fx\n", a / b }'
