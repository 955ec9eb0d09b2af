#!/usr/bin/env bash
# Real-scan formats and metrics through the CLI: DICOM series and TIFF stacks written by
# independent writers (pydicom, tifffile), raw samples under any name, the Euclidean and the
# anisotropic chamfer metric (SciPy as the reference EDT), and every bad scan refused in one line.
set -u
VOXRIG=${1:?usage: test_scans.sh path/to/voxrig}
HERE=$(cd "$(dirname "$0")" && pwd)
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
# shellcheck source=../testlib.sh
source "$HERE/../testlib.sh"
MK="$PY $HERE/make_scans.py"
cd "$T" || exit 1
$MK ct-volume ct.npy || { echo "cannot make the test volume" >&2; exit 1; }

# ---- DICOM: shuffled file names, a tilted frame, rescaled HU ------------------------------
$MK dicom ct.npy dcm --tilt
check "info on a DICOM folder" bash -c "'$VOXRIG' info dcm/ --json > dinfo.json"
pycheck "DICOM geometry from the headers" '
import json, numpy as np
j = json.load(open("dinfo.json")); g = j["grid"]
a = np.radians(12.0)
assert j["format"] == "dicom" and j["type"] == "int16", j
assert g["dims"] == [40, 32, 12], g
assert np.allclose(g["spacing"], [0.957, 0.957, 1.5], atol=1e-5), g
assert np.allclose(g["origin"], [-120.0, -110.5, 35.25], atol=1e-5), g
d = np.array(g["direction"]).reshape(3, 3)
assert np.allclose(d, [[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]], atol=1e-5), d
assert j["series"][0]["files"] == 12 and j["min"] == -1000 and j["max"] <= 1100
'
check "convert DICOM to raw" "$VOXRIG" convert dcm -o ct.raw -q
pycheck "DICOM voxels equal the volume written, sorted by position" '
import numpy as np
v = np.load("ct.npy"); r = np.fromfile("ct.raw", np.int16).reshape(v.shape)
assert (r == v).all()
'
# Data sets without a preamble or meta group (implicit VR), which the element walk before GDCM
# now covers too: read, voxel for voxel.
$MK dicom ct.npy bare --bare
check "bare DICOM data sets start with their first element" bash -c "head -c 2 bare/\$(ls bare | head -1) | od -An -tx1 | grep -q '08 00'"
check "convert bare DICOM to raw" "$VOXRIG" convert bare -o bare.raw -q
check "bare DICOM voxels equal the volume with a meta group" cmp bare.raw ct.raw
# Explicit VR big endian (retired from the standard, still in archives): the element walk reads
# the data set in that byte order too.
$MK dicom ct.npy be --big-endian
check "convert big-endian DICOM to raw" "$VOXRIG" convert be -o be.raw -q
check "big-endian DICOM voxels equal the little-endian ones" cmp be.raw ct.raw
# Encapsulated (RLE Lossless) pixel data: the walk steps through its fragments.
$MK dicom ct.npy rle --rle
check "convert RLE DICOM to raw" "$VOXRIG" convert rle -o rle.raw -q
check "RLE DICOM voxels equal the uncompressed ones" cmp rle.raw ct.raw
check "convert DICOM to NIfTI" "$VOXRIG" convert dcm -o ct.nii.gz -q
check "NIfTI keeps the DICOM geometry" bash -c "'$VOXRIG' info ct.nii.gz --json > ninfo.json"
pycheck "NIfTI geometry equals the DICOM geometry" '
import json, numpy as np
a = json.load(open("dinfo.json"))["grid"]; b = json.load(open("ninfo.json"))["grid"]
for k in ("dims", "spacing", "origin", "direction"):
    assert np.allclose(a[k], b[k], atol=1e-4), (k, a[k], b[k])
'

# Two series in one folder: listed, and --series picks one.
cp -r dcm two
$MK dicom ct.npy two --uid 1.2.826.0.1.3680043.8.498.2.22
check "info lists both series" bash -c "'$VOXRIG' info two --json > two.json"
pycheck "two series listed" 'import json; j = json.load(open("two.json")); assert len(j["series"]) == 2 and j["kind"] == "dicom-folder", j'
expect_error 2 "--series" sk.json -- "$VOXRIG" skeleton two -o sk.json --threshold 226
check "--series picks one" "$VOXRIG" skeleton two --series 1.2.826.0.1.3680043.8.498.2.22 --threshold 226 -o sk.json -q
expect_error 2 "no DICOM series" sk2.json -- "$VOXRIG" skeleton two --series 9.9 -o sk2.json

# A series of one file (a single slice, or an enhanced multi-frame object) is read as it is.
mkdir -p one && cp "dcm/$(ls dcm | head -n 1)" one/
check "one-file series" bash -c "'$VOXRIG' info one --json > one.json"
pycheck "one slice" 'import json; j = json.load(open("one.json")); assert j["grid"]["dims"] == [40, 32, 1] and j["type"] == "int16", j'

# A single .dcm file was "unknown volume extension": it reads as a series of its own, and its
# errors name it, not a temporary folder.
check "a single .dcm file" bash -c "'$VOXRIG' info \"dcm/$(ls dcm | head -n 1)\" --json > onefile.json"
pycheck "one slice from the file" 'import json; j = json.load(open("onefile.json")); assert j["grid"]["dims"] == [40, 32, 1] and j["format"] == "dicom", j'
head -c 3000 "dcm/$(ls dcm | head -n 1)" > cut.dcm
"$VOXRIG" info cut.dcm 2>cut.err; grep -q "cut.dcm" cut.err && ! grep -q "voxrig-dcm-" cut.err && ok || bad "a broken .dcm's error names a temporary folder: $(cat cut.err)"
# Debian's GDCM angiogram (multi-frame, no spatial positions) read as 4 slices 83 mm apart: its
# Frame Time in ms. It is refused, naming the reason, unless --spacing gives the spacing.
ANGIO=/usr/share/doc/libgdcm3.0/examples/00191113.dcm
if [[ -f $ANGIO ]]; then
  expect_error 3 "Frame Time (83 ms)" an.json -- "$VOXRIG" skeleton "$ANGIO" -o an.json --threshold 100
  check "the angiogram with --spacing" bash -c "'$VOXRIG' info '$ANGIO' --spacing 0.3,0.3,1 --json > an.json"
  pycheck "its spacing is the one given" 'import json; j = json.load(open("an.json")); assert j["grid"]["spacing"] == [0.3, 0.3, 1.0], j'
else
  bad "GDCM's example $ANGIO is missing (Debian's libgdcm3.0, pulled in by libinsighttoolkit5-dev)"
fi

# Broken series.
$MK dicom ct.npy gap --missing 5
expect_error 3 "missing" sk3.json -- "$VOXRIG" skeleton gap -o sk3.json --threshold 226
$MK dicom ct.npy mixed --mixed 3
expect_error 3 "mixed slice sizes" sk4.json -- "$VOXRIG" skeleton mixed -o sk4.json
cp -r dcm trunc && victim="trunc/$(ls trunc | head -n 1)" && head -c 3000 "$victim" >cut && mv cut "$victim"
expect_error 3 "truncated" tr.json -- "$VOXRIG" skeleton trunc -o tr.json --threshold 226
mkdir -p empty && echo "not an image" >empty/readme.txt
expect_error 3 "no DICOM image" sk5.json -- "$VOXRIG" skeleton empty -o sk5.json

# ---- TIFF stacks ------------------------------------------------------------------------------
$MK tiff-multi ct.npy ct.tif
check "multi-page TIFF" bash -c "'$VOXRIG' info ct.tif --spacing 0.5,0.5,2 --json > tinfo.json"
pycheck "TIFF dims and --spacing" '
import json; j = json.load(open("tinfo.json"))
assert j["grid"]["dims"] == [40, 32, 12] and j["grid"]["spacing"] == [0.5, 0.5, 2.0] and j["format"] == "tiff", j
'
$MK tiff-folder ct.npy tifs
check "TIFF folder" "$VOXRIG" convert tifs -o tifs.raw -q
pycheck "TIFF folder voxels in slice order" '
import numpy as np
v = np.load("ct.npy"); r = np.fromfile("tifs.raw", np.int16).reshape(v.shape); assert (r == v).all()
'
$MK tiff-folder ct.npy tifmix --mixed 4
expect_error 3 "different sizes" tm.json -- "$VOXRIG" skeleton tifmix -o tm.json
head -c 20000 ct.tif >cut.tif
expect_error 3 "truncated TIFF" cut.json -- "$VOXRIG" skeleton cut.tif -o cut.json
cp -r tifs tifcut && head -c 1500 tifcut/slice_005.tif >cut && mv cut tifcut/slice_005.tif
expect_error 3 "slice_005" tc.json -- "$VOXRIG" skeleton tifcut -o tc.json   # one line: libtiff's warnings silenced
head -c 348 /dev/zero >zeros.nii
expect_error 3 "nifti" z.json -- "$VOXRIG" skeleton zeros.nii -o z.json     # ITK's multi-line warning silenced
$MK tiff-rgb rgb.tif
expect_error 3 "components" rgb.json -- "$VOXRIG" skeleton rgb.tif -o rgb.json

# ---- raw samples under any name ------------------------------------------------------------
cp ct.raw ct.bin
check "raw with --dims/--type, any extension" "$VOXRIG" skeleton ct.bin --dims 40,32,12 --type int16 --spacing 0.957,0.957,1.5 --threshold 226 -o bin.json -q
expect_error 2 "--dims" bin2.json -- "$VOXRIG" skeleton ct.raw -o bin2.json
expect_error 2 "spacing" bin3.json -- "$VOXRIG" skeleton ct.bin --dims 40,32,12 --type int16 --spacing 0,1,1 -o bin3.json

# ---- bad values and geometry ------------------------------------------------------------------
$MK nrrd-float nan.nrrd --nan 3
expect_error 3 "3 voxel(s) hold NaN" nan.json -- "$VOXRIG" skeleton nan.nrrd -o nan.json
check "--threshold makes NaN background" "$VOXRIG" skeleton nan.nrrd --threshold 0.5 -o nan.json -q
$MK nrrd-spacing sp0.nrrd 0
expect_error 3 "spacing" sp0.json -- "$VOXRIG" skeleton sp0.nrrd -o sp0.json
$MK nrrd-spacing spn.nrrd -1.5
expect_error 3 "spacing" spn.json -- "$VOXRIG" skeleton spn.nrrd -o spn.json
$MK nrrd-4d four.nrrd
expect_error 3 "4 dimensions" four.json -- "$VOXRIG" skeleton four.nrrd -o four.json
"$VOXRIG" convert ct.nii.gz -o ctu.nrrd -q
expect_error 3 "labels from -1000" lab2.json -- "$VOXRIG" skeleton ctu.nrrd --label 5 -o lab2.json

# ---- metrics ------------------------------------------------------------------------------
# Euclidean DT in mm against SciPy on the padded volume.
check "distance --metric euclidean" "$VOXRIG" distance ct.nii.gz --threshold 226 --metric euclidean -o edt.nii.gz --json -q
"$VOXRIG" convert edt.nii.gz -o edt.raw -q
"$VOXRIG" info edt.nii.gz --json >einfo.json
pycheck "EDT equals SciPy distance_transform_edt with sampling=spacing (padded)" '
import json, numpy as np
from scipy import ndimage
v = np.load("ct.npy") >= 226
j = json.load(open("einfo.json")); assert j["type"] == "float32", j
sp = j["grid"]["spacing"]
e = np.fromfile("edt.raw", np.float32).reshape(v.shape)
ref = ndimage.distance_transform_edt(np.pad(v, 1), sampling=(sp[2], sp[1], sp[0]))[1:-1, 1:-1, 1:-1]
assert np.abs(e - ref).max() < 1e-4, np.abs(e - ref).max()
'
check "skeleton --metric euclidean --json" bash -c "'$VOXRIG' skeleton ct.nii.gz --threshold 226 --metric euclidean --lossless -o etree.json --json -q > esk.json"
pycheck "euclidean summary and tree file say metric and dt_unit" '
import json
s = json.load(open("esk.json")); t = json.load(open("etree.json"))
assert s["metric"] == "euclidean" and s["dt_unit"] == "mm", s
assert t["metric"] == "euclidean" and t["dt_unit"] == "mm" and all(len(n["world"]) == 3 for n in t["nodes"]), t["metric"]
assert abs(s["thinness"] - 2 / 3 * min(t["grid"]["spacing"])) < 1e-12, s["thinness"]
'
check "reconstruct a Euclidean tree" "$VOXRIG" reconstruct etree.json -o erec.nrrd -q
check "chamfer (anisotropic) lossless" "$VOXRIG" skeleton ct.nii.gz --threshold 226 --lossless -o ctree.json --json -q
check "reconstruct the anisotropic chamfer tree" "$VOXRIG" reconstruct ctree.json -o crec.nrrd -q
pycheck "both lossless regrowths equal the object" '
import numpy as np, subprocess, json, sys
v = np.load("ct.npy") >= 226
for f in ("erec.nrrd", "crec.nrrd"):
    raw = f.replace(".nrrd", ".raw")
    subprocess.run([sys.argv[1], "convert", f, "-o", raw, "-q"], check=True)
    r = np.fromfile(raw, np.uint8).reshape(v.shape).astype(bool)
    assert (r == v).all(), (f, int((r != v).sum()))
t = json.load(open("ctree.json"))
assert t["metric"] == "chamfer" and t["dt_unit"] == "chamfer" and len(t["chamfer_weights"]) == 7, t["metric"]
' "$VOXRIG"
expect_error 2 "outside" big.json -- "$VOXRIG" skeleton ct.nii.gz --threshold 226 --metric euclidean --thinness 5 -o big.json
expect_error 2 "Euclidean" eb.nrrd -- "$VOXRIG" reconstruct etree.json -o eb.nrrd --ball chamfer
expect_error 2 "metric" m.json -- "$VOXRIG" skeleton ct.nii.gz --metric manhattan -o m.json

# ---- grey values ------------------------------------------------------------------------------
check "grey regrowth at rest" "$VOXRIG" reconstruct etree.json --values ct.nii.gz --background -1024 -o grey.nii.gz -q
"$VOXRIG" convert grey.nii.gz -o grey.raw -q
pycheck "identity inverse mapping reproduces the CT on the object" '
import numpy as np
v = np.load("ct.npy"); g = np.fromfile("grey.raw", np.int16).reshape(v.shape); o = v >= 226
assert (g[o] == v[o]).all() and (g[~o] == -1024).all()
'
expect_error 3 "grid" bad.nii.gz -- "$VOXRIG" reconstruct etree.json --values nan.nrrd -o bad.nii.gz
$MK tiff-multi ct.npy other.tif
expect_error 3 "spacing or origin" bad2.nii.gz -- "$VOXRIG" reconstruct etree.json --values other.tif -o bad2.nii.gz
expect_error 2 "--values" bad3.nii.gz -- "$VOXRIG" reconstruct etree.json --forward -o bad3.nii.gz
cat >anim.json <<'JSON'
{"format": "voxrig-animation", "version": 1, "fps": 2,
 "keyframes": [{"time": 0, "pose": {}}, {"time": 0.5, "pose": {"rotations": [{"joint": "root", "axis": [0, 0, 1], "angle": 5}]}}]}
JSON
for fmt in vdb nii; do
  check "grey frames as $fmt" "$VOXRIG" animate ct.nii.gz --anim anim.json --values forward --threshold 226 -o frames_$fmt --format $fmt -q
done
pycheck "two grey frames each" 'import os; assert sorted(os.listdir("frames_vdb")) == ["frame_0001.vdb", "frame_0002.vdb"] and len(os.listdir("frames_nii")) == 2'
expect_error 2 "--rest" fr.json -- "$VOXRIG" animate etree.json --anim anim.json --values inverse -o frames_x

# A VDB written by another program (pyopenvdb, as Houdini or Blender write them): no voxrig
# metadata, voxels away from the index origin, a 0.5 mm voxel size, a grid not named density,
# one constant tile and scattered values. voxrig reads the active bounding box.
$PY - <<'PYEOF' || bad "pyopenvdb could not write the test file"
import pyopenvdb as vdb
g = vdb.FloatGrid()
g.name = "smoke"
g.transform = vdb.createLinearTransform(voxelSize=0.5)
g.fill((10, 20, 30), (17, 27, 37), 2.5)         # one 8^3 tile, active
acc = g.getAccessor()
acc.setValueOn((40, 20, 30), 7.0)               # the box's far corner in x
acc.setValueOn((10, 35, 45), 1.0)
vdb.write("other.vdb", grids=[g])
PYEOF
json_cmd other.json 'j["grid"]["dims"] == [31, 16, 16] and j["grid"]["spacing"] == [0.5, 0.5, 0.5] and j["grid"]["origin"] == [5.0, 10.0, 15.0] and j["max"] == 7.0 and j["object_voxels"] == 514' \
  "$VOXRIG" info other.vdb --json
check "a VDB from another program skeletonises" "$VOXRIG" skeleton other.vdb --threshold 1 -o other_tree.json -q

echo "scans: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
