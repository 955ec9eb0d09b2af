#!/usr/bin/env bash
# Real clients: Blender (headless) imports what 'voxrig demo' writes - the VDB frame sequence,
# rig.bvh and rig.glb - and sees the right frame and bone counts and the folded leg's rotation;
# an animation keyframed in Blender and exported as glb drives 'voxrig animate'; the Khronos
# validator finds no error in the glb files.
set -u
VOXRIG=${1:?usage: test_blender.sh path/to/voxrig}
HERE=$(cd "$(dirname "$0")" && pwd)
PY=/usr/bin/python3
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*" >&2; }
command -v blender >/dev/null || { echo "FAIL: blender is not installed (scripts/setup.sh --test installs it)" >&2; exit 1; }
[[ -d $HERE/../tools/node_modules/gltf-validator ]] || { echo "FAIL: gltf-validator missing (scripts/setup.sh --test)" >&2; exit 1; }
cd "$T" || exit 1

"$VOXRIG" demo -o demo --json -q >demo.json || { echo "FAIL: demo" >&2; exit 1; }
bone=$($PY -c "import json; print(json.load(open('demo.json'))['animation']['bone'])")
joints=$("$VOXRIG" export demo/insect_tree.json --anim demo/fold_animation.json -o check.bvh --json -q | $PY -c "import json,sys; print(json.load(sys.stdin)['joints'])")

blender -b --factory-startup --python-exit-code 1 --python "$HERE/check_rig.py" -- \
  --vdb-dir demo/fold --bvh demo/rig.bvh --glb demo/rig.glb --bone "$bone" --frame 24 \
  --edit-glb "$T/edited.glb" --edit-angle 45 --edit-frames 10 >blender.log 2>&1 || { cat blender.log >&2; bad "blender run"; }
grep '^RESULT ' blender.log | sed 's/^RESULT //' >result.json
$PY - "$joints" <<'PYEOF' && ok || bad "blender saw something else: $(cat result.json)"
import json, sys
joints = int(sys.argv[1])
r = json.load(open("result.json"))
v = r["vdb"]
assert v["files"] == 24 and v["is_sequence"] and v["frame_duration"] == 24 and "density" in v["grids"], v
for k in ("bvh", "glb"):
    x = r[k]
    assert x["bones"] == joints, (k, x["bones"], joints)
    assert x["frames"] == 24, (k, x)
    rot = x["rotation"]
    # The demo turns the leg by -60 degrees about +x: 60 degrees about -x in Blender's world.
    assert abs(rot["angle"] - 60) < 0.01, (k, rot)
    assert rot["axis"][0] < -0.9999, (k, rot)
assert r["edited"]["frames"] == 10 and r["edited"]["bones"] == joints, r["edited"]
PYEOF

# The animation keyframed in Blender drives the volume.
"$VOXRIG" animate demo/insect_tree.json --anim edited.glb -o edited --format nrrd --json -q >anim.json && ok || bad "animate edited.glb"
$PY -c "import json; j=json.load(open('anim.json')); raise SystemExit(0 if j['frames']==10 else 1)" && ok || bad "edited.glb frames: $(cat anim.json)"
"$VOXRIG" compare demo/insect_rest.nrrd edited/frame_0001.nrrd --json -q >c1.json
"$VOXRIG" compare demo/insect_rest.nrrd edited/frame_0010.nrrd --json -q >c10.json
$PY -c "import json; a=json.load(open('c1.json')); b=json.load(open('c10.json')); raise SystemExit(0 if a['missing']+a['extra']==0 and b['missing']>300 and b['extra']>300 else 1)" \
  && ok || bad "the Blender edit did not move the leg: $(cat c1.json c10.json)"
# ... by the angle set there: 45 degrees about x at the last frame.
"$VOXRIG" export demo/insect_tree.json --anim edited.glb -o back.bvh -q && ok || bad "export edited.glb"
$PY - "$bone" <<'PYEOF' && ok || bad "edited rotation is not 45 degrees"
import math, sys
import numpy as np
bone = sys.argv[1]
toks = open("back.bvh").read().split()
# Column of the bone's rotation channels in MOTION order.
col, names, i = 0, [], 0
while toks[i] != "MOTION":
    if toks[i] in ("ROOT", "JOINT"):
        names.append(toks[i + 1])
    if toks[i] == "CHANNELS":
        n = int(toks[i + 1])
        if names[-1] == bone:
            start = col + (n - 3)
        col += n
    i += 1
frames = int(toks[i + 2])
last = [float(x) for x in toks[-col:]]
z, x, y = (math.radians(a) for a in last[start:start + 3])
Rz = np.array([[math.cos(z), -math.sin(z), 0], [math.sin(z), math.cos(z), 0], [0, 0, 1]])
Rx = np.array([[1, 0, 0], [0, math.cos(x), -math.sin(x)], [0, math.sin(x), math.cos(x)]])
Ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
R = Rz @ Rx @ Ry
angle = math.degrees(math.acos(max(-1, min(1, (np.trace(R) - 1) / 2))))
assert frames == 10 and abs(angle - 45) < 0.05, (frames, angle)
PYEOF

# A clip of another skeleton as glb: voxrig's walk (Mixamo names) through Blender's BVH import
# and glTF export (its own rest orientations, metres) retargets onto the figure's humanoid rig by
# the Mixamo names, and regrows the frames the BVH itself gives.
"$VOXRIG" generate figure -o figure.nrrd -q && "$VOXRIG" generate walk -o walk.bvh -q \
  && "$VOXRIG" rig figure.nrrd --template humanoid --thinness 2 -o figure_rig.json -q || bad "figure, walk or rig"
blender -b --factory-startup --python-exit-code 1 --python "$HERE/bvh_to_glb.py" -- walk.bvh walk.glb >b2g.log 2>&1 \
  && ok || { tail -20 b2g.log >&2; bad "Blender: walk.bvh to walk.glb"; }
"$VOXRIG" animate figure_rig.json --anim walk.glb -o wg --format nrrd --json -q >wg.json \
  && "$VOXRIG" animate figure_rig.json --anim walk.bvh -o wb --format nrrd -q && ok || bad "animate the glb and the BVH walk"
$PY -c "import json; r=json.load(open('wg.json'))['retarget']; raise SystemExit(0 if r['map']=='mixamo' and len(r['mapped'])>=20 else 1)" \
  && ok || bad "the glb walk was not retargeted by the Mixamo names: $(cat wg.json)"
for f in 0005 0020 0040; do
  "$VOXRIG" compare wg/frame_$f.nrrd wb/frame_$f.nrrd --json -q >cmpw.json
  $PY -c "import json; raise SystemExit(0 if json.load(open('cmpw.json'))['dice']>=0.99 else 1)" \
    && ok || bad "frame $f of the glb walk differs from the BVH's: $(cat cmpw.json)"
done

# Khronos validator: no errors and no warnings, each file on its own.
"$VOXRIG" export demo/insect_tree.json -o rest.glb -q || bad "export rest.glb"
for g in demo/rig.glb rest.glb; do
  node "$HERE/../tools/validate_gltf.js" --no-warnings "$g" >val.log 2>&1 && ok || { cat val.log >&2; bad "validator: $g"; }
done

echo "blender: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
