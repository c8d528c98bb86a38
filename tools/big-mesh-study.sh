#!/usr/bin/env bash
# Any mesh the machine can hold (issue 32): one `render --json` of cube:N (default
# cube:180, 35M tets, the size of the Agulhas ocean mesh) for every model on the
# modern path (sorted volume included) and on the compute path, and emission on the
# legacy path with i16 and with f32 records, at 64² (the per-cell work, not the
# pixels). Each row: wall time, the stages, the chunks and buffers the data took,
# the device bytes, the mesh's host bytes and the peak resident memory.
# tools/big_mesh_summary.py makes the table.
#
#   tools/big-mesh-study.sh [OUTDIR]     (raw JSON in OUTDIR; Markdown on stdout)
#   CELLPROJ_BIN as for tools/reproduce.sh; CUBE=N the mesh (default 180);
#   ONLY="modern-iso modern-volume" only these runs (the table keeps OUTDIR's others)
# About 20 minutes on 2 cores with lavapipe, 24 GiB.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath -m "${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/cellproj}")
out=$(realpath -m "${1:-$(mktemp -d)}")
n=${CUBE:-180}
mkdir -p "$out"
# name | path | model | flags
runs=(
  "modern-emission|modern|emission|"
  "modern-absorption|modern|absorption|"
  "modern-thickness|modern|thickness|"
  "modern-mip|modern|mip|"
  "modern-iso|modern|iso|--iso 3"
  "modern-volume|modern|volume|"
  "compute-emission|compute|emission|"
  "compute-absorption|compute|absorption|"
  "compute-thickness|compute|thickness|"
  "compute-mip|compute|mip|"
  "compute-iso|compute|iso|--iso 3"
  "legacy-i16-emission|legacy|emission|--vertex-format i16"
  "legacy-f32-emission|legacy|emission|--vertex-format f32"
)
for r in "${runs[@]}"; do
  IFS='|' read -r name path model flags <<<"$r"
  [[ -z ${ONLY:-} || " $ONLY " == *" $name "* ]] || continue
  read -ra f <<<"$flags"
  echo "big-mesh: cube:$n $name" >&2
  t0=$(date +%s.%N)
  rc=0
  "$bin" render --synthetic "cube:$n" --scalar lin --path "$path" --model "$model" "${f[@]}" \
    --size 64x64 --view 30,25 --json >"$out/$name.json" 2>"$out/$name.err" || rc=$?
  t1=$(date +%s.%N)
  python3 -c "import json,sys; print(json.dumps({'name': sys.argv[1], 'rc': int(sys.argv[2]), 'wall_s': float(sys.argv[4]) - float(sys.argv[3])}))" \
    "$name" "$rc" "$t0" "$t1" >"$out/$name.run.json"
done
python3 "$root/tools/big_mesh_summary.py" "$out" "$n"
