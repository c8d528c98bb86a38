#!/usr/bin/env bash
# Installs every system package cellproj needs on Debian 12 (idempotent).
#   Vulkan: loader, lavapipe (Mesa's CPU driver), validation layers, vulkaninfo
#   shaderc: Debian's static libraries (libshaderc-dev 2023.2 with glslang-dev and
#   spirv-tools), which build.rs links, so no C++ source build is needed; g++ for the
#   C++ runtime they link against. (Without them the build compiles shaderc from
#   source, about 9 minutes, and needs cmake and python3 as well.)
#   fonts-dejavu-core: the font of plot and heat-map legends
#   the viewer's window: X11 client libraries (winit loads them at run time),
#   and xvfb + xauth, a headless X server for its test, xdotool to drive its mouse
#   MPI (`--features mpi`, docs/distributed.md): Open MPI (openmpi-bin, libopenmpi-dev)
#   and libclang-dev, which the mpi crate's generated bindings need
#   the peer (`bench --peer vtk`, and its test): VTK from PyPI in a virtual environment,
#   $CELLPROJ_VTK_VENV (default /var/tmp/cellproj-vtk), which the program looks for
# Says what it did and what is still missing (it never installs Rust itself).
set -euo pipefail

pkgs=(libvulkan1 mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
      libshaderc-dev glslang-dev spirv-tools python3 python3-venv g++ make pkg-config git fonts-dejavu-core
      libx11-6 libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0 xvfb xauth xdotool
      openmpi-bin libopenmpi-dev libclang-dev)

missing=()
for p in "${pkgs[@]}"; do
  # Read whole: under pipefail, `grep -q` closing a pipe early can fail its writer.
  if ! grep -q "install ok installed" <<< "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all system packages present (${pkgs[*]})"
else
  echo "setup: installing ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
      echo "setup: not root and no sudo; install these by hand: ${missing[*]}" >&2; exit 1; fi
  fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  echo "setup: installed ${missing[*]}"
fi

# The peer's VTK, in a virtual environment of its own (pip's wheel, about 100 MB).
# Only the peer needs it (`bench --peer vtk` and its test), so it installs in the
# background while the build runs: $venv.installing holds the installer's process id
# until it ends, and the peer waits for it; the log is $venv.log.
venv=${CELLPROJ_VTK_VENV:-/var/tmp/cellproj-vtk}
if "$venv/bin/python3" -c 'import vtk' >/dev/null 2>&1; then
  echo "setup: VTK present in $venv ($("$venv/bin/python3" -c 'import vtk; print(vtk.vtkVersion.GetVTKVersion())'))"
elif [ -f "$venv.installing" ] && kill -0 "$(cat "$venv.installing")" 2>/dev/null; then
  echo "setup: VTK is being installed into $venv (log $venv.log)"
else
  echo "setup: installing VTK into $venv in the background (pip install vtk; log $venv.log; the peer waits for it)"
  mkdir -p "$(dirname "$venv")"
  setsid nohup bash -c '
    trap "rm -f \"$1.installing\"" EXIT
    echo $$ > "$1.installing"
    /usr/bin/python3 -m venv "$1" && "$1/bin/pip" install -q --disable-pip-version-check vtk \
      && echo "installed VTK $("$1/bin/python3" -c "import vtk; print(vtk.vtkVersion.GetVTKVersion())")"
  ' vtk-install "$venv" > "$venv.log" 2>&1 < /dev/null &
  # The marker exists before this script ends, so a peer started next waits.
  for _ in $(seq 50); do [ -f "$venv.installing" ] && break; sleep 0.1; done
fi

# Report what a build needs but this script does not install.
status=0
if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: MISSING cargo (install Rust from https://rustup.rs, then re-run)" >&2
  status=1
else
  echo "setup: $(cargo --version)"
fi
if ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  echo "setup: lavapipe ICD present"
else
  echo "setup: MISSING lavapipe ICD (mesa-vulkan-drivers)" >&2
  status=1
fi
if ls /usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json >/dev/null 2>&1; then
  echo "setup: Vulkan validation layer present"
else
  echo "setup: MISSING VK_LAYER_KHRONOS_validation (vulkan-validationlayers)" >&2
  status=1
fi
exit $status
