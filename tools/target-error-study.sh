#!/usr/bin/env bash
# The speed–accuracy dial against brute force: on each scene, `sweep` times every
# configuration of the model's grid and measures it against the exact image; then
# `render --path auto --target-error E --verify` chooses, for E = 1e-2, 1e-3, 1e-4,
# and measures its choice. tools/target_error_summary.py sets the two side by side:
# the measured error against E, and the chosen configuration's frame (in the sweep's
# run) against the cheapest of the sweep's rows that meet E.
#
#   tools/target-error-study.sh [OUTDIR]     (raw JSON in OUTDIR; Markdown on stdout)
#   CELLPROJ_BIN, DATA as for tools/reproduce.sh
# Scenes: the suite's (Tables 1-3: Bluntfin emission at 256², a sphere's thickness,
# the orbital in emission), and the non-convex heat sink with a steep TF (an opaque
# band 1/75 of its range wide) in emission and sorted volume, and its isosurfaces
# (192²). About 15 minutes on 2 cores.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath -m "${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/cellproj}")
data=$(realpath -m "${DATA:-$root/../shared/data}")
out=$(realpath -m "${1:-$(mktemp -d)}")
mkdir -p "$out"
steep="0.25,0.2,0.4,1,0.02;0.5875,1,0.8,0.2,0.02;0.5925,1,0.5,0.1,1;0.6025,1,0.5,0.1,1;0.6075,0.9,0.1,0.1,0.02;1,0.2,0.4,1,0.02"
# name | size | model | scene flags (as sweep and render both take them)
scenes=(
  "bluntfin-emission|256x256|emission|--mesh bluntfinxyz.bin --solution bluntfinq.bin --scalar density"
  "sphere-thickness|192x192|thickness|--synthetic sphere"
  "orbital-emission|192x192|emission|--synthetic orbital"
  "heatsink-steep-emission|192x192|emission|--synthetic heatsink:16 --density 8 --tf $steep"
  "heatsink-steep-volume|192x192|volume|--synthetic heatsink:16 --density 8 --tf $steep"
  "heatsink-iso|192x192|iso|--synthetic heatsink:16 --iso 0.45:0.9,0.6,0.3 --iso 0.7:0.3,0.6,0.9"
)
cd "$data"
for s in "${scenes[@]}"; do
  IFS='|' read -r name size model flags <<<"$s"
  read -ra f <<<"$flags"
  echo "target-error: $name: sweep" >&2
  "$bin" sweep "${f[@]}" --model "$model" --size "$size" --view 30,25 --frames 3 --warmup 1 \
    --json >"$out/sweep_$name.json"
  for e in 1e-2 1e-3 1e-4; do
    echo "target-error: $name: --target-error $e" >&2
    rc=0
    "$bin" render "${f[@]}" --model "$model" --size "$size" --view 30,25 --path auto \
      --target-error "$e" --verify --json >"$out/target_${name}_$e.json" 2>"$out/target_${name}_$e.txt" || rc=$?
    # An unreachable target exits 2 and says so: kept as the row's outcome.
    [[ $rc == 0 || $rc == 2 ]] || { cat "$out/target_${name}_$e.txt" >&2; exit 1; }
  done
done
python3 "$root/tools/target_error_summary.py" "$out" "${scenes[@]%%|*}"
