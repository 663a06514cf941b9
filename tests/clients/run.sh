#!/usr/bin/env bash
# Clients generated from the served OpenAPI document, driving a real server (docs/clients.md).
#
# Starts `splinetrack serve` on a free port of 127.0.0.1 and takes its /openapi.json, then:
# - Python: generates a client with openapi-python-client (pinned, in a virtual environment under
#   target/), type-checks python/drive.py against it with `mypy --strict`, and runs it: decompose
#   and plan on a ROS occupancy grid, a fleet, a stored scenario's controller and C header, its
#   trajectory as JSON and CSV, pictures as SVG, a refused fleet;
# - TypeScript: generates the types with openapi-typescript (pinned in package-lock.json),
#   type-checks typescript/drive.ts against them with `tsc --strict`, and runs it with node.
# Either generator printing anything but its progress lines (a warning, a schema it drops or
# skips, an unsupported media type) fails the run.
set -euo pipefail
cd "$(dirname "$0")"
ROOT=$(cd ../.. && pwd)

OPC_VERSION=0.29.1
MYPY_VERSION=1.19.1
VENV=${VENV:-$ROOT/target/clients-venv}
OUT=$ROOT/target/clients

if ! python3 -c 'import ensurepip, venv' 2>/dev/null || ! command -v npm >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends python3-venv nodejs npm
fi
if [ "$("$VENV/bin/openapi-python-client" --version 2>/dev/null)" != "openapi-python-client version: $OPC_VERSION" ] \
  || [ "$("$VENV/bin/mypy" --version 2>/dev/null | cut -d' ' -f2)" != "$MYPY_VERSION" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet --disable-pip-version-check \
    "openapi-python-client==$OPC_VERSION" "mypy==$MYPY_VERSION"
fi
npm ci --no-audit --no-fund --loglevel=error

if [ -z "${SPLINETRACK:-}" ]; then
  (cd "$ROOT" && cargo build --locked --quiet --bin splinetrack)
  SPLINETRACK=$ROOT/target/debug/splinetrack
fi
case "$SPLINETRACK" in /*) ;; *) SPLINETRACK="$ROOT/$SPLINETRACK" ;; esac

rm -rf "$OUT"
mkdir -p "$OUT"
PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
BASE="http://127.0.0.1:$PORT"
RUST_LOG=${RUST_LOG:-warn} "$SPLINETRACK" serve --addr "127.0.0.1:$PORT" >"$OUT/server.log" 2>&1 &
SERVER=$!
trap 'kill "$SERVER" 2>/dev/null || true; wait "$SERVER" 2>/dev/null || true' EXIT
python3 - "$BASE" "$OUT/openapi.json" <<'PY'
import sys, time, urllib.request
for _ in range(300):
    try:
        with urllib.request.urlopen(sys.argv[1] + "/openapi.json", timeout=2) as r:
            open(sys.argv[2], "wb").write(r.read())
        sys.exit(0)
    except Exception:
        time.sleep(0.1)
sys.exit("the server did not answer /openapi.json")
PY

# The generator's output, less its progress lines: must be empty.
only_progress() {
  local name=$1 log=$2 progress=$3
  if grep -Ev "$progress" "$log" | grep -q '[^[:space:]]'; then
    echo "$name did not generate cleanly:" >&2
    cat "$log" >&2
    exit 1
  fi
}

"$VENV/bin/openapi-python-client" generate --path "$OUT/openapi.json" \
  --config python/openapi-python-client.yaml --output-path "$OUT/python" >"$OUT/python.log" 2>&1
only_progress openapi-python-client "$OUT/python.log" '^Generating '
MYPYPATH="$OUT/python" timeout 300 "$VENV/bin/mypy" --strict --cache-dir "$OUT/mypy-cache" python/drive.py
PYTHONPATH="$OUT/python" timeout 300 "$VENV/bin/python" python/drive.py "$BASE"

rm -rf typescript/out
node_modules/.bin/openapi-typescript "$OUT/openapi.json" -o typescript/schema.d.ts >"$OUT/typescript.log" 2>&1
only_progress openapi-typescript "$OUT/typescript.log" 'openapi-typescript [0-9.]+$|→ typescript/schema\.d\.ts'
timeout 300 node_modules/.bin/tsc -p typescript/tsconfig.json
timeout 120 node typescript/out/drive.js "$BASE" "$ROOT/examples/worked-example-1.json"
echo "clients: the Python and TypeScript clients generated cleanly and drove the server"
