#!/usr/bin/env bash
# The Blender add-on, end to end in Debian's headless Blender: `voxrig blender-addon` writes the
# zip, Blender installs and enables it, check_addon.py imports the insect and a grey scan, poses
# them (by hand, keyframes, IK), regrows, exports the pose, bakes 5 frames, imports the bake with
# Blender's VDB-sequence import and renders it in Cycles and EEVEE. Here the files it wrote are compared
# with the CLI's: the rig, the rest volume and the posed volume byte for byte, the grey grid value
# for value.
set -u
VOXRIG=${1:?usage: test_addon.sh path/to/voxrig}
HERE=$(cd "$(dirname "$0")" && pwd)
BUILD=$(cd "$(dirname "$VOXRIG")" && pwd)
source "$HERE/../testlib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
command -v blender >/dev/null || { echo "FAIL: blender is not installed (scripts/setup.sh --test installs it)" >&2; exit 1; }
# EEVEE needs an OpenGL context: Xvfb and Mesa's software renderer give it one.
command -v xvfb-run >/dev/null || { echo "FAIL: xvfb-run is not installed (scripts/setup.sh --test installs xvfb)" >&2; exit 1; }
cd "$T" || exit 1

"$VOXRIG" blender-addon -o voxrig_blender.zip --json >addon.json && ok || bad "blender-addon"
$PY -c "import json,zipfile; j=json.load(open('addon.json')); z=zipfile.ZipFile('voxrig_blender.zip'); \
assert sorted(z.namelist())==sorted(j['files']) and 'voxrig_blender/__init__.py' in j['files'], (z.namelist(), j); \
assert j['module_dir'] and open(j['module_dir']+'/voxrig/__init__.py')" && ok || bad "the zip's files: $(cat addon.json)"
"$VOXRIG" blender-addon -o again.zip -q && cmp -s voxrig_blender.zip again.zip && ok || bad "the zip is not the same bytes twice"
# Blender 4.2+ installs the zip as an extension: its manifest holds to the documented schema.
$PY "$HERE/check_manifest.py" voxrig_blender.zip && ok || bad "blender_manifest.toml"

"$VOXRIG" generate insect -o insect.nrrd -q || exit 1
"$VOXRIG" generate figure -o figure.nrrd -q || exit 1
# A grey scan: the insect's voxels hold 100 + x, the background 0 (threshold 50).
PYTHONPATH="$BUILD/python" $PY -c "
import numpy as np, voxrig
m = voxrig.read('insect.nrrd').array
x = np.arange(m.shape[2], dtype=np.float32)[None, None, :]
voxrig.write('grey.nrrd', (m > 0) * (100.0 + x), spacing=(1.0, 1.0, 1.0))" || { echo "FAIL: grey scan" >&2; exit 1; }

mkdir out
HOME="$T/home" xvfb-run -a -s "-screen 0 640x480x24" blender -b --factory-startup --python-exit-code 1 --python "$HERE/check_addon.py" -- \
  --zip "$T/voxrig_blender.zip" --scan "$T/insect.nrrd" --grey "$T/grey.nrrd:50" --figure "$T/figure.nrrd" --out "$T/out" >blender.log 2>&1 \
  && ok || { grep -v '^Fra:' blender.log | tail -40 >&2; bad "the add-on in Blender"; }
grep '^RESULT ' blender.log | sed 's/^RESULT //' >result.json
[[ -s result.json ]] || { echo "FAIL: no result from Blender" >&2; exit 1; }
field() { $PY -c "import json,sys; print(json.load(open('result.json'))[sys.argv[1]])" "$1"; }

# The armature is the rig: the joints `voxrig joints` lists, by name, at their places.
"$VOXRIG" rig insect.nrrd -o rig.json -q && ok || bad "voxrig rig"
"$VOXRIG" joints rig.json --json -q >joints.json
$PY - <<'PYEOF' && ok || bad "the armature is not the rig's joints"
import json
r = json.load(open("result.json"))
joints = json.load(open("joints.json"))["joints"]
assert sorted(r["bones"]) == sorted(j["name"] for j in joints), (r["bones"], [j["name"] for j in joints])
for j in joints:
    if j["parent"] is not None:
        t = r["bone_tails"][j["name"]]
        assert max(abs(a - b) for a, b in zip(t, j["world"])) < 1e-4, (j["name"], t, j["world"])
PYEOF
cmp -s rig.json "$(field rig_file)" && ok || bad "the add-on's rig differs from voxrig rig's"

# The rest volume and the posed one are the CLI's, byte for byte (regrow() = pose + reconstruct).
"$VOXRIG" reconstruct rig.json -o cli_rest.vdb -q && cmp -s cli_rest.vdb out/rest.vdb && ok || bad "rest volume differs from voxrig reconstruct's"
"$VOXRIG" pose rig.json --pose out/pose.json -o posed.json -q && "$VOXRIG" reconstruct posed.json -o cli_posed.vdb -q \
  && ok || bad "voxrig pose/reconstruct of the exported pose"
"$VOXRIG" compare cli_posed.vdb out/regrow.vdb --json -q >cmp.json
$PY -c "import json; c=json.load(open('cmp.json')); raise SystemExit(0 if c['missing']==0 and c['extra']==0 and c['object']>1000 else 1)" \
  && ok || bad "regrow() differs from voxrig pose + reconstruct: $(cat cmp.json)"
cmp -s cli_posed.vdb out/regrow.vdb && ok || bad "regrow()'s VDB is not the bytes voxrig reconstruct -o x.vdb writes"
"$VOXRIG" compare cli_rest.vdb cli_posed.vdb --json -q >moved.json
$PY -c "import json; c=json.load(open('moved.json')); raise SystemExit(0 if c['missing']>300 and c['extra']>300 else 1)" \
  && ok || bad "the turned bone did not move the volume: $(cat moved.json)"

# The grey scan: density = the regrown voxels, grey = voxrig reconstruct --values at exactly those.
"$VOXRIG" rig grey.nrrd --threshold 50 -o grey_rig.json -q && cmp -s grey_rig.json "$(field grey_rig_file)" \
  && ok || bad "the grey scan's rig differs from voxrig rig --threshold 50's"
"$VOXRIG" reconstruct grey_rig.json --values grey.nrrd -o cli_grey.nrrd -q && "$VOXRIG" reconstruct grey_rig.json -o cli_grey_mask.nrrd -q \
  && ok || bad "voxrig reconstruct --values"
PYTHONPATH="$BUILD/python" $PY - <<'PYEOF' && ok || bad "the grey grid is not voxrig reconstruct --values"
import numpy as np, pyopenvdb, voxrig
vals = voxrig.read("cli_grey.nrrd").array
mask = voxrig.read("cli_grey_mask.nrrd").array
grids = {g.name: g for g in pyopenvdb.readAll("out/grey.vdb")[0]}
assert sorted(grids) == ["density", "grey"], sorted(grids)
for name in ("density", "grey"):
    g = grids[name]
    assert g.activeVoxelCount() == int(np.count_nonzero(mask)), (name, g.activeVoxelCount(), int(np.count_nonzero(mask)))
dense = np.zeros(mask.shape[::-1], dtype=np.float32)  # x, y, z
grids["grey"].copyToArray(dense, ijk=(0, 0, 0))
got = dense.transpose(2, 1, 0)
assert np.array_equal(got[mask > 0], vals[mask > 0].astype(np.float32)), "values differ"
assert got[mask > 0].max() > 150, got[mask > 0].max()
PYEOF

# A template rig as a Rigify metarig (check_rigify.py): a Mixamo walk keyed onto it regrows frame
# 10 as `voxrig pose --anim walk.bvh --frame 9` + reconstruct does, and the pose of Rigify's
# generated rig (an FK forearm turned) exports to the same voxels again.
"$VOXRIG" generate walk -o walk.bvh -q || exit 1
PYTHONPATH="$HERE/../rig" $PY -c "
import json, characters
json.dump(characters.build('wolf', voxel=10.0)[0], open('wolf.json', 'w'))" && "$VOXRIG" model wolf.json -o wolf.nrrd -q \
  || { echo "FAIL: the wolf" >&2; exit 1; }
mkdir rigify
HOME="$T/home3" blender -b --factory-startup --python-exit-code 1 --python "$HERE/check_rigify.py" -- \
  --zip "$T/voxrig_blender.zip" --figure "$T/figure.nrrd" --walk "$T/walk.bvh" --quadruped "$T/wolf.nrrd" --out "$T/rigify" >rigify.log 2>&1 \
  && ok || { grep -v '^Fra:' rigify.log | grep -v '^voxrig: .RIG-' | tail -30 >&2; bad "the Rigify metarig in Blender"; }
grep '^RESULT ' rigify.log | sed 's/^RESULT //' >rigify.json
"$VOXRIG" pose rigify/rig.json --anim walk.bvh --frame 9 -o walk9.json -q && "$VOXRIG" reconstruct walk9.json -o walk9.vdb -q \
  && cmp -s walk9.vdb rigify/walk_0010.vdb && ok || bad "the walk keyed in Blender differs from voxrig pose --anim at frame 9"
"$VOXRIG" pose rigify/rig.json --pose rigify/fk_pose.json -o fk.json -q && "$VOXRIG" reconstruct fk.json -o fk.vdb -q \
  && cmp -s fk.vdb rigify/fk.vdb && ok || bad "the generated rig's pose, exported, regrows other voxels than Blender shows"

# Scientific volumes (check_scientific.py): the grey scan's transfer function, previews, the cut
# plane's renders, a label map with its own colour table, and the refusals. Here: the preview is
# the full regrowth at every 2nd and 4th voxel, the full one is the CLI's, and the labels are
# `voxrig reconstruct --values --labels`' at rest and posed, hidden and recoloured as asked.
PYTHONPATH="$BUILD/python" $PY -c "
import numpy as np, voxrig
m = voxrig.read('insect.nrrd').array
lab = ((m > 0) * (1 + np.minimum(3, np.arange(m.shape[2])[None, None, :] // 32))).astype(np.uint16)
voxrig.write('labels.nrrd', lab, spacing=(1.0, 1.0, 1.0))
rng = np.random.default_rng(1)  # about 100,000 distinct values: a grey scan, not labels
voxrig.write('many.nrrd', rng.integers(0, 100000, m.shape).astype(np.int32), spacing=(1.0, 1.0, 1.0))" \
  || { echo "FAIL: label maps" >&2; exit 1; }
printf '# ITK-SNAP Label Description File\n    0     0    0    0        0  0  0    "Clear Label"\n    2   255    0    0        1  1  1    "thorax"\n' >labels.txt
mkdir sci
HOME="$T/home4" xvfb-run -a -s "-screen 0 640x480x24" blender -b --factory-startup --python-exit-code 1 --python "$HERE/check_scientific.py" -- \
  --zip "$T/voxrig_blender.zip" --grey "$T/grey.nrrd:50" --labels "$T/labels.nrrd" --many "$T/many.nrrd" --out "$T/sci" >sci.log 2>&1 \
  && ok || { grep -v '^Fra:' sci.log | tail -30 >&2; bad "the add-on on scientific volumes"; }
grep '^RESULT ' sci.log | sed 's/^RESULT //' >sci.json
"$VOXRIG" pose sci/grey_rig.json --pose sci/grey_pose.json -o sci_grey_posed.json -q \
  && "$VOXRIG" reconstruct sci_grey_posed.json --values grey.nrrd -o sci_grey_values.nrrd -q \
  && "$VOXRIG" pose sci/labels_rig.json --pose sci/labels_pose.json -o sci_labels_posed.json -q \
  && "$VOXRIG" reconstruct sci/labels_rig.json --values labels.nrrd --labels -o sci_labels_rest.nrrd -q \
  && "$VOXRIG" reconstruct sci_labels_posed.json --values labels.nrrd --labels -o sci_labels_posed.nrrd -q \
  && ok || bad "voxrig pose/reconstruct of the scientific poses"
PYTHONPATH="$BUILD/python" $PY - <<'PYEOF' && ok || bad "previews, grey values or labels differ from the CLI's"
import json
import numpy as np, pyopenvdb, voxrig
r = json.load(open("sci.json"))
def grids(p):
    return {g.name: g for g in pyopenvdb.readAll(p)[0]}
def dense(g, shape):
    a = np.zeros(shape[::-1], dtype=np.float32)
    g.copyToArray(a, ijk=(0, 0, 0))
    return a.transpose(2, 1, 0)
grey = voxrig.read("sci_grey_values.nrrd").array
shape = grey.shape
full = grids("sci/grey_full.vdb")
F, Fd = dense(full["grey"], shape), dense(full["density"], shape) > 0
assert Fd.sum() > 1000 and np.array_equal(F[Fd], grey[Fd].astype(np.float32)), "the full regrowth's grey values"
assert not np.any(grey[~Fd]), "grey values outside the posed object"
for L, name in ((2, "grey_preview"), (4, "grey_preview4")):
    P = grids(f"sci/{name}.vdb")
    cs = tuple(-(-n // L) for n in shape)
    assert np.array_equal(dense(P["density"], cs) > 0, Fd[::L, ::L, ::L]), f"level {L}: the preview's voxels"
    assert np.array_equal(dense(P["grey"], cs), F[::L, ::L, ::L]), f"level {L}: the preview's values"
    assert abs(P["density"].transform.voxelSize()[0] - L * full["density"].transform.voxelSize()[0]) < 1e-9, "voxel size"
rest, posed = voxrig.read("sci_labels_rest.nrrd").array, voxrig.read("sci_labels_posed.nrrd").array
for name, ref in (("labels_rest", rest), ("labels_posed", posed)):
    G = grids(f"sci/{name}.vdb")
    assert sorted(G) == ["density", "label", "label_b", "label_g", "label_r"], sorted(G)
    lab, d = dense(G["label"], shape), dense(G["density"], shape) > 0
    assert np.array_equal(lab, ref.astype(np.float32)) and np.array_equal(d, ref > 0), f"{name}: the labels"
assert not np.array_equal(rest, posed), "the posed labels moved"
assert r["label_values"] == [1, 2, 3, 4] and r["label_names"][1] == "thorax" and r["label_colours"][1] == [1.0, 0.0, 0.0], r
H = grids("sci/labels_hidden.vdb")
assert np.array_equal(dense(H["density"], shape) > 0, (rest > 0) & (rest != 2)), "a hidden label's voxels are gone"
C = grids("sci/labels_recoloured.vdb")
g = dense(C["label_g"], shape)
assert np.all(g[rest == 1] == 1.0) and np.all(dense(C["label_r"], shape)[rest == 1] == 0.0), "label 1 recoloured green"
PYEOF

# The panel in a real window under Xvfb: the voxrig tab clicked with xdotool, a screenshot, and
# every text it draws within the default sidebar's width.
command -v xdotool >/dev/null || { echo "FAIL: xdotool is not installed (scripts/setup.sh --test installs it)" >&2; exit 1; }
mkdir panel
HOME="$T/home5" blender -b --factory-startup --python-exit-code 1 --python "$HERE/check_panel.py" -- --prepare \
  --zip "$T/voxrig_blender.zip" --scan "$T/grey.nrrd:50" --blend "$T/panel.blend" >panel_prep.log 2>&1 \
  && HOME="$T/home5" xvfb-run -a -s "-screen 0 1280x800x24" bash "$HERE/panel_clicks.sh" "$T/panel.blend" "$T/panel" \
  && ok || { tail -20 panel_prep.log panel/gui.log >&2; bad "the panel in a real window"; }
$PY - <<'PYEOF' && ok || bad "the panel's texts do not fit the default sidebar"
import json
from PIL import Image
p = json.load(open("panel/panel.json"))
wide = [t for t in p["texts"] if not t["fits"]]
assert not wide, (p["room"], wide)
texts = [t["text"] for t in p["texts"]]
assert "Thinness: auto" in texts and any(t.startswith("Scan: ") for t in texts) and any(t.startswith("Posed: ") for t in texts), texts
im = Image.open("panel/panel.png")
assert im.size[0] >= 1000 and len(set(im.convert("L").getdata())) > 20, im.size
PYEOF
[[ -n ${VOXRIG_KEEP_PANEL:-} ]] && cp panel/panel.png "$VOXRIG_KEEP_PANEL"

# An add-on that finds no voxrig module says where it looked and what to do, and Blender goes on.
"$VOXRIG" blender-addon -o nomodule.zip --no-module-dir -q && ok || bad "blender-addon --no-module-dir"
HOME="$T/home2" blender -b --factory-startup --python-exit-code 1 --python-expr "
import bpy, sys
bpy.ops.preferences.addon_install(filepath='$T/nomodule.zip', overwrite=True)
bpy.ops.preferences.addon_enable(module='voxrig_blender')
try:
    bpy.ops.voxrig.import_volume(filepath='$T/insect.nrrd')
    sys.exit(1)
except RuntimeError as e:
    msg = str(e)
    print('MESSAGE', msg)
    sys.exit(0 if 'voxrig Python module is not found' in msg and 'preferences' in msg else 1)
" >nomodule.log 2>&1 && ok || { tail -5 nomodule.log >&2; bad "no module: no clear report"; }

echo "blender add-on: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
