#!/usr/bin/env bash
# Linear cost (issue 32): the per-cell cost of each one-time stage from cube:16 to
# cube:N (default 180), from `render --json` of sorted volume on the modern path at
# 64² (the stages the largest mesh pays most for): reading (building the mesh, its
# adjacency and its checks: `load`), the visibility sort's face planes and convexity
# test, the modern layout, the upload, and one MPVO sort. Prints, per stage, µs a
# cell at each size and the largest over the smallest per-cell cost.
#
#   tools/stage-scaling.sh [OUTDIR]     (raw JSON in OUTDIR; Markdown on stdout)
#   CELLPROJ_BIN as for tools/reproduce.sh; SIZES="16 44 88 180" the cubes
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath -m "${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/cellproj}")
out=$(realpath -m "${1:-$(mktemp -d)}")
sizes=${SIZES:-16 44 88 180}
mkdir -p "$out"
for n in $sizes; do
  echo "stage-scaling: cube:$n" >&2
  "$bin" render --synthetic "cube:$n" --scalar lin --path modern --model volume --sort mpvo \
    --size 64x64 --view 30,25 --json >"$out/cube_$n.json"
done
python3 - "$out" $sizes <<'PY'
import json, sys
out, sizes = sys.argv[1], sys.argv[2:]
rows = {n: json.load(open(f"{out}/cube_{n}.json")) for n in sizes}
first = rows[sizes[0]]
h = first["host"]
print(f"sorted volume, modern, 64², lavapipe; host: {h['cpu']} ({h.get('cpu_id', '')}), {h['cores']} cores")
print()
stages = [("load", "cpu_ms", "reading: the mesh, its adjacency, its checks"),
          ("faces", "cpu_ms", "the sort's face planes and convexity test"),
          ("layout", "cpu_ms", "the modern layout"),
          ("upload", "gpu_ms", "the upload"),
          ("sort", "cpu_ms", "one MPVO sort")]
print("| stage | " + " | ".join(f"cube:{n} ({rows[n]['tets']:,})" for n in sizes) + " | largest / smallest per cell |")
print("|---|" + "---|" * (len(sizes) + 1))
for key, where, label in stages:
    per = []
    for n in sizes:
        ms = rows[n].get(where, {}).get(key)
        per.append(None if ms is None else ms * 1e3 / rows[n]["tets"])
    cells = [("—" if p is None else f"{p:.3f}") for p in per]
    known = [p for p in per if p]
    ratio = f"{max(known) / min(known):.2f}" if len(known) > 1 else "—"
    print(f"| {label} (µs a cell) | " + " | ".join(cells) + f" | {ratio} |")
PY
