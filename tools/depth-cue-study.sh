#!/usr/bin/env bash
# The depth cue's error per model and path against the exact reference, on the
# Bluntfin data (docs/results.md, "Depth cueing"): one Markdown table on stdout.
#   tools/depth-cue-study.sh [C] [SIZE]      (run from the repository root)
set -euo pipefail
C=${1:-0.1}
SIZE=${2:-256x256}
BIN=${CELLPROJ_BIN:-target/release/cellproj}
BIN=$(realpath "$BIN")
DATA=${DATA:-../shared/data}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
cd "$DATA"
scene=(--mesh bluntfinxyz.bin --solution bluntfinq.bin --scalar density --view 30,25 --size "$SIZE")
echo "| model | path | rel. RMSE with cue $C | without cue | the cue changes the image by |"
echo "|---|---|---|---|---|"
for model in thickness emission absorption mip volume iso; do
  extra=()
  case $model in
    volume) extra=(--density 8) ;;
    iso) extra=(--iso 0.8:0.9,0.6,0.3 --iso 1.2:0.3,0.6,0.9) ;;
  esac
  "$BIN" render "${scene[@]}" --model $model "${extra[@]}" --path reference --depth-cue "$C" --raw "$OUT/ref.npy" >/dev/null 2>&1
  "$BIN" render "${scene[@]}" --model $model "${extra[@]}" --path reference --raw "$OUT/ref0.npy" >/dev/null 2>&1
  ch=r  # absorption: red holds the (cued) transmittance
  effect=$("$BIN" compare "$OUT/ref0.npy" "$OUT/ref.npy" --channel $ch --json | python3 -c 'import json,sys; print("%.2e" % json.load(sys.stdin)["rel_rmse"])')
  for path in legacy modern; do
    "$BIN" render "${scene[@]}" --model $model "${extra[@]}" --path $path --depth-cue "$C" --raw "$OUT/a.npy" >/dev/null 2>&1
    "$BIN" render "${scene[@]}" --model $model "${extra[@]}" --path $path --raw "$OUT/b.npy" >/dev/null 2>&1
    e=$("$BIN" compare "$OUT/a.npy" "$OUT/ref.npy" --channel $ch --json | python3 -c 'import json,sys; print("%.2e" % json.load(sys.stdin)["rel_rmse"])')
    e0=$("$BIN" compare "$OUT/b.npy" "$OUT/ref0.npy" --channel $ch --json | python3 -c 'import json,sys; print("%.2e" % json.load(sys.stdin)["rel_rmse"])')
    echo "| $model | $path | $e | $e0 | $effect |"
  done
done
