#!/usr/bin/env bash
# Live regrowth in Blender with the voxrig add-on, on the insect (a mask) and Debian's head CT
# (grey, threshold 226 HU: a density and a grey grid) when scripts/setup.sh --test fetched it.
# Usage: bench/bench_blender.sh build/voxrig [RUNS]    (prints medians of RUNS regrowths, default 15)
set -eu
VOXRIG=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
RUNS=${2:-15}
HERE=$(cd "$(dirname "$0")" && pwd)
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cd "$T"
"$VOXRIG" blender-addon -o addon.zip -q
"$VOXRIG" generate insect -o insect.nrrd -q
cases=("insect=$T/insect.nrrd")
CT="$HERE/../tests/data/debian/cranium/matrix.dat"
if [[ -f $CT ]]; then
  "$VOXRIG" convert "$CT" --dims 256,256,108 --type int16 --spacing 0.9570312,0.9570312,1.5 -o ct.nrrd -q
  cases+=("skull_ct=$T/ct.nrrd:226")
fi
HOME="$T/home" blender -b --factory-startup --python "$HERE/bench_blender.py" -- "$T/addon.zip" "$RUNS" "${cases[@]}" 2>&1 \
  | grep '^BENCH ' | sed 's/^BENCH //' | /usr/bin/python3 -m json.tool
