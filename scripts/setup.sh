#!/usr/bin/env bash
# Installs every Debian 12 package that mmc's build, tests, tools and benchmarks need. Idempotent; run as root
# (or with sudo available). Set MMC_SKIP_APT=1 to skip it on a machine that already has them.
set -euo pipefail
if [ "${MMC_SKIP_APT:-0}" = "1" ]; then exit 0; fi
packages=(
  build-essential cmake ninja-build ccache pkg-config python3 python3-numpy
  clang-14 libclang-rt-14-dev
  libeigen3-dev libceres-dev liburdfdom-dev libtinyxml2-dev libtomlplusplus-dev nlohmann-json3-dev libcli11-dev
  libopencv-dev libgtest-dev libgmock-dev libbenchmark-dev
  libdart-dev libdart-utils-urdf-dev liborocos-kdl-dev libkdl-parser-dev
  libaravis-dev aravis-tools libusb-1.0-0-dev
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} Debian packages are installed"
  exit 0
fi
SUDO=""
if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${packages[@]}"
