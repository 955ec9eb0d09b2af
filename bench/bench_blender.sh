#!/usr/bin/env bash
# Live regrowth in Blender with the voxrig add-on, full and as the preview a drag shows, on the
# insect (a mask), a synthetic grey head of 181x217x181 1 mm voxels (the MNI template's grid: scalp,
# skull, brain with smooth texture, a neck; grey values carried), and Debian's head CT (grey,
# threshold 226 HU: a density and a grey grid) when scripts/setup.sh --test fetched it.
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
PYTHONPATH="$(dirname "$VOXRIG")/python" /usr/bin/python3 - <<'PYEOF'
import numpy as np, voxrig
z, y, x = np.mgrid[0:181, 0:217, 0:181].astype(np.float32)
r = np.sqrt(((x - 90) / 72) ** 2 + ((y - 112) / 92) ** 2 + ((z - 105) / 70) ** 2)
neck = (np.hypot(x - 90, y - 125) < 32) & (z < 60)
rng = np.random.default_rng(7)
tex = rng.normal(0, 1, (23, 28, 23)).astype(np.float32)
tex = np.kron(tex, np.ones((8, 8, 8), np.float32))[:181, :217, :181]
head = np.where(r < 0.86, 620 + 90 * tex, 0) + np.where((r >= 0.86) & (r < 0.93), 1100, 0)      + np.where(((r >= 0.93) & (r < 1.0)) | (neck & (r >= 1.0)), 320, 0)
voxrig.write("head.nrrd", head.astype(np.float32), spacing=(1.0, 1.0, 1.0))
PYEOF
cases+=("grey_head=$T/head.nrrd:150")
CT="$HERE/../tests/data/debian/cranium/matrix.dat"
if [[ -f $CT ]]; then
  "$VOXRIG" convert "$CT" --dims 256,256,108 --type int16 --spacing 0.9570312,0.9570312,1.5 -o ct.nrrd -q
  cases+=("skull_ct=$T/ct.nrrd:226")
fi
HOME="$T/home" blender -b --factory-startup --python "$HERE/bench_blender.py" -- "$T/addon.zip" "$RUNS" "${cases[@]}" 2>&1 \
  | grep '^BENCH ' | sed 's/^BENCH //' | /usr/bin/python3 -m json.tool
