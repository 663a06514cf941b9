#!/usr/bin/env bash
# Prints the median of every criterion benchmark measured so far (target/criterion/*/new): run
# `cargo bench` first. Needs python3 (for JSON).
set -euo pipefail
dir="${CARGO_TARGET_DIR:-$(dirname "$0")/../target}/criterion"
find "$dir" -path '*/new/estimates.json' | sort | while read -r f; do
  name="${f#"$dir"/}"
  name="${name%/new/estimates.json}"
  python3 - "$f" "$name" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))["median"]
ci = m["confidence_interval"]
print("%-48s median %9.3f ms  (95%% CI %.3f to %.3f)" % (sys.argv[2], m["point_estimate"] / 1e6, ci["lower_bound"] / 1e6, ci["upper_bound"] / 1e6))
PY
done
