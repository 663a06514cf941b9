#!/usr/bin/env bash
# Where a cold POST's instructions go, phase by phase: runs target/release/phases (benches/phases.rs)
# under callgrind (apt-get install valgrind) and prints each phase's instructions per POST and per
# cell. Instruction counts do not depend on the machine's load, unlike times.
#
#   bash benches/phases.sh [scenario.json] [posts] [reuse|rebuild]
#
# Phases: parse (JSON to document), validate (cells and their vertices, segments, the id),
# synthesis (split into assembly of the program, Clarabel's set-up, its iterations, the
# independent check, and the rest: the gain, the cell's frame, the program's translation to
# Clarabel's form), report (the answer's JSON).
set -euo pipefail
cd "$(dirname "$0")/.."
SCENARIO="${1:-examples/figure-eight.json}"
POSTS="${2:-200}"
PATH_KIND="${3:-reuse}"
command -v valgrind >/dev/null || { echo "valgrind is missing: apt-get install valgrind" >&2; exit 1; }
cargo build --release --quiet -p splinetrack-benches --bin phases
TARGET_DIR="${CARGO_TARGET_DIR:-target}"
OUT="$(mktemp)"
trap 'rm -f "$OUT"' EXIT
line=$(OPENBLAS_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file="$OUT" \
  "$TARGET_DIR/release/phases" "$SCENARIO" "$POSTS" "$PATH_KIND" 2>/dev/null)
cells=$(echo "$line" | awk '{print $4}')
callgrind_annotate --inclusive=yes --threshold=100 "$OUT" 2>/dev/null | awk -v posts="$POSTS" -v cells="$cells" '
  function take(key, pat) { if (index($0, pat) && !(key in seen)) { gsub(",", "", $1); v[key] = $1; seen[key] = 1 } }
  {
    take("total", "phases::main");
    take("parse", "phases::phase_parse");
    take("validate", "phases::phase_validate");
    take("synthesis", "phases::phase_synthesize");
    take("report", "phases::phase_report");
    take("hull", "HullSystem::new");
    take("setup", "DefaultSettings<T>>>::new");
    take("iterations", "IPSolver<T,D,V,R,K,C,I,SO,SE>>::solve");
    take("check", "check::check_gain");
  }
  END {
    printf "%d POSTs of %d cells (%s path); instructions (callgrind Ir)\n", posts, cells, "'"$PATH_KIND"'"
    printf "%-44s %14s %12s %7s\n", "phase", "per POST", "per cell", "share"
    n = split("parse validate synthesis hull setup iterations check report", k, " ")
    for (i = 1; i <= n; i++) {
      if (!(k[i] in v)) continue
      name = k[i]
      if (name == "hull") name = "  program data (walls, hulls)"
      else if (name == "setup") name = "  Clarabel set-up"
      else if (name == "iterations") name = "  Clarabel iterations"
      else if (name == "check") name = "  independent check"
      printf "%-44s %14.0f %12.0f %6.1f%%\n", name, v[k[i]] / posts, v[k[i]] / (posts * cells), 100 * v[k[i]] / v["total"]
      if (k[i] == "check") {
        rest = v["synthesis"] - v["hull"] - v["setup"] - v["iterations"] - v["check"]
        printf "%-44s %14.0f %12.0f %6.1f%%\n", "  the rest (assembly, gain, cell frame)", rest / posts, rest / (posts * cells), 100 * rest / v["total"]
      }
    }
    printf "%-44s %14.0f %12.0f\n", "whole POST", v["total"] / posts, v["total"] / (posts * cells)
  }'
