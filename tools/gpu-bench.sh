#!/usr/bin/env bash
# Benchmarks cellproj on an NVIDIA GPU: the Bluntfin tables (512² and 1024²), the
# emission sweep, sorted volume against emission (with the sort ahead and in the
# frame), the compute path against the
# ceiling (with the modern path's gathered variant beside the interpolated one), and the
# scaling series (all four GPU paths), each step bounded so the whole run ends
# within about 10 minutes. Results go to OUTDIR (default gpu-results/) as Markdown,
# JSON and SVG, with the device and driver named in every file.
#
#   tools/gpu-bench.sh [OUTDIR]
#
#   CELLPROJ_BIN  a prebuilt cellproj (default: target/release/cellproj, built with
#                 cargo when missing)
#   DATA          the folder holding bluntfinxyz.bin and bluntfinq.bin (default
#                 ../shared/data; the Bluntfin steps are skipped, and say so, when absent)
#   STEP_SECONDS  the limit of each of the seven steps (default 80: the run ends within 10 minutes)
#   ALLOW_CPU=1   run on a CPU device too (to try the script itself on lavapipe)
#   GPU_BENCH_TAR a file to pack OUTDIR into at the end (one file to bring back), also
#                 when steps stopped
#
# A step stopped at its limit keeps the rows it measured: its .md holds them, marked
# partial (bench and sweep rewrite --out as they go).
#
# On a bare GPU machine without a Rust toolchain: build here, bring the binary
# (CELLPROJ_BIN), the data (DATA) and, where `ldconfig -p` lists no libvulkan.so.1,
# the Vulkan loader (Debian's libvulkan1, unpacked with `dpkg -x`, then `ldconfig`);
# the binary loads libvulkan.so.1 at run time and needs glibc 2.36 or newer.
#
# It refuses to run on lavapipe or any CPU device: the point is the GPU's figures.
set -uo pipefail
cd "$(dirname "$0")/.."
out=${1:-gpu-results}
mkdir -p "$out"
out=$(realpath "$out")
step=${STEP_SECONDS:-80}

# NVIDIA's Vulkan ICD, where a container's driver installs it outside the loader's path.
if [ -z "${VK_DRIVER_FILES:-}" ]; then
  for icd in /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json \
             /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json; do
    if [ -f "$icd" ]; then export VK_DRIVER_FILES="$icd"; break; fi
  done
fi
# A container given the driver's libraries without its ICD file: write one for the
# library that holds NVIDIA's Vulkan driver.
if [ -z "${VK_DRIVER_FILES:-}" ] && grep -q 'libGLX_nvidia\.so\.0' <<< "$(ldconfig -p 2>/dev/null)"; then
  printf '{"file_format_version": "1.0.0", "ICD": {"library_path": "libGLX_nvidia.so.0", "api_version": "1.3"}}\n' \
    > "$out/nvidia_icd.json"
  export VK_DRIVER_FILES="$out/nvidia_icd.json"
  echo "gpu-bench: no NVIDIA ICD file; wrote $out/nvidia_icd.json for libGLX_nvidia.so.0"
fi
# Loaders before 1.3.234 read the older name.
[ -n "${VK_DRIVER_FILES:-}" ] && export VK_ICD_FILENAMES="${VK_ICD_FILENAMES:-$VK_DRIVER_FILES}"

bin=${CELLPROJ_BIN:-target/release/cellproj}
if [ ! -x "$bin" ]; then
  echo "gpu-bench: building cellproj (cargo build --release)"
  cargo build --release || { echo "gpu-bench: the build failed" >&2; exit 1; }
fi
bin=$(realpath "$bin")

# The Vulkan loader, which the binary opens at run time.
# (The listings are read whole: under pipefail, `grep -q` leaving a pipe early
# fails the writer with SIGPIPE, and the check with it.)
if ! grep -q 'libvulkan\.so\.1' <<< "$(ldconfig -p 2>/dev/null)" \
   && ! { lib=${LD_LIBRARY_PATH:-}; [ -n "$lib" ] && grep -q 'libvulkan\.so\.1' <<< "$(ls ${lib//:/ } 2>/dev/null)"; }; then
  echo "gpu-bench: no Vulkan loader (libvulkan.so.1) on this machine; install or unpack libvulkan1" >&2
  exit 2
fi

# The device must be the GPU.
probe=$("$bin" render --synthetic cube:2 --size 8x8 --path modern --json 2>"$out/probe.log")
device=$(printf '%s' "$probe" | grep -o '"device":"[^"]*"' | head -1 | cut -d'"' -f4)
driver=$(printf '%s' "$probe" | grep -o '"driver":"[^"]*"' | head -1 | cut -d'"' -f4)
case "$device" in
  "")
    echo "gpu-bench: no Vulkan device answered ($bin render failed):" >&2
    tail -3 "$out/probe.log" >&2
    exit 2 ;;
  *llvmpipe*|*lavapipe*|*SwiftShader*)
    [ "${ALLOW_CPU:-}" = 1 ] && { echo "gpu-bench: ALLOW_CPU=1: running on $device"; } || {
    echo "gpu-bench: the Vulkan device is '$device', not a GPU; install the NVIDIA driver's Vulkan ICD or set VK_DRIVER_FILES" >&2
    exit 2; } ;;
esac
echo "gpu-bench: device $device ($driver); results in $out/"

run() { # name, then the command
  local name=$1; shift
  echo "gpu-bench: $name"
  if timeout "$step" "$@" > "$out/$name.json" 2> "$out/$name.log"; then
    echo "gpu-bench: $name done"
  else
    echo "gpu-bench: $name stopped (exit $?); see $out/$name.log (the rows it measured are in its .md, marked partial)" >&2
  fi
}

here=$(pwd)
data=${DATA:-../shared/data}
if [ -f "$data/bluntfinxyz.bin" ] && [ -f "$data/bluntfinq.bin" ]; then
  # From the data's folder, so that reports name the data by file name.
  (cd "$data" && run tables "$bin" bench --mesh bluntfinxyz.bin --solution bluntfinq.bin \
      --scalar density --synthetic sphere,orbital --sizes 512x512,1024x1024 --frames 20 --warmup 3 \
      --vertex-memory both --out "$out/tables.md" --json)
  (cd "$data" && run sweep "$bin" sweep --mesh bluntfinxyz.bin --solution bluntfinq.bin \
      --scalar density --model emission --size 1024x1024 --frames 10 --warmup 2 \
      --out "$out/sweep.md" --plot "$out/sweep.svg" --json)
  # Sorted volume next to emission (the sort on the device: auto picks it on a GPU),
  # and the compute path against the ceiling: their frames interleaved, for the ratios.
  (cd "$data" && run volume "$bin" bench --mesh bluntfinxyz.bin --solution bluntfinq.bin \
      --scalar density --models emission,volume --sizes 1024x1024 --frames 10 --warmup 2 \
      --interleave --out "$out/volume.md" --json)
  # The same with each frame's sort in its own frame: what the sort ahead (the CPU
  # sorting the next frame during this draw, bench's default) hides on a GPU.
  (cd "$data" && run volume-inline "$bin" bench --mesh bluntfinxyz.bin --solution bluntfinq.bin \
      --scalar density --paths legacy-i16,modern --models emission,volume --sizes 1024x1024 \
      --frames 10 --warmup 2 --interleave --no-sort-ahead --no-ceiling --out "$out/volume-inline.md" --json)
  (cd "$data" && run compute "$bin" bench --mesh bluntfinxyz.bin --solution bluntfinq.bin \
      --scalar density --paths legacy-i16,modern,modern-gathered,compute,compute-group,compute-all --sizes 512x512,1024x1024 \
      --frames 10 --warmup 2 --interleave --out "$out/compute.md" --json)
else
  echo "gpu-bench: no Bluntfin data in $data; the tables run on the synthetic scenes only" >&2
  run tables "$bin" bench --synthetic sphere,orbital --sizes 512x512,1024x1024 --frames 20 --warmup 3 \
      --vertex-memory both --out "$out/tables.md" --json
fi
run scaling "$bin" bench --scaling --paths legacy-f32,legacy-i16,modern,compute --frames 5 --warmup 2 \
    --out "$out/scaling.md" --plot "$out/scaling.svg" --plot-footprint "$out/scaling_footprint.svg" --json
echo "gpu-bench: finished on $device ($driver)"
if [ -n "${GPU_BENCH_TAR:-}" ]; then
  tar czf "$GPU_BENCH_TAR" -C "$out" . && echo "gpu-bench: packed into $GPU_BENCH_TAR"
fi
