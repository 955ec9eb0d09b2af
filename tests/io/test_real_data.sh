#!/usr/bin/env bash
# Real scans from Debian's packages (fetched by scripts/setup.sh --test into tests/data/debian):
# the head CT of invesalius-examples, the MRI head of libvolpack1-dev and the T1 brain with its
# skull strip of insighttoolkit5-examples. Each recipe of docs/real-scans.md, checked.
set -u
VOXRIG=${1:?usage: test_real_data.sh path/to/voxrig}
HERE=$(cd "$(dirname "$0")" && pwd)
DATA="$HERE/../data/debian"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
# shellcheck source=../testlib.sh
source "$HERE/../testlib.sh"
for f in cranium/matrix.dat brainsmall.den t1/KmeansTest_T1UCharRaw.nii.gz t1/KmeansTest_T1RawSkullStrip.nii.gz; do
  if [[ ! -f $DATA/$f ]]; then
    echo "missing $DATA/$f: run scripts/setup.sh --test (it fetches the scans from Debian's packages)" >&2
    exit 1
  fi
done
cd "$T" || exit 1

# ---- Head CT: int16 HU, 256x256x108, 0.957x0.957x1.5 mm (its main.plist says so) -------------
CT=(--dims 256,256,108 --type int16 --spacing 0.9570312,0.9570312,1.5)
pycheck "main.plist describes the raw matrix" "
import plistlib; p = plistlib.load(open('$DATA/cranium/main.plist', 'rb'))
assert p['matrix']['dtype'] == 'int16' and p['matrix']['shape'] == [108, 256, 256], p['matrix']
assert abs(p['spacing'][0] - 0.9570312) < 1e-6 and p['spacing'][2] == 1.5
"
check "CT as NRRD" "$VOXRIG" convert "$DATA/cranium/matrix.dat" "${CT[@]}" -o ct.nrrd -q
check "skull mask" "$VOXRIG" convert ct.nrrd --threshold 226 -o skull.nrrd -q
for metric in chamfer euclidean; do
  check "skull skeleton ($metric)" bash -c "'$VOXRIG' skeleton ct.nrrd --threshold 226 --lossless --metric $metric -o skull_$metric.json --json -q > sk_$metric.json"
  check "skull regrowth ($metric)" "$VOXRIG" reconstruct skull_$metric.json -o skull_$metric.nrrd -q
  check "compare ($metric)" bash -c "'$VOXRIG' compare skull.nrrd skull_$metric.nrrd --json > cmp_$metric.json"
  pycheck "lossless skull regrowth is exact ($metric)" "
import json; c = json.load(open('cmp_$metric.json')); s = json.load(open('sk_$metric.json'))
assert c['missing'] == 0 and c['extra'] == 0 and c['object'] > 400000, c
assert s['metric'] == ('euclidean' if '$metric' == 'euclidean' else 'chamfer') and s['skeletal_voxels'] < c['object'] / 2, s
"
done

# A DICOM series written from the CT by pydicom, file names shuffled, read back with its geometry.
$PY - <<PYEOF
import numpy as np
np.save("ct.npy", np.fromfile("$DATA/cranium/matrix.dat", np.int16).reshape(108, 256, 256))
PYEOF
$PY "$HERE/make_scans.py" dicom ct.npy ctdcm --spacing 0.9570312,0.9570312,1.5
check "CT DICOM series" bash -c "'$VOXRIG' info ctdcm --json > ctd.json && '$VOXRIG' convert ctdcm -o ctd.raw -q"
pycheck "the DICOM CT equals the raw CT, geometry from the headers" '
import json, numpy as np
j = json.load(open("ctd.json")); g = j["grid"]
assert g["dims"] == [256, 256, 108] and np.allclose(g["spacing"], [0.9570312, 0.9570312, 1.5], atol=1e-5), g
assert np.allclose(g["origin"], [-120.0, -110.5, 35.25], atol=1e-5) and j["type"] == "int16", j
v = np.load("ct.npy"); r = np.fromfile("ctd.raw", np.int16).reshape(v.shape)
assert (r == v).all(), int((r != v).sum())
'

# ---- MRI head: brainsmall.den, a 62-byte header then uint8 128x128x84 ------------------------
MR=(--dims 128,128,84 --type uint8 --header-bytes 62)
check "MRI head info" bash -c "'$VOXRIG' info '$DATA/brainsmall.den' ${MR[*]} --json > mr.json"
pycheck "MRI head has an object above 60" 'import json; j = json.load(open("mr.json")); assert j["voxels"] == 128 * 128 * 84 and j["max"] > 60, j'
for metric in chamfer euclidean; do
  check "MRI head lossless ($metric)" "$VOXRIG" skeleton "$DATA/brainsmall.den" "${MR[@]}" --threshold 60 --lossless --metric $metric -o mr_$metric.json -q
  check "MRI regrowth ($metric)" "$VOXRIG" reconstruct mr_$metric.json -o mr_$metric.nrrd -q
  "$VOXRIG" convert "$DATA/brainsmall.den" "${MR[@]}" --threshold 60 -o mr.nrrd -q
  check "MRI compare ($metric)" bash -c "'$VOXRIG' compare mr.nrrd mr_$metric.nrrd --json > mrc_$metric.json"
  pycheck "MRI lossless exact ($metric)" "import json; c = json.load(open('mrc_$metric.json')); assert c['missing'] == 0 and c['extra'] == 0, c"
done

# ---- T1 brain and its skull strip (NIfTI, 2x2x3 mm, oblique axes): a posed grey brain --------
T1="$DATA/t1/KmeansTest_T1UCharRaw.nii.gz"
MASK="$DATA/t1/KmeansTest_T1RawSkullStrip.nii.gz"
check "brain mask -> tree (euclidean, mm)" "$VOXRIG" skeleton "$MASK" --metric euclidean --lossless -o brain.json -q
cat >turn.json <<'JSON'
{"format": "voxrig-pose", "rotations": [{"joint": "root", "axis": [0, 0, 1], "angle": 12}]}
JSON
check "pose the brain" "$VOXRIG" pose brain.json --pose turn.json -o brain_posed.json -q
check "identity grey brain" "$VOXRIG" reconstruct brain.json --values "$T1" -o brain_rest.nii.gz -q
check "posed grey brain" "$VOXRIG" reconstruct brain_posed.json --values "$T1" --background 0 -o brain_posed.nii.gz -q
check "forward grey brain" "$VOXRIG" reconstruct brain_posed.json --values "$T1" --forward -o brain_fwd.nii.gz -q
for f in brain_rest brain_posed brain_fwd; do "$VOXRIG" convert $f.nii.gz -o $f.raw -q; "$VOXRIG" info $f.nii.gz --json >$f.json; done
"$VOXRIG" convert "$T1" -o t1.raw -q
"$VOXRIG" convert "$MASK" -o mask.raw -q
pycheck "grey brain: exact at rest, moved with its values when posed, holes only forward" '
import json, numpy as np
t1 = np.fromfile("t1.raw", np.int16); mask = np.fromfile("mask.raw", np.uint8) > 0
rest = np.fromfile("brain_rest.raw", np.int16); posed = np.fromfile("brain_posed.raw", np.int16)
fwd = np.fromfile("brain_fwd.raw", np.int16)
assert json.load(open("brain_posed.json"))["type"] == "int16"
assert (rest[mask] == t1[mask]).all() and (rest[~mask] == 0).all()
# The posed brain keeps the brain'"'"'s grey levels: similar mean and spread, and it moved.
m0, m1 = t1[mask].mean(), posed[posed > 0].mean()
assert abs(m0 - m1) < 0.05 * m0, (m0, m1)
assert (posed > 0).sum() > 0.95 * mask.sum() and ((posed > 0) != mask).sum() > 1000
holes = lambda v: int(((v == 0) & (posed > 0)).sum())
assert holes(fwd) > holes(posed), (holes(fwd), holes(posed))
'
cat >turn_anim.json <<'JSON'
{"format": "voxrig-animation", "version": 1, "fps": 2,
 "keyframes": [{"time": 0, "pose": {}}, {"time": 1, "pose": {"rotations": [{"joint": "root", "axis": [0, 0, 1], "angle": 10}]}}]}
JSON
check "animate a grey brain" "$VOXRIG" animate "$T1" --anim turn_anim.json --values inverse --threshold 30 --metric euclidean --format nrrd -o frames -q
pycheck "grey frames in the input type" 'import os; f = sorted(os.listdir("frames")); assert f == ["frame_0001.nrrd", "frame_0002.nrrd", "frame_0003.nrrd"], f'
"$VOXRIG" info frames/frame_0003.nrrd --json >fr.json
pycheck "frame type" 'import json; j = json.load(open("fr.json")); assert j["type"] == "int16" and j["max"] > 100, j'

echo "real data: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
