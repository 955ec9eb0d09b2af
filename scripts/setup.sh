#!/usr/bin/env bash
# Installs the Debian 12 packages voxrig needs to build, test and benchmark.
# Idempotent: when every package is already installed it does nothing and returns at once.
# Usage: scripts/setup.sh [--test]   (--test also installs the real clients the tests use)
set -euo pipefail

build_pkgs=(
  cmake ninja-build g++ pkg-config
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libeigen3-dev
  libopenvdb-dev libboost-iostreams-dev libtbb-dev
  libinsighttoolkit5-dev
  libstb-dev zlib1g-dev
  ffmpeg
)
# The tests drive the CLI from bash and read its JSON with Debian's python3; the SciPy
# comparison benchmark (bench/compare_scipy.py) needs numpy and scipy.
test_pkgs=(
  python3 python3-numpy python3-scipy
)

want=("${build_pkgs[@]}")
if [[ "${1:-}" == "--test" ]]; then want+=("${test_pkgs[@]}"); fi

missing=()
for p in "${want[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  exit 0
fi

echo "setup: installing ${missing[*]}" >&2
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
