#!/usr/bin/env bash
# Soak of the HTTP service under hostile traffic (documented, not run in CI). Needs `wrk` and curl.
#
#   DURATION=180 bash benches/soak.sh          # the hostile requests that are refused
#   DURATION=60 HOSTILE=all bash benches/soak.sh  # and those that are admitted and hold a worker
#
# Starts `splinetrack serve` (release build, default limits, a 2 s deadline) on 127.0.0.1 only,
# then for $DURATION seconds:
#   - hostile clients send, in a loop each, requests that used to tie the service up: a plan over
#     2000 identical cells, 1000 unicycles at dt 1e-4 over 100 s, and a rollout whose every step is
#     sampled (all refused at once now); with HOSTILE=all also a 20 000-vertex star map to
#     decompose (refused once its work budget is spent, or at the deadline) and an admissible
#     rollout that runs into its deadline (2·10⁷ agent-steps), each holding a worker for up to the
#     deadline; their statuses are counted;
#   - normal traffic (wrk, 4 connections) posts the figure-eight, each request a new scenario
#     (10 cold cells), and reports its latency quantiles;
#   - the server's resident memory is sampled every 5 s.
# Prints the hostile statuses, the normal requests' latency and the memory samples (min, max).
# Every loop is bounded by $DURATION; the server is stopped on exit.
set -euo pipefail
cd "$(dirname "$0")/.."

DURATION="${DURATION:-180}"
PORT="${PORT:-18182}"
BASE="http://127.0.0.1:$PORT"
TARGET_DIR="${CARGO_TARGET_DIR:-target}"

command -v wrk >/dev/null || { echo "wrk is missing: apt-get install wrk" >&2; exit 1; }
cargo build --release --quiet --bin splinetrack

WORK="$(mktemp -d)"
cp "$TARGET_DIR/release/splinetrack" "$WORK/splinetrack"
SERVER_PID=""
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  if [[ -n "$SERVER_PID" ]]; then kill -TERM "$SERVER_PID" 2>/dev/null || true; wait "$SERVER_PID" 2>/dev/null || true; fi
  rm -rf "$WORK"
}
trap cleanup EXIT

python3 - "$WORK" <<'EOF'
import json, math, sys
w = sys.argv[1]
fig = json.load(open("examples/figure-eight.json"))
cell = {"vertices": [[0, 0], [10, 0], [10, 10], [0, 10]]}
json.dump({"cells": [cell] * 2000, "start": [1, 1], "goal": [9, 9], "speed": 1.0}, open(f"{w}/cells.json", "w"))
json.dump({"scenario": fig, "rollout": {"random_agents": {"count": 1000, "seed": 1},
           "model": {"kind": "unicycle", "lookahead": 0.1}, "dt": 1e-4, "horizon": 100}},
          open(f"{w}/unicycles.json", "w"))
n = 20000
star = [[(100 if k % 2 == 0 else 10) * math.cos(2 * math.pi * k / n),
         (100 if k % 2 == 0 else 10) * math.sin(2 * math.pi * k / n)] for k in range(n)]
json.dump({"map": {"boundary": star, "holes": []}}, open(f"{w}/star.json", "w"))
json.dump({"scenario": fig, "rollout": {"random_agents": {"count": 100, "seed": 1}, "dt": 0.001,
           "horizon": 60, "sample_every": 1}}, open(f"{w}/samples.json", "w"))
json.dump({"scenario": fig, "rollout": {"random_agents": {"count": 1000, "seed": 1},
           "model": {"kind": "unicycle", "lookahead": 0.1}, "dt": 1e-3, "horizon": 19.9,
           "sample_every": 100000}}, open(f"{w}/deadline.json", "w"))
EOF


OPENBLAS_NUM_THREADS=1 RUST_LOG=warn "$WORK/splinetrack" serve --addr "127.0.0.1:$PORT" \
  --deadline-ms 2000 > "$WORK/server.log" 2>&1 &
SERVER_PID=$!
for _ in $(seq 1 100); do curl -sf "$BASE/readyz" >/dev/null 2>&1 && break; sleep 0.1; done

END=$(( $(date +%s) + DURATION ))
hostile() { # NAME PATH FILE
  local name=$1 path=$2 file=$3
  while (( $(date +%s) < END )); do
    code=$(curl -s -o /dev/null -w '%{http_code}' --max-time 30 -H 'Content-Type: application/json' \
      --data-binary "@$file" "$BASE$path" || echo 000)
    echo "$name $code" >> "$WORK/hostile.log"
  done
}
hostile cells-plan /v1/plan "$WORK/cells.json" & PIDS+=($!)
hostile unicycles /v1/rollouts "$WORK/unicycles.json" & PIDS+=($!)
hostile samples /v1/rollouts "$WORK/samples.json" & PIDS+=($!)
if [[ "${HOSTILE:-refused}" == all ]]; then
  hostile star /v1/decompose "$WORK/star.json" & PIDS+=($!)
  hostile deadline /v1/rollouts "$WORK/deadline.json" & PIDS+=($!)
fi
(
  while (( $(date +%s) < END )); do
    awk '/VmRSS/ {print $2}' "/proc/$SERVER_PID/status" >> "$WORK/rss.log"
    sleep 5
  done
) & PIDS+=($!)

SCENARIO=examples/figure-eight.json wrk -t1 -c4 -d"${DURATION}s" --latency -s benches/unique.lua "$BASE/v1/scenarios" | tee "$WORK/wrk.log"
wait "${PIDS[@]}" 2>/dev/null || true

echo "== hostile requests: name status count"
sort "$WORK/hostile.log" | uniq -c | awk '{print $2, $3, $1}'
echo "== server RSS (kB) every 5 s: $(tr '\n' ' ' < "$WORK/rss.log")"
sort -n "$WORK/rss.log" | awk 'NR==1 {min=$1} {max=$1} END {print "== RSS min " min " kB, max " max " kB"}'
