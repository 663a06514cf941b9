#!/usr/bin/env bash
# Replicas on one Redis (documented, not run in CI). Needs redis-server (Debian: apt-get install
# redis-server), curl and python3.
#
#   bash benches/replicas.sh            # N=200 scenarios by default
#
# Starts a redis-server with no persistence and two `splinetrack serve` (release build) on it, A
# and B, plus C with no store, all on 127.0.0.1 only, and measures:
#   1. cross-replica GET: N scenarios (examples/two-cells.json, durations scaled by 1 + n·1e-9)
#      POSTed on A, then each GET once on B, which does not hold it (one read of the store, the
#      document validated, its cells checked by the certificate's test): latency median and p90
#      (target: median ≤ 5 ms), against the same GETs on A (its own memory) in the same run;
#   2. cold POST median with the store (on A) and without one (C), in the same run;
#   3. Redis stopped: N/4 new POSTs on A (every one 200, the slowest ≤ 2 s) and an id B does not
#      hold (404);
#   4. Redis restarted (empty): the time until a scenario POSTed on A resolves on B (≤ 5 s).
# Every loop is bounded; the servers and Redis are stopped on exit.
set -euo pipefail
cd "$(dirname "$0")/.."

N="${N:-200}"
PORT="${PORT:-18191}"
PORT_A=$PORT PORT_B=$((PORT + 1)) PORT_C=$((PORT + 2)) REDIS_PORT=$((PORT + 3))
TARGET_DIR="${CARGO_TARGET_DIR:-target}"

for tool in redis-server curl python3; do
  command -v "$tool" >/dev/null || { echo "$tool is missing" >&2; exit 1; }
done
cargo build --release --quiet --bin splinetrack

WORK="$(mktemp -d)"
cp "$TARGET_DIR/release/splinetrack" "$WORK/splinetrack"
PIDS=()
REDIS_PID=""
cleanup() {
  for p in "${PIDS[@]}" $REDIS_PID; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT

start_redis() {
  redis-server --port "$REDIS_PORT" --bind 127.0.0.1 --save "" --appendonly no \
    --dir "$WORK" > "$WORK/redis.log" 2>&1 &
  REDIS_PID=$!
  for _ in $(seq 100); do
    [[ "$(redis-cli -p "$REDIS_PORT" ping 2>/dev/null)" == PONG ]] && return
    sleep 0.05
  done
  echo "redis-server did not start" >&2
  exit 1
}

serve() { # serve PORT ARGS...
  local port=$1
  shift
  RUST_LOG=warn "$WORK/splinetrack" serve --addr "127.0.0.1:$port" "$@" > "$WORK/serve-$port.log" 2>&1 &
  PIDS+=($!)
  for _ in $(seq 200); do
    curl -sf "http://127.0.0.1:$port/readyz" >/dev/null && return
    sleep 0.05
  done
  echo "the server on $port did not get ready" >&2
  exit 1
}

# scenarios FIRST COUNT DIR: COUNT distinct bodies, named FIRST..FIRST+COUNT-1
scenarios() {
  python3 - "$1" "$2" "$3" <<'EOF'
import json, sys
first, count, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
base = json.load(open("examples/two-cells.json"))
for n in range(first, first + count):
    doc = json.loads(json.dumps(base))
    for s in doc["segments"]:
        s["duration"] *= 1 + n * 1e-9
    json.dump(doc, open(f"{out}/{n}.json", "w"))
EOF
}

# stats: the median and the 90th percentile, in ms, of the seconds on stdin
stats() {
  python3 -c '
import statistics, sys
v = sorted(float(x) * 1000 for x in sys.stdin if x.strip())
print(f"median {statistics.median(v):.2f} ms, p90 {v[int(0.9 * (len(v) - 1))]:.2f} ms, max {v[-1]:.2f} ms ({len(v)} requests)")'
}

# post PORT FILE...: one curl, one connection; a line "status seconds id" per file
post() {
  local port=$1
  shift
  local args=()
  for f in "$@"; do
    args+=(-s -X POST -H 'content-type: application/json' --data-binary "@$f"
      -o "$f.out" -w '%{http_code} %{time_total}\n' "http://127.0.0.1:$port/v1/scenarios" --next)
  done
  curl -s "${args[@]:0:${#args[@]}-1}"
}

ids_of() { for f in "$@"; do python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["id"])' "$f.out"; done; }

# get PORT ID...: one curl, one connection; a line "status seconds" per id
get() {
  local port=$1
  shift
  local args=()
  for id in "$@"; do args+=(-o /dev/null "http://127.0.0.1:$port/v1/scenarios/$id"); done
  curl -s -w '%{http_code} %{time_total}\n' "${args[@]}"
}

start_redis
STORE=(--store-url "redis://127.0.0.1:$REDIS_PORT/0")
serve "$PORT_A" "${STORE[@]}"
serve "$PORT_B" "${STORE[@]}"
serve "$PORT_C"

mkdir -p "$WORK/a" "$WORK/c" "$WORK/down"
scenarios 0 "$N" "$WORK/a"
scenarios 0 "$N" "$WORK/c"
mapfile -t FILES < <(ls "$WORK"/a/*.json | sort -V)
mapfile -t CFILES < <(ls "$WORK"/c/*.json | sort -V)

echo "== cold POST on A (with the store) and on C (no store), $N each, one connection"
post "$PORT_A" "${FILES[@]}" > "$WORK/post-a"
post "$PORT_C" "${CFILES[@]}" > "$WORK/post-c"
awk '$1 != 200 {bad++} END {exit bad > 0}' "$WORK/post-a" "$WORK/post-c" || { echo "a POST failed" >&2; exit 1; }
echo "  A, with the store: $(cut -d' ' -f2 "$WORK/post-a" | stats)"
echo "  C, no store:       $(cut -d' ' -f2 "$WORK/post-c" | stats)"
mapfile -t IDS < <(ids_of "${FILES[@]}")
sleep 1 # the writes are in the background

echo "== GET of each id once, one connection"
get "$PORT_B" "${IDS[@]}" > "$WORK/get-b"
get "$PORT_A" "${IDS[@]}" > "$WORK/get-a"
awk '$1 != 200 {bad++} END {exit bad > 0}' "$WORK/get-b" || { echo "a GET on B failed: $(sort "$WORK/get-b" | uniq -c | head)" >&2; exit 1; }
echo "  on B, from the store (target: median <= 5 ms): $(cut -d' ' -f2 "$WORK/get-b" | stats)"
echo "  on A, from its memory (baseline):              $(cut -d' ' -f2 "$WORK/get-a" | stats)"

echo "== Redis stopped"
kill -TERM "$REDIS_PID"
wait "$REDIS_PID" 2>/dev/null || true
REDIS_PID=""
scenarios "$N" "$((N / 4))" "$WORK/down"
mapfile -t DOWN < <(ls "$WORK"/down/*.json | sort -V)
post "$PORT_A" "${DOWN[@]}" > "$WORK/post-down"
echo "  POSTs on A: statuses $(cut -d' ' -f1 "$WORK/post-down" | sort | uniq -c | tr -s ' ' | tr '\n' ' ')(target: all 200)"
echo "  their latency (target: max <= 2 s): $(cut -d' ' -f2 "$WORK/post-down" | stats)"
mapfile -t DOWN_IDS < <(ids_of "${DOWN[0]}")
echo "  GET on B of an id it does not hold: $(get "$PORT_B" "${DOWN_IDS[0]}" | cut -d' ' -f1) (target: 404)"

echo "== Redis restarted, empty"
start_redis
t0=$(date +%s.%N)
resumed=""
for k in $(seq 100); do
  f="$WORK/down/resume-$k.json"
  scenarios "$((2 * N + k))" 1 "$WORK/down" && mv "$WORK/down/$((2 * N + k)).json" "$f"
  post "$PORT_A" "$f" > /dev/null
  id=$(ids_of "$f")
  if [[ "$(get "$PORT_B" "$id" | cut -d' ' -f1)" == 200 ]]; then
    resumed=$(python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.2f}')" "$t0" "$(date +%s.%N)")
    break
  fi
  sleep 0.1
done
echo "  sharing resumed after ${resumed:-never (10 s)} s (target: <= 5 s)"
