#!/usr/bin/env bash
# Regenerates every table and plot of docs/results.md: one bounded step a section, each
# writing its raw rows (JSON or CSV, every row with `device`, `driver` and `host`) beside
# the table as cellproj prints it (its machine line first) into OUTDIR.
#
#   tools/reproduce.sh [OUTDIR]          (from anywhere; OUTDIR default docs/results)
#   STEPS="breakdown tables"             only these steps (default: all, in this order)
#   CELLPROJ_BIN   the binary (default: $CARGO_TARGET_DIR or target, release/cellproj)
#   DATA           the folder holding bluntfinxyz.bin and bluntfinq.bin (../shared/data)
#   DEVICE_NAME    the files' device name (default lavapipe)
#   SCALE          multiplies every step's time limit (default 1)
#
# Steps, their sections and their limits (3.6 hours in all; most steps take well under
# theirs; each step stops at its limit, keeping the rows it has, and says so):
#   breakdown       "Where the frame goes"                      10 min
#   hull-corners    "The hull's corners"                  8 + 10 min
#   cell-reads      "Cell reads"                          8 + 10 min
#   volume-share    "Sorted volume's share"                      6 min
#   tables          "Tables 1-3"                                 7 min
#   vertex-memory   "Device-local against host-visible"          3 min
#   scaling         "Scaling"                                    8 min
#   sweep           "The speed-accuracy sweep"                   6 min
#   iso             "Isosurfaces"                                5 min
#   sorts           "The visibility sorts"                       8 min
#   depth-cue       "Depth cueing"                               4 min
#   crossover       "The compute path's crossover"               6 min
#   peer            "The peer in the same run"                   6 min
#   in-flight       "Frames in flight"                          25 min
#   steep-volume    "Sorted volume on a steep TF"                2 min
#   split           "The split measured on this device"          10 min
#   target-error    "The speed–accuracy dial"                    40 min
#   big-mesh        "Any mesh the machine can hold"              35 min
# A failed or stopped step does not stop the others; the script exits 1 if any did.
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath -m "${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/cellproj}")
out=$(realpath -m "${1:-$root/docs/results}")
data=$(realpath -m "${DATA:-$root/../shared/data}")
dev=${DEVICE_NAME:-lavapipe}
scale=${SCALE:-1}
steps=${STEPS:-breakdown hull-corners cell-reads volume-share tables vertex-memory scaling sweep iso sorts depth-cue crossover peer in-flight steep-volume split target-error big-mesh}
[[ -x $bin ]] || { echo "reproduce: no binary at $bin (cargo build --release, or set CELLPROJ_BIN)" >&2; exit 2; }
for f in bluntfinxyz.bin bluntfinq.bin; do
  [[ -f $data/$f ]] || { echo "reproduce: $data/$f not found (set DATA)" >&2; exit 2; }
done
mkdir -p "$out"
log=$out/reproduce_$dev.log
bluntfin=(--mesh bluntfinxyz.bin --solution bluntfinq.bin --scalar density)
failed=0

# run_cmd NAME LIMIT_S COMMAND...: one command from the data's folder (so that reports
# name the data by file name), bounded, its time and outcome logged.
run_cmd() {
  local name=$1 limit=$2
  shift 2
  limit=$(python3 -c "print(int($limit * $scale))")
  local t0=$SECONDS rc
  echo "reproduce: $name (limit ${limit}s)" >&2
  (cd "$data" && timeout "$limit" "$@")
  rc=$?
  local took=$((SECONDS - t0))
  case $rc in
    0) echo "$name: ${took}s" >>"$log" ;;
    124) echo "$name: STOPPED at its limit of ${limit}s (the rows so far are kept)" >>"$log"; failed=1 ;;
    *) echo "$name: FAILED (exit $rc) after ${took}s" >>"$log"; failed=1 ;;
  esac
}
# run NAME LIMIT_S ARGS...: run_cmd of cellproj ARGS.
run() {
  local name=$1 limit=$2
  shift 2
  run_cmd "$name" "$limit" "$bin" "$@"
}

step_breakdown() {
  run breakdown 600 bench "${bluntfin[@]}" --models emission \
    --paths legacy-i16,modern,compute,probe-legacy-3d,probe-hull-constant,probe-hull-table,probe-compute-no-table \
    --sizes 16x16,512x512 --frames 5 --warmup 1 --repeat 3 --breakdown \
    --out "$out/breakdown_$dev.md" --json >"$out/breakdown_$dev.json"
}
step_hull_corners() {
  run hull-corners 480 bench "${bluntfin[@]}" --models emission \
    --paths modern,modern-vertex-hulls,compute --sizes 16x16,512x512 --frames 5 --warmup 1 \
    --repeat 3 --breakdown --out "$out/hull_corners_$dev.md" --json >"$out/hull_corners_$dev.json"
  run hull-corners-cube88 600 bench --synthetic cube:88 --models emission \
    --paths modern,modern-vertex-hulls --sizes 16x16,512x512 --frames 3 --warmup 1 --interleave \
    --out "$out/hull_corners_cube88_$dev.md" --json >"$out/hull_corners_cube88_$dev.json"
}
step_cell_reads() {
  run cell-reads 480 bench "${bluntfin[@]}" --models emission \
    --paths modern,modern-storage-reads,compute,compute-storage-reads --sizes 16x16,512x512 \
    --frames 5 --warmup 1 --repeat 3 --breakdown \
    --out "$out/cell_reads_$dev.md" --json >"$out/cell_reads_$dev.json"
  run cell-reads-cube88 600 bench --synthetic cube:88 --models emission \
    --paths modern,modern-storage-reads,compute,compute-storage-reads --sizes 16x16,512x512 \
    --frames 3 --warmup 1 --interleave \
    --out "$out/cell_reads_cube88_$dev.md" --json >"$out/cell_reads_cube88_$dev.json"
}
step_volume_share() {
  run volume-share 360 bench "${bluntfin[@]}" --models emission,volume --paths legacy-i16,modern \
    --sizes 512x512 --frames 7 --warmup 1 --repeat 6 \
    --out "$out/volume_share_$dev.md" --json >"$out/volume_share_$dev.json"
}
step_tables() {
  run tables 420 bench "${bluntfin[@]}" --synthetic sphere,orbital --models emission \
    --paths legacy-f32,legacy-i16,modern,compute --sizes 512x512 --frames 5 --warmup 1 --repeat 3 \
    --out "$out/tables_$dev.md" --json >"$out/tables_$dev.json"
}
step_vertex_memory() {
  run vertex-memory 180 bench "${bluntfin[@]}" --models emission --paths legacy-i16,modern \
    --vertex-memory both --no-ceiling --sizes 512x512 --frames 5 --warmup 1 --interleave \
    --out "$out/memory_$dev.md" --json >"$out/memory_$dev.json"
}
step_scaling() {
  run scaling 480 bench --scaling --paths legacy-i16,modern,compute --frames 3 --warmup 1 \
    --out "$out/scaling_$dev.md" --plot "$out/scaling_$dev.svg" --csv >"$out/scaling_$dev.csv"
}
step_sweep() {
  run sweep 360 sweep "${bluntfin[@]}" --model emission --size 512x512 --frames 3 --warmup 1 \
    --csv "$out/sweep_bluntfin.csv" --out "$out/sweep_bluntfin.md" --plot "$out/sweep_bluntfin.svg"
}
step_iso() {
  local iso=(--model iso --iso 0.8:0.9,0.6,0.3 --iso 1.2:0.3,0.6,0.9)
  run iso 240 sweep "${bluntfin[@]}" "${iso[@]}" --size 256x256 --frames 3 --warmup 1 \
    --csv "$out/sweep_iso_bluntfin.csv" --out "$out/sweep_iso_bluntfin.md" --plot "$out/sweep_iso_bluntfin.svg"
  # The figure: the legacy table's gaps, closed by half a texel, and the exact surface.
  run iso-legacy-thicken0 30 render "${bluntfin[@]}" "${iso[@]}" --size 384x384 --path legacy \
    --iso-thicken 0 --out "$out/iso_legacy_thicken0.png"
  run iso-legacy-thicken05 30 render "${bluntfin[@]}" "${iso[@]}" --size 384x384 --path legacy \
    --iso-thicken 0.5 --out "$out/iso_legacy_thicken05.png"
  run iso-modern 30 render "${bluntfin[@]}" "${iso[@]}" --size 384x384 --path modern \
    --out "$out/iso_modern.png"
}
step_sorts() {
  local hs=(--synthetic heatsink:16 --model volume --density 8 --view 200,-30 --size 256x256)
  run sorts 240 sweep "${hs[@]}" --frames 3 --warmup 1 \
    --csv "$out/sweep_volume_heatsink.csv" --out "$out/sweep_volume_heatsink.md"
  # The figure: the heat sink from behind, exact, in MPVO's order, unsorted.
  run sorts-reference 60 render "${hs[@]}" --path reference --out "$out/sorts_reference.png"
  run sorts-mpvo 30 render "${hs[@]}" --path modern --sort mpvo --out "$out/sorts_mpvo.png"
  run sorts-none 30 render "${hs[@]}" --path modern --sort none --out "$out/sorts_none.png"
  # Where the centroid sort runs: the CPU, then the device (Bluntfin 512², sorted volume).
  local d
  for d in cpu gpu; do
    run sort-device-$d 120 bench "${bluntfin[@]}" --models volume --paths legacy-i16,modern \
      --sort centroid --sort-device $d --sizes 512x512 --frames 3 --warmup 1 --no-ceiling \
      --out "$out/sort_device_${d}_$dev.md" --json >"$out/sort_device_${d}_$dev.json"
  done
}
step_depth_cue() {
  CELLPROJ_BIN=$bin DATA=$data run_cmd depth-cue 240 \
    "$root/tools/depth-cue-study.sh" 0.1 256x256 >"$out/depth_cue_bluntfin.md"
}
step_crossover() {
  run crossover 360 bench --synthetic cube:6,cube:12,cube:24,cube:40,cube:56 \
    --paths legacy-i16,modern,compute,compute-all --sizes 512x512 --frames 3 --warmup 1 --interleave \
    --out "$out/compute_crossover.md" --plot-footprint "$out/compute_crossover.svg" --csv >"$out/compute_crossover.csv"
}
step_peer() {
  run peer 360 bench "${bluntfin[@]}" --models volume --paths legacy-i16,modern --no-ceiling \
    --sizes 512x512 --frames 3 --warmup 1 --repeat 3 --peer vtk \
    --out "$out/peer_vtk_$dev.md" --json >"$out/peer_vtk_$dev.json"
}
step_in_flight() {
  CELLPROJ_BIN=$bin DATA=$data run_cmd in-flight 1500 \
    "$root/tools/in-flight-study.sh" 3 "$out/in_flight" >"$out/in_flight_$dev.md"
}
step_steep_volume() {
  # An opaque band 1/75 of the heat sink's temperature range wide: the 3D table
  # against the per-piece integration, both against the reference.
  local tf="0.25,0.2,0.4,1,0.02;0.5875,1,0.8,0.2,0.02;0.5925,1,0.5,0.1,1;0.6025,1,0.5,0.1,1;0.6075,0.9,0.1,0.1,0.02;1,0.2,0.4,1,0.02"
  local hs=(--synthetic heatsink:16 --model volume --density 8 --view 200,-30 --size 256x256 --tf "$tf")
  run steep-reference 120 render "${hs[@]}" --path reference --tolerance 1e-7 \
    --raw "$out/steep_reference.npy" --out "$out/steep_reference.png"
  local c
  for c in "modern table" "modern analytic" "legacy table"; do
    set -- $c
    local extra=()
    [[ $2 == analytic ]] && extra=(--integration analytic)
    run "steep-$1-$2" 60 render "${hs[@]}" --path "$1" "${extra[@]}" --raw "$out/steep_$1_$2.npy" \
      --json >"$out/steep_$1_$2.json"
    run "steep-$1-$2-compare" 30 compare "$out/steep_$1_$2.npy" "$out/steep_reference.npy" \
      --json >"$out/steep_$1_$2_compare.json"
  done
  python3 - "$out" >"$out/steep_volume.md" <<'PY'
import json, sys
out = sys.argv[1]
print("| path | integration | draw ms | rel RMSE | max abs |")
print("|---|---|---|---|---|")
for c in ["modern table", "modern analytic", "legacy table"]:
    p, i = c.split()
    r = json.load(open(f"{out}/steep_{p}_{i}.json"))
    m = json.load(open(f"{out}/steep_{p}_{i}_compare.json"))
    print(f"| {p} | {i} | {r['gpu_ms']['draw']:.1f} | {m['rel_rmse']:.2e} | {m['max_abs']:.2e} |")
print()
print(f"device: {r['device']} ({r['driver']}); host: {r['host']['cpu']}, {r['host']['cores']} cores")
PY
}
step_target_error() {
  CELLPROJ_BIN=$bin DATA=$data run_cmd target-error 2400 \
    "$root/tools/target-error-study.sh" "$out/target_error" >"$out/target_error_$dev.md"
}
step_big_mesh() {
  CELLPROJ_BIN=$bin run_cmd big-mesh 2100 \
    "$root/tools/big-mesh-study.sh" "$out/big_mesh" >"$out/big_mesh_$dev.md"
}
step_split() {
  # The crossover measured on this device, then Bluntfin's compute path with it and
  # with the fixed default, alternated (the ceiling in each run).
  run split-calibrate 240 bench --calibrate-split "$out/split_$dev.toml" --sizes 512x512 \
    --frames 3 --warmup 1 --out "$out/split_calibration_$dev.md" --json >"$out/split_calibration_$dev.json"
  local r
  for r in 1 2; do
    run split-default-$r 180 bench "${bluntfin[@]}" --models emission --paths compute \
      --sizes 16x16,512x512 --frames 5 --warmup 1 --repeat 3 \
      --out "$out/split_default_${r}_$dev.md" --json >"$out/split_default_${r}_$dev.json"
    run split-measured-$r 180 bench "${bluntfin[@]}" --models emission --paths compute \
      --sizes 16x16,512x512 --frames 5 --warmup 1 --repeat 3 --split-profile "$out/split_$dev.toml" \
      --out "$out/split_measured_${r}_$dev.md" --json >"$out/split_measured_${r}_$dev.json"
  done
}

# A run of some steps adds to the log of the whole; a whole run starts it anew.
[[ -n ${STEPS:-} && -f $log ]] && exec 3>>"$log" || exec 3>"$log"
{
  echo "# tools/reproduce.sh${STEPS:+ (STEPS=\"$STEPS\")}, $(date -u +%Y-%m-%dT%H:%MZ)"
  echo "binary: $bin (git $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown))"
  echo "host: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | xargs)," \
    "family $(grep -m1 'cpu family' /proc/cpuinfo | cut -d: -f2- | xargs)" \
    "model $(grep -m1 '^model[[:space:]]' /proc/cpuinfo | cut -d: -f2- | xargs), $(nproc) cores," \
    "$(grep MemTotal /proc/meminfo | awk '{printf "%.0f GiB", $2 / 1048576}'), kernel $(uname -r)"
  echo "(each table's own machine line names the device and driver)"
} >&3
exec 3>&-
t_all=$SECONDS
for s in $steps; do
  fn=step_${s//-/_}
  if ! declare -F "$fn" >/dev/null; then
    echo "reproduce: unknown step '$s'" >&2
    exit 2
  fi
  "$fn"
done
echo "all: $((SECONDS - t_all))s" >>"$log"
cat "$log" >&2
exit $failed
