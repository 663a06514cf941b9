#!/usr/bin/env bash
# The viewer's end-to-end tests in a real headless Chromium: installs Debian's chromium and the
# pinned playwright-core (package-lock.json) when they are missing, builds the service, and runs
# tests/viewer/viewer.test.mjs against it (the tests start the binary on a free port themselves).
# Screenshots land in tests/viewer/output/. Bounded: every wait in the tests has a timeout, and
# the tests themselves are limited to five minutes (the installs and the build before them are not).
set -euo pipefail
cd "$(dirname "$0")"

if ! command -v chromium >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends chromium
fi
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends nodejs npm
fi

npm ci --no-audit --no-fund --loglevel=error
cargo build --locked -q --bin splinetrack
# The binary is where cargo put it: under CARGO_TARGET_DIR when that is set, else the workspace's target/.
target_dir="${CARGO_TARGET_DIR:-$(cd ../.. && pwd)/target}"
export SPLINETRACK_BIN="${SPLINETRACK_BIN:-$target_dir/debug/splinetrack}"
export CHROMIUM="${CHROMIUM:-$(command -v chromium)}"
timeout 300 node --test --test-timeout=120000 viewer.test.mjs
