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
  libstb-dev zlib1g-dev liblzma-dev libtinygltf-dev
  ffmpeg
  python3-dev pybind11-dev python3-numpy
  libcpp-httplib-dev libminizip-dev
)
# The tests drive the CLI from bash and read its JSON with Debian's python3; the SciPy
# comparison benchmark (bench/compare_scipy.py) needs numpy and scipy.
# blender (headless) imports our VDB sequences, BVH and glb files in the tests and runs the
# add-on; xvfb gives it the OpenGL context EEVEE renders with and a real window, whose sidebar tab
# xdotool clicks (PIL reads the screenshot); the Khronos glTF validator comes
# from npm (the package gltf-validator).
# pydicom and tifffile write the DICOM series and TIFF stacks the scan tests read back;
# python3-openvdb writes VDB files the way other programs do (no voxrig metadata, big tiles).
# python3-vtk9 reads our .vtp files back with VTK's own XML reader.
# libfuzzer-14-dev is libFuzzer's engine for the fuzz harnesses (fuzz/, docs/fuzzing.md).
# The Python module (built with python3-dev and pybind11-dev, for numpy) is tested with pytest,
# its graph output with networkx; docs/python.md plots with matplotlib. voxrig.dask runs on
# Dask distributed and reads and writes Zarr stores. The editor's page is tested in Debian's
# chromium (headless), driven by the npm package playwright-core (no browser download).
test_pkgs=(
  python3 python3-numpy python3-scipy python3-pydicom python3-tifffile python3-openvdb python3-vtk9 blender
  libfuzzer-14-dev
  python3-pytest python3-networkx python3-matplotlib
  python3-dask python3-distributed python3-zarr
  chromium curl xvfb xauth xdotool python3-pil
)

want=("${build_pkgs[@]}")
if [[ "${1:-}" == "--test" ]]; then want+=("${test_pkgs[@]}"); fi

missing=()
for p in "${want[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# node and npm build the editor's page (three.js bundled by esbuild); an image that has them
# keeps its own (Debian's npm must not replace a newer one).
if ! command -v npm >/dev/null 2>&1; then
  missing+=(nodejs npm)
fi

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
if ((${#missing[@]} > 0)); then
  echo "setup: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

here=$(cd "$(dirname "$0")/.." && pwd)
# The editor's page: npm packages at the versions web/package-lock.json pins (three, esbuild,
# playwright-core), into web/node_modules, again only when the lock file changed.
if [[ ! -f "$here/web/node_modules/.package-lock.json" || "$here/web/package-lock.json" -nt "$here/web/node_modules/.package-lock.json" ]]; then
  echo "setup: installing the editor page's npm packages (npm ci in web/)" >&2
  (cd "$here/web" && npm ci --silent --no-audit --no-fund >/dev/null)
fi

if [[ "${1:-}" == "--test" ]]; then
  # Real scans from Debian's packages, unpacked into an ignored folder (never committed): the
  # head CT of invesalius-examples, the MRI head of libvolpack1-dev, the T1 brain and its
  # skull-strip of insighttoolkit5-examples.
  data="$here/tests/data/debian"
  if [[ ! -f "$data/cranium/matrix.dat" || ! -f "$data/brainsmall.den" || ! -f "$data/t1/KmeansTest_T1UCharRaw.nii.gz" ]]; then
    echo "setup: fetching the test scans (apt-get download invesalius-examples libvolpack1-dev insighttoolkit5-examples)" >&2
    tmp=$(mktemp -d)
    fetch() { (cd "$tmp" && apt-get download -qq invesalius-examples libvolpack1-dev insighttoolkit5-examples 2>/dev/null); }
    fetch || { $SUDO apt-get update -qq && fetch; }
    for deb in "$tmp"/*.deb; do dpkg-deb -x "$deb" "$tmp/x"; done
    mkdir -p "$data/cranium" "$data/t1"
    ex="$tmp/x/usr/share/doc"
    mkdir -p "$tmp/inv3"
    tar -xzf "$ex/invesalius-examples/examples/Cranium.inv3" -C "$tmp/inv3"
    cp "$tmp"/inv3/*/matrix.dat "$tmp"/inv3/*/main.plist "$data/cranium/"
    cp "$ex/libvolpack1-dev/examples/brainsmall.den" "$data/"
    cp "$ex/insighttoolkit5-examples/examples/Data/KmeansTest_T1UCharRaw.nii.gz" \
       "$ex/insighttoolkit5-examples/examples/Data/KmeansTest_T1RawSkullStrip.nii.gz" "$data/t1/"
    rm -rf "$tmp"
  fi
  if [[ ! -d "$here/tests/tools/node_modules/gltf-validator" ]]; then
    echo "setup: installing the Khronos glTF validator (npm gltf-validator)" >&2
    npm install --silent --no-audit --no-fund --no-save --prefix "$here/tests/tools" gltf-validator@2.0.0-dev.3.10 >/dev/null
  fi
fi
