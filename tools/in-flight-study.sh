#!/usr/bin/env bash
# Frames in flight, measured: each path's wall time per frame one frame at a time
# (`bench --frames-in-flight 1`) against two in flight (the default), on Bluntfin at
# 16² and 512², in runs that alternate the two R times (a run is one configuration's
# frames back to back: frames in flight do not cross configurations); then the viewer's
# presented frames per second against bench's frame rate for the same scene, path and
# size (the viewer under Xvfb, `view --frames`, its title's fps).
#
#   tools/in-flight-study.sh [R] [OUTDIR]     (R default 3; raw JSON and titles in OUTDIR)
#   CELLPROJ_BIN, DATA as for tools/reproduce.sh
# Prints the Markdown tables on stdout.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath -m "${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/cellproj}")
data=$(realpath -m "${DATA:-$root/../shared/data}")
reps=${1:-3}
out=$(realpath -m "${2:-$(mktemp -d)}")
mkdir -p "$out"
bluntfin=(--mesh bluntfinxyz.bin --solution bluntfinq.bin --scalar density)
cd "$data"
for r in $(seq 1 "$reps"); do
  for size in 16x16 512x512; do
    for depth in 1 2; do
      for m in "emission legacy-i16,modern,compute" "volume legacy-i16,modern"; do
        set -- $m
        echo "in-flight: rep $r, $size, $1, $depth in flight" >&2
        "$bin" bench "${bluntfin[@]}" --models "$1" --paths "$2" --sizes "$size" --frames 8 \
          --warmup 2 --no-ceiling --frames-in-flight "$depth" --json \
          >"$out/bench_${1}_${size}_${depth}_$r.json"
      done
    done
  done
done
# The viewer beside bench: modern and compute emission, legacy-i16 volume, 512².
for r in $(seq 1 "$reps"); do
  for pm in "modern emission" "compute emission" "legacy volume"; do
    set -- $pm
    vpath=$1
    extra=()
    if [[ $1 == legacy ]]; then vpath=legacy-i16; extra=(--vertex-format i16); fi
    echo "in-flight: rep $r, view $1 $2" >&2
    xvfb-run -a -s "-screen 0 1024x768x24" "$bin" view "${bluntfin[@]}" --path "$1" --model "$2" \
      "${extra[@]}" --size 512x512 --frames 24 2>&1 | grep '^title:' >"$out/view_${1}_${2}_$r.txt"
    "$bin" bench "${bluntfin[@]}" --models "$2" --paths "$vpath" --sizes 512x512 --frames 8 \
      --warmup 2 --no-ceiling --json >"$out/bench_view_${1}_${2}_$r.json"
  done
done
python3 "$root/tools/in_flight_summary.py" "$out" "$reps"
