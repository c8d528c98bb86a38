#!/usr/bin/env bash
# Where each path's frame goes on this machine (docs/results.md, "Where the frame
# goes"): Bluntfin, emission, every path and the four bound probes, at 16² (next to
# no rasterization) and 512², `bench --breakdown --repeat 3` (interleaved). Writes
# breakdown_$DEVICE_NAME.md (lavapipe by default) (the table, its machine line first) and .json (every row,
# with `host`) into OUTDIR. About 6 minutes on 2 cores with lavapipe.
#
#   tools/breakdown.sh [OUTDIR]        (run from the repository root; default docs/results)
#   CELLPROJ_BIN   the binary (default: $CARGO_TARGET_DIR or target, release/cellproj)
#   DATA           the folder holding bluntfinxyz.bin and bluntfinq.bin (../shared/data)
#   FRAMES, REPEAT frames per repetition (5) and repetitions (3)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-target}/release/cellproj}
bin=$(realpath "$bin")
out=$(realpath -m "${1:-docs/results}")
data=${DATA:-../shared/data}
mkdir -p "$out"
for f in bluntfinxyz.bin bluntfinq.bin; do
  [[ -f $data/$f ]] || { echo "breakdown: $data/$f not found (set DATA)" >&2; exit 2; }
done
# The file names' device (the machine line inside names device, driver and processor).
name=breakdown_${DEVICE_NAME:-lavapipe}
cd "$data"
timeout 900 "$bin" bench --mesh bluntfinxyz.bin --solution bluntfinq.bin --scalar density \
  --models emission \
  --paths legacy-i16,modern,compute,probe-legacy-3d,probe-hull-constant,probe-hull-table,probe-compute-no-table \
  --sizes 16x16,512x512 --frames "${FRAMES:-5}" --warmup 1 --repeat "${REPEAT:-3}" --breakdown \
  --out "$out/$name.md" --json > "$out/$name.json"
echo "breakdown: wrote $out/$name.md and $out/$name.json" >&2
