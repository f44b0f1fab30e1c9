#!/usr/bin/env bash
# Installs every Debian package pointwall needs to build, test, benchmark and run its demo.
# Non-interactive and idempotent: when everything is present it only checks and returns.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  clang libclang-rt-14-dev                       # libFuzzer targets and sanitizers
  clang-format                                   # the format check of the test command
  libopenmpi-dev openmpi-bin rsync iproute2 slurm-wlm  # render cluster (copy-model.sh; tests/cluster)
  libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri libglx-mesa0 mesa-utils-bin
  libglfw3-dev xvfb xauth x11-utils              # windows (GLFW under Xvfb, xwininfo in tests)
  libglm-dev libeigen3-dev
  libzmq3-dev cppzmq-dev                         # client <-> server messages
  libopenimageio-dev openimageio-tools libopencv-dev
  libpcl-dev
  libcli11-dev nlohmann-json3-dev libtomlplusplus-dev libspdlog-dev
  libcgal-dev libturbojpeg0-dev zlib1g-dev       # Sea of Images: exact Delaunay, one JPEG codec, deflate
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-matplotlib python3-numpy       # benchmark plots (Debian's /usr/bin/python3)
  chromium                                       # interop tests: Potree page in a browser (tests/interop)
)
# node and npm for the interop tests: any installation will do (a NodeSource nodejs carries its own
# npm and conflicts with Debian's npm package), so Debian's are installed only when a command is
# missing.
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  PACKAGES+=(nodejs npm)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "setup: installing ${#missing[@]} packages: ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get -o DPkg::Lock::Timeout=600 update -qq
$SUDO apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
