#!/usr/bin/env bash
# voxrig rig through the real binary: the insect's and the capsule figure's rigs, the rig file
# read by joints, pose, reconstruct, export (BVH and glb exactly the rig's bones) and simulate, and
# Debian's real scans (scripts/setup.sh --test fetches them): at most 60 joints, the regrowth with
# the object's pieces, Dice at least the plain skeleton's at the same thinness.
set -u
VOXRIG=${1:?usage: test_rig_cli.sh path/to/voxrig}
HERE=$(cd "$(dirname "$0")" && pwd)
DATA="$HERE/../data/debian"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
# shellcheck source=../testlib.sh
source "$HERE/../testlib.sh"
cd "$T" || exit 1

# ---- The insect: one chain per leg and antenna, at most 40 joints, one piece -----------------
"$VOXRIG" generate insect -o insect.nrrd -q
json_cmd rig.out 'j["joints"] <= 40 and j["bones"] == j["joints"] - 1 and j["bridges"] > 0' "$VOXRIG" rig insect.nrrd -o rig.json --json -q
json_cmd joints.out '
len(j["joints"]) <= 40 and sum(x["kind"] == "end" for x in j["joints"]) == 8 and
all(all(k in x for k in ("name", "kind", "parent", "position", "world", "radius", "limits")) for x in j["joints"]) and
j["joints"][0]["name"] == "root" and len({x["name"] for x in j["joints"]}) == len(j["joints"])' "$VOXRIG" joints rig.json --json
json_check rig.out 'j["denoised"] is False and j["denoise_votes"] == 0 and j["surface_noise"]["one_voxel_share"] < 0.2 and "one_voxel_per_100_faces" in j["surface_noise"]'
expect_error 2 "--denoise must be auto, on or off" rig_bad.json -- "$VOXRIG" rig insect.nrrd --denoise maybe -o rig_bad.json -q
check "rig regrows" "$VOXRIG" reconstruct rig.json -o rig.nrrd -q
json_cmd cmp.out 'j["object_pieces"] == 1 and j["rebuilt_pieces"] == 1 and j["extra"] == 0' "$VOXRIG" compare insect.nrrd rig.nrrd --json
# The same names from run to run.
"$VOXRIG" rig insect.nrrd -o rig2.json -q
check "a rig is the same from run to run" cmp -s rig.json rig2.json

# A knee turned by place: still one piece.
$PY - "$T/joints.out" <<'PY' >knee.json
import json, sys
j = json.load(open(sys.argv[1]))["joints"]
bend = next(x for x in j if x["kind"] == "bend" and x["radius"] >= 6)
print(json.dumps({"format": "voxrig-pose", "rotations": [{"at": bend["world"], "axis": [1, 0, 0], "angle": 60}]}))
PY
check "pose by place" "$VOXRIG" pose rig.json --pose knee.json -o posed.json -q
check "posed regrowth" "$VOXRIG" reconstruct posed.json -o posed.nrrd -q
json_cmd cmp2.out 'j["rebuilt_pieces"] == 1' "$VOXRIG" compare insect.nrrd posed.nrrd --json

# Export: exactly the rig's bones, by name.
check "BVH of the rig" "$VOXRIG" export rig.json -o rig.bvh -q
pycheck "the BVH holds exactly the rig's joints" "
import json, re
names = [x['name'] for x in json.load(open('joints.out'))['joints']]
bvh = re.findall(r'^\s*(?:ROOT|JOINT)\s+(\S+)', open('rig.bvh').read(), re.M)
assert bvh == names or sorted(bvh) == sorted(names), (bvh[:5], names[:5])
"
check "glb of the rig" "$VOXRIG" export rig.json -o rig.glb -q

# Physics on the rig: ground and limb contacts.
json_cmd sim.out 'j["collisions"] and j["contacts"] > 0' "$VOXRIG" simulate rig.json --frames 12 -o sim.json --json -q
check "the simulation animates the rig" "$VOXRIG" animate rig.json --anim sim.json -o frames --format nrrd -q

# ---- The capsule figure: few joints, one piece --------------------------------------------------
"$VOXRIG" generate figure -o figure.nrrd -q
json_cmd fig.out 'j["joints"] <= 30' "$VOXRIG" rig figure.nrrd -o figure_rig.json --json -q
json_cmd fig4.out 'j["bones"] <= 4' "$VOXRIG" rig figure.nrrd --bones 4 -o figure4.json --json -q

# ---- Debian's real scans --------------------------------------------------------------------------
CT=(--dims 256,256,108 --type int16 --spacing 0.9570312,0.9570312,1.5 --threshold 226)
MR=(--dims 128,128,84 --type uint8 --header-bytes 62 --threshold 60)
scan() {  # NAME FILE FLAGS...
  local name=$1 file=$2
  shift 2
  if [[ ! -f $file ]]; then bad "missing $file: run scripts/setup.sh --test"; return; fi
  "$VOXRIG" convert "$file" "$@" -o "${name}_object.nrrd" -q
  json_cmd "$name.rig" 'j["joints"] <= 60' "$VOXRIG" rig "$file" "$@" -o "${name}_rig.json" --json -q
  "$VOXRIG" skeleton "$file" "$@" -o "${name}_plain.json" -q
  "$VOXRIG" reconstruct "${name}_rig.json" -o "${name}_rig.nrrd" -q
  "$VOXRIG" reconstruct "${name}_plain.json" -o "${name}_plain.nrrd" -q
  "$VOXRIG" compare "${name}_object.nrrd" "${name}_plain.nrrd" --json >"$name.plain.cmp"
  json_cmd "$name.rig.cmp" "j['rebuilt_pieces'] == j['object_pieces'] and j['dice'] >= json.load(open('$name.plain.cmp'))['dice']" \
    "$VOXRIG" compare "${name}_object.nrrd" "${name}_rig.nrrd" --json
}
scan skull "$DATA/cranium/matrix.dat" "${CT[@]}"
scan mri "$DATA/brainsmall.den" "${MR[@]}"
scan t1 "$DATA/t1/KmeansTest_T1UCharRaw.nii.gz" --threshold 100
scan brain "$DATA/t1/KmeansTest_T1RawSkullStrip.nii.gz"

echo "rig_cli: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
