#!/usr/bin/env bash
# Property-based tests of the HTTP API against its OpenAPI document: schemathesis generates
# requests from openapi/openapi.json (valid and invalid ones, every operation), sends them to a
# real `splinetrack serve` on 127.0.0.1, and checks every answer: no server error, a declared
# status, content type, headers and body schema, invalid data refused, valid data not refused for
# its shape (tests/schemathesis/schemathesis.toml says which statuses count as what). Exits
# non-zero on any failure, or when fewer than MIN_CASES cases ran.
#
#   bash tests/schemathesis/run.sh             # what CI runs (a few minutes)
#   MAX_TIME=60 bash tests/schemathesis/run.sh # a quicker look
#
# Environment: MAX_TIME (s, default 180), MAX_EXAMPLES (per operation and phase, default 100),
# SEED (default 1: the same cases every run), MIN_CASES (default 2000), WORKERS (default 1:
# with two, Debian bookworm's Python 3.11.2 sometimes fails inside schemathesis with "AST
# constructor recursion depth mismatch", a race of ast.parse across threads that later 3.11
# releases fixed), VENV (default target/schemathesis-venv), SPLINETRACK (a built binary; default:
# `cargo build` and target/debug/splinetrack).
set -euo pipefail
cd "$(dirname "$0")/../.."

SCHEMATHESIS_VERSION=4.32.5
MAX_TIME=${MAX_TIME:-180}
MAX_EXAMPLES=${MAX_EXAMPLES:-100}
SEED=${SEED:-1}
MIN_CASES=${MIN_CASES:-2000}
VENV=${VENV:-target/schemathesis-venv}
case "$VENV" in /*) ;; *) VENV="$PWD/$VENV" ;; esac
OUT=target/schemathesis
CHECKS=not_a_server_error,status_code_conformance,content_type_conformance,response_headers_conformance,response_schema_conformance,negative_data_rejection,positive_data_acceptance

# schemathesis, pinned, in its own virtual environment
if [ ! -x "$VENV/bin/st" ] || [ "$("$VENV/bin/st" --version 2>/dev/null)" != "st, version $SCHEMATHESIS_VERSION" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet --disable-pip-version-check "schemathesis==$SCHEMATHESIS_VERSION"
fi

if [ -z "${SPLINETRACK:-}" ]; then
  cargo build --locked --quiet --bin splinetrack
  SPLINETRACK=target/debug/splinetrack
fi

# the server on a free port of 127.0.0.1, stopped on exit
PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
BASE="http://127.0.0.1:$PORT"
rm -rf "$OUT"
mkdir -p "$OUT"
RUST_LOG=${RUST_LOG:-warn} "$SPLINETRACK" serve --addr "127.0.0.1:$PORT" >"$OUT/server.log" 2>&1 &
SERVER=$!
trap 'kill "$SERVER" 2>/dev/null || true; wait "$SERVER" 2>/dev/null || true' EXIT
python3 - "$BASE" <<'PY'
import sys, time, urllib.request
for _ in range(300):
    try:
        urllib.request.urlopen(sys.argv[1] + "/readyz", timeout=1)
        sys.exit(0)
    except Exception:
        time.sleep(0.1)
sys.exit("the server did not become ready")
PY

# from target/schemathesis, where schemathesis keeps its cache (`.schemathesis/`)
ROOT=$(pwd)
status=0
(cd "$OUT" && "$VENV/bin/st" --config-file "$ROOT/tests/schemathesis/schemathesis.toml" \
  run "$ROOT/openapi/openapi.json" \
  --url "$BASE" \
  --checks "$CHECKS" \
  --max-examples "$MAX_EXAMPLES" \
  --max-time "$MAX_TIME" \
  --seed "$SEED" \
  --workers "${WORKERS:-1}" \
  --request-timeout 60 \
  --report json --report-json-path report.json) \
  || status=$?
if [ "$status" -ne 0 ]; then
  echo "--- the server's log ($OUT/server.log), last lines:"
  tail -n 40 "$OUT/server.log"
fi

# the number of cases and the run time, and at least MIN_CASES of them
python3 - "$OUT/report.json" "$MIN_CASES" "$status" <<'PY'
import json, os, sys
if not os.path.exists(sys.argv[1]):
    sys.exit(f"schemathesis wrote no report (it exited with {sys.argv[3]})")
report, min_cases, status = json.load(open(sys.argv[1])), int(sys.argv[2]), int(sys.argv[3])
cases = report["test_cases"]["generated"]
print(f"schemathesis: {cases} cases over {report['operations']['tested']} operations in "
      f"{report['running_time']:.0f} s, {report['test_cases']['unique_failures']} failures "
      f"(seed {report['seed']})")
if cases < min_cases:
    sys.exit(f"only {cases} cases ran, fewer than {min_cases}")
sys.exit(status)
PY
