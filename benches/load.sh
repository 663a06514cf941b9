#!/usr/bin/env bash
# Load test of the HTTP service (documented, not run in CI). Needs `wrk` (Debian: apt-get install wrk).
#
#   bash benches/load.sh [scenario.json]      # default: examples/figure-eight.json
#
# Starts `splinetrack serve` (release build) on 127.0.0.1 only, and measures, each for $DURATION:
#   1. cached POST /v1/scenarios of the scenario: requests/s (target ≥ 10 000 on 2 cores);
#   2. cold solves: every request a new scenario (durations scaled by 1 + n·1e-9), one connection:
#      latency median (target ≤ 10 ms);
#   3. overload: 1 worker, a queue of $QUEUE jobs (two cold requests of the 10-cell scenario),
#      cache off, 64 connections: the 503s must be fast
#      (their latency quantiles, from the server's own per-status histograms) while the 200s
#      stay bounded by the queue, not growing with the offered load.
# Every request loop is bounded by wrk's duration; the servers are stopped on exit.
set -euo pipefail
cd "$(dirname "$0")/.."

SCENARIO="${1:-examples/figure-eight.json}"
[[ -f "$SCENARIO" ]] || SCENARIO=examples/worked-example-1.json
DURATION="${DURATION:-10s}"
PORT="${PORT:-18181}"
CONNECTIONS="${CONNECTIONS:-32}"
THREADS="${THREADS:-1}"
QUEUE="${QUEUE:-20}"
BASE="http://127.0.0.1:$PORT"
TARGET_DIR="${CARGO_TARGET_DIR:-target}"
BIN="$TARGET_DIR/release/splinetrack"

command -v wrk >/dev/null || { echo "wrk is missing: apt-get install wrk" >&2; exit 1; }
cargo build --release --quiet --bin splinetrack

WORK="$(mktemp -d)"
# a private copy: a rebuild in a shared target directory must not swap the binary mid-run
cp "$BIN" "$WORK/splinetrack"
BIN="$WORK/splinetrack"
SERVER_PID=""
stop_server() {
  if [[ -n "$SERVER_PID" ]]; then
    kill -TERM "$SERVER_PID" 2>/dev/null || true
    wait "$SERVER_PID" 2>/dev/null || true
    SERVER_PID=""
  fi
}
trap 'stop_server; rm -rf "$WORK"' EXIT

cat > "$WORK/post.lua" <<EOF
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
local f = assert(io.open("$SCENARIO", "r"))
wrk.body = f:read("*a")
f:close()
EOF


# start_server ARGS...: serve on $PORT with OpenBLAS single-threaded and warnings-only logs
# (an access-log line per request to a terminal would measure the terminal).
start_server() {
  OPENBLAS_NUM_THREADS=1 RUST_LOG="${RUST_LOG:-warn}" "$BIN" serve --addr "127.0.0.1:$PORT" "$@" \
    > "$WORK/server.log" 2>&1 &
  SERVER_PID=$!
  for _ in $(seq 1 100); do
    curl -sf "$BASE/readyz" >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  echo "the server did not start:" >&2; cat "$WORK/server.log" >&2; exit 1
}

# quantiles ROUTE STATUS: p50/p90/p99 upper bucket bounds of the server's latency histogram
quantiles() {
  curl -s "$BASE/metrics" | awk -v want="route=\"$1\",status=\"$2\"" '
    index($0, "splinetrack_http_request_duration_seconds_bucket{") == 1 && index($0, want) {
      match($0, /le="[^"]+"/); le = substr($0, RSTART + 4, RLENGTH - 5)
      n++; bound[n] = le; cum[n] = $NF }
    END {
      if (n == 0) { print "  (none)"; exit }
      total = cum[n]; split("0.5 0.9 0.99", qs, " ")
      line = sprintf("  status %s: %d requests;", substr(want, index(want, "status=") + 8, 3), total)
      for (i = 1; i <= 3; i++) {
        for (k = 1; k <= n; k++) if (cum[k] >= qs[i] * total) break
        line = line sprintf(" p%g <= %s s", qs[i] * 100, bound[k])
      }
      print line
    }'
}

echo "== scenario: $SCENARIO ($(wc -c < "$SCENARIO") bytes), $(nproc) cores, load average: $(cut -d' ' -f1-3 /proc/loadavg)"

echo "== 1. cached POST /v1/scenarios ($CONNECTIONS connections, $THREADS wrk thread(s), $DURATION)"
start_server
curl -sf -X POST "$BASE/v1/scenarios" -H 'content-type: application/json' \
  --data-binary "@$SCENARIO" -o /dev/null -w "  first (cold) solve over HTTP: %{time_total} s\n"
wrk -t"$THREADS" -c"$CONNECTIONS" -d"$DURATION" --latency -s "$WORK/post.lua" "$BASE/v1/scenarios"
stop_server

echo "== 2. cold solves: a new scenario every request, 1 connection, $DURATION"
start_server
SCENARIO="$SCENARIO" wrk -t1 -c1 -d"$DURATION" --latency -s benches/unique.lua "$BASE/v1/scenarios"
curl -s "$BASE/metrics" | awk '/^splinetrack_cell_solve_duration_seconds_(sum|count)/ { v[$1] = $2 }
  END { if (v["splinetrack_cell_solve_duration_seconds_count"] > 0)
    printf "  cells solved: %d, mean cell solve: %.3f ms\n", v["splinetrack_cell_solve_duration_seconds_count"],
      1e3 * v["splinetrack_cell_solve_duration_seconds_sum"] / v["splinetrack_cell_solve_duration_seconds_count"] }'
stop_server

echo "== 3. overload: 1 worker, queue of $QUEUE jobs, cache off, 64 connections, $DURATION"
start_server --cache-entries 0 --workers 1 --queue "$QUEUE"
SCENARIO="$SCENARIO" wrk -t1 -c64 -d"$DURATION" --latency -s benches/unique.lua "$BASE/v1/scenarios"
echo "  the server's latency histograms, by status:"
quantiles /v1/scenarios 200
quantiles /v1/scenarios 503
curl -s "$BASE/metrics" | grep -E '^splinetrack_requests_shed_total' | sed 's/^/  /'
stop_server
