# Sourced by the bench scripts that drive one release server on 127.0.0.1 (lanes.sh, memory.sh,
# refusals.sh): `serve PORT [FLAGS…]` builds the release binary once, starts it with FLAGS, sets
# SERVER to its pid and returns when its /readyz answers; `stop_server` stops it (also on exit).

SERVER=
BIN="${CARGO_TARGET_DIR:-target}/release/splinetrack"
BUILT=

stop_server() {
  if [ -n "$SERVER" ]; then
    kill "$SERVER" 2>/dev/null || true
    wait "$SERVER" 2>/dev/null || true
    SERVER=
  fi
}
trap stop_server EXIT

serve() {
  local port=$1
  shift
  if [ -z "$BUILT" ]; then
    cargo build --release --locked --quiet --bin splinetrack
    BUILT=1
  fi
  RUST_LOG=warn "$BIN" serve --addr "127.0.0.1:$port" "$@" >/dev/null 2>&1 &
  SERVER=$!
  for _ in $(seq 1 300); do
    curl -sf "http://127.0.0.1:$port/readyz" >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  echo "the server on port $port did not become ready" >&2
  return 1
}
