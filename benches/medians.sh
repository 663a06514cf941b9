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
# ms as before; below 10 µs (the runtime's step) in ns, which 3 decimals of ms would print as 0
ns = m["point_estimate"] < 1e4
unit, scale, wide, narrow = ("ns", 1.0, "%9.1f", "%.1f") if ns else ("ms", 1e6, "%9.3f", "%.3f")
line = "%-48s median " + wide + " %s  (95%% CI " + narrow + " to " + narrow + ")"
print(line % (sys.argv[2], m["point_estimate"] / scale, unit, ci["lower_bound"] / scale, ci["upper_bound"] / scale))
PY
done
