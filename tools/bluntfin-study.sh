#!/usr/bin/env bash
# The Bluntfin studies of docs/results.md, each one bounded `cellproj bench` run that
# writes STUDY_<device>.md (the table as bench prints it, its machine line first: device,
# driver, processor) and STUDY_<device>.json (every row, with `host`) into OUTDIR:
#
#   breakdown     "Where the frame goes": emission, every path and the four bound
#                 probes, 16² and 512², --breakdown --repeat 3 (about 3 minutes on
#                 2 cores with lavapipe)
#   volume-share  "Sorted volume's share, with its interval": emission and sorted
#                 volume, legacy-i16 and modern, 512², --repeat 6 (about 2.5 minutes)
#
#   tools/bluntfin-study.sh STUDY [OUTDIR]   (from the repository root; OUTDIR docs/results)
#   CELLPROJ_BIN   the binary (default: $CARGO_TARGET_DIR or target, release/cellproj)
#   DATA           the folder holding bluntfinxyz.bin and bluntfinq.bin (../shared/data)
#   DEVICE_NAME    the files' device name (lavapipe)
#   FRAMES, REPEAT frames per repetition and repetitions (the study's own by default)
set -euo pipefail
cd "$(dirname "$0")/.."
study=${1:?usage: tools/bluntfin-study.sh breakdown|volume-share [OUTDIR]}
case $study in
  breakdown)
    args=(--models emission
          --paths legacy-i16,modern,compute,probe-legacy-3d,probe-hull-constant,probe-hull-table,probe-compute-no-table
          --sizes 16x16,512x512 --frames "${FRAMES:-5}" --repeat "${REPEAT:-3}" --breakdown) ;;
  volume-share)
    args=(--models emission,volume --paths legacy-i16,modern --sizes 512x512
          --frames "${FRAMES:-7}" --repeat "${REPEAT:-6}") ;;
  *) echo "bluntfin-study: unknown study '$study' (breakdown, volume-share)" >&2; exit 2 ;;
esac
bin=$(realpath "${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-target}/release/cellproj}")
out=$(realpath -m "${2:-docs/results}")
data=${DATA:-../shared/data}
mkdir -p "$out"
for f in bluntfinxyz.bin bluntfinq.bin; do
  [[ -f $data/$f ]] || { echo "bluntfin-study: $data/$f not found (set DATA)" >&2; exit 2; }
done
name=${study//-/_}_${DEVICE_NAME:-lavapipe}
cd "$data"
timeout 900 "$bin" bench --mesh bluntfinxyz.bin --solution bluntfinq.bin --scalar density \
  "${args[@]}" --warmup 1 --out "$out/$name.md" --json > "$out/$name.json"
echo "bluntfin-study: wrote $out/$name.md and $out/$name.json" >&2
