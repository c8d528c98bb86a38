#!/usr/bin/env bash
# The project's scene list: renders each scene's linear values (--raw .npy) with one
# cellproj binary and prints one line per scene, "SHA-256  NAME  ARGS". Two builds whose
# images should be byte-identical (a refactor, another shaderc, another compiler) print
# the same lines: diff them; `cellproj compare` measures any difference.
#
#   tools/image-check.sh [OUTDIR]      (images stay in OUTDIR, default: a temporary one)
#   CELLPROJ_BIN   the binary to check (default: target/release/cellproj)
#
# Every path, every model it draws, the knobs that change its arithmetic, perspective,
# the eye inside the mesh and clip planes, on small synthetic meshes at 96×96 (44
# scenes, ~35 s on 2 cores with lavapipe). One line is not
# repeatable: compute-float (--accumulate float) adds with float atomics in whatever
# order the threads run, so its image differs from run to run of one binary (relative
# RMSE ~1e-8, `cellproj compare`); every other line is byte-identical between runs.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-target}/release/cellproj}
out=${1:-$(mktemp -d)}
mkdir -p "$out"
persp="--eye 0.3,0.4,2.6 --target 0,0,0 --up 0,1,0 --fov 40"
# The eye inside the mesh (the near plane cuts cells).
inside="--eye 0.05,0.1,0.2 --target 0,0,-1 --up 0,1,0 --fov 60"
scenes=(
  "legacy-emission|--path legacy --model emission --synthetic sphere:8"
  "legacy-i16|--path legacy --vertex-format i16 --synthetic sphere:8"
  "legacy-edge-off|--path legacy --edge-fix off --synthetic orbital:6"
  "legacy-edge-full|--path legacy --edge-fix full --synthetic orbital:6"
  "legacy-faithful|--path legacy --faithful --synthetic orbital:6"
  "legacy-arl|--path legacy --component-select arl --synthetic sphere:8"
  "legacy-thickness|--path legacy --model thickness --synthetic heatsink:4"
  "legacy-absorption|--path legacy --model absorption --synthetic sphere:8"
  "legacy-mip|--path legacy --model mip --synthetic sphere:8"
  "legacy-iso|--path legacy --model iso --iso 0.5:1,0.5,0.2 --synthetic sphere:8"
  "legacy-volume|--path legacy --model volume --density 4 --synthetic heatsink:4"
  "legacy-volume-i16|--path legacy --model volume --vertex-format i16 --synthetic heatsink:4"
  "legacy-volume-centroid|--path legacy --model volume --sort centroid --synthetic heatsink:4"
  "legacy-depth-cue|--path legacy --depth-cue 0.5 --synthetic sphere:8"
  "modern-emission|--path modern --synthetic sphere:8"
  "modern-gathered|--path modern --segment gathered --synthetic sphere:8"
  "modern-analytic|--path modern --integration analytic --synthetic sphere:8"
  "modern-perspective|--path modern --model thickness $persp --synthetic cube:6"
  "modern-clip|--path modern --clip 1,0,0,0.1 --synthetic sphere:8"
  "modern-absorption|--path modern --model absorption --synthetic sphere:8"
  "modern-mip|--path modern --model mip --synthetic orbital:6"
  "modern-iso|--path modern --model iso --iso 0.4:1,0.5,0.2 --iso 0.7 --synthetic sphere:8"
  "modern-volume|--path modern --model volume --density 4 --synthetic heatsink:4"
  "modern-volume-gpu-sort|--path modern --model volume --sort centroid --sort-device gpu --synthetic heatsink:4"
  "modern-volume-perspective|--path modern --model volume $persp --synthetic cube:6"
  "modern-inside|--path modern $inside --synthetic sphere:8"
  "modern-volume-inside|--path modern --model volume $inside --synthetic sphere:8"
  "modern-table-formats|--path modern --table 64 --table-format rgba8 --framebuffer rgba16f --synthetic sphere:8"
  "compute-emission|--path compute --synthetic sphere:8"
  "compute-float|--path compute --accumulate float --synthetic sphere:8"
  "compute-group|--path compute --large-tets group --compute-max-px 2 --synthetic sphere:8"
  "compute-thickness|--path compute --model thickness --synthetic heatsink:4"
  "compute-absorption|--path compute --model absorption --synthetic sphere:8"
  "compute-mip|--path compute --model mip --synthetic orbital:6"
  "compute-iso|--path compute --model iso --iso 0.5 --synthetic sphere:8"
  "compute-perspective|--path compute --model thickness $persp --synthetic cube:6"
  "compute-inside|--path compute $inside --synthetic sphere:8"
  "compute-clip|--path compute --clip 1,0,0,0.1 --synthetic sphere:8"
  "legacy-min-texture|--path legacy --min-texture 16 --min-format r8 --min-filter nearest --synthetic sphere:8"
  "reference-emission|--path reference --synthetic sphere:6"
  "reference-thickness|--path reference --model thickness $persp --synthetic cube:4"
  "reference-volume|--path reference --model volume --synthetic heatsink:4"
  "reference-iso|--path reference --model iso --iso 0.5 --synthetic sphere:6"
  "reference-inside-clip|--path reference $inside --clip 1,0,0,0.1 --synthetic sphere:6"
)
for s in "${scenes[@]}"; do
  name=${s%%|*}
  args=${s#*|}
  # shellcheck disable=SC2086
  "$bin" render $args --size 96x96 --raw "$out/$name.npy" > /dev/null 2> "$out/$name.log" \
    || { echo "FAILED  $name  $args (see $out/$name.log)"; continue; }
  echo "$(sha256sum < "$out/$name.npy" | cut -c1-64)  $name  $args"
done
