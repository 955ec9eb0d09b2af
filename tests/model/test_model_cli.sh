#!/usr/bin/env bash
# model, smooth and morph through the real binary: the --json contract, a model read back through
# the NRRD reader against numpy's capsule, smoothing a noisy box read back and counted with numpy,
# a ball-to-ellipsoid morph whose frames are read back and compared with numpy.
set -u
VOXRIG=${1:?usage: test_model_cli.sh path/to/voxrig}
source "$(dirname "$0")/../testlib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1

cat >capsule.json <<'JSON'
{"format": "voxrig-model", "version": 1, "units": "mm",
 "grid": {"dims": [40, 24, 20], "spacing": [0.5, 1, 1.5], "origin": [-3, 2, 0]},
 "nodes": [{"id": "a", "position": [2, 12, 15], "radius": 4}, {"id": "b", "position": [14, 12, 12], "radius": 4}],
 "edges": [["a", "b"]]}
JSON
json_cmd m.json 'j["command"] == "model" and j["nodes"] == 2 and j["edges"] == 1 and j["units"] == "mm" and j["components"] == 1 and j["object_voxels"] > 500 and j["grid"]["spacing"] == [0.5, 1.0, 1.5]' \
  "$VOXRIG" model capsule.json -o capsule.nrrd --json -q
check "model to raw for numpy" "$VOXRIG" convert capsule.nrrd -o capsule.raw -q
pycheck "the capsule is the voxels within 4 mm of its segment" '
import numpy as np
m = np.fromfile("capsule.raw", np.uint8).reshape(20, 24, 40)
z, y, x = np.indices(m.shape).astype(float)
P = np.stack([-3 + 0.5 * x, 2 + y, 1.5 * z], -1)
a, b = np.array([2, 12, 15.0]), np.array([14, 12, 12.0])
t = np.clip(((P - a) @ (b - a)) / ((b - a) @ (b - a)), 0, 1)
d2 = ((P - a - t[..., None] * (b - a)) ** 2).sum(-1)
want = d2 < 16
raise SystemExit(0 if (m.astype(bool) == want).all() else f"{(m.astype(bool) != want).sum()} voxels differ")'

# A box with specks around it and bumps on it.
$PY - <<'PY'
import numpy as np
rng = np.random.default_rng(1)
m = np.zeros((40, 40, 40), np.uint8)
m[10:30, 8:32, 12:28] = 1
for _ in range(40):  # specks, away from the box
    z, y, x = rng.integers(0, 40, 3)
    if not m[max(z-3,0):z+4, max(y-3,0):y+4, max(x-3,0):x+4].any():
        m[z, y, x] = 1
for _ in range(30):  # bumps on the top face
    y, x = rng.integers(9, 31), rng.integers(13, 27)
    m[30, y, x] = 1
hdr = b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 40 40 40\nencoding: raw\n\n"
open("noisy.nrrd", "wb").write(hdr + m.tobytes())
PY
json_cmd s.json 'j["command"] == "smooth" and j["components_before"] > 10 and j["components_after"] == 1 and j["voxels_before"] + j["added"] - j["removed"] == j["voxels_after"] and j["thinness"] == 1.0 and j["min_radius"] == 4.0 and j["fill"]' \
  "$VOXRIG" smooth noisy.nrrd -o smooth.nrrd --json -q
json_cmd n.json 'j["added"] == 0 and not j["fill"]' "$VOXRIG" smooth noisy.nrrd -o smooth_nofill.nrrd --no-fill --json -q
check "smooth to raw" "$VOXRIG" convert smooth.nrrd -o smooth.raw -q
pycheck "the smoothed box is within a voxel of the clean box" '
import numpy as np
from scipy import ndimage as nd
m = np.fromfile("smooth.raw", np.uint8).reshape(40, 40, 40).astype(bool)
clean = np.zeros((40, 40, 40), bool); clean[10:30, 8:32, 12:28] = True
cube = np.ones((3, 3, 3), bool)
ok = not (m & ~nd.binary_dilation(clean, cube)).any() and not (clean & ~nd.binary_dilation(m, cube)).any()
raise SystemExit(0 if ok else "more than a voxel apart")'
expect_error 3 "closes a cycle" out.nrrd -- "$VOXRIG" model <(echo '{"grid":{"dims":[8,8,8]},"nodes":[{"position":[1,1,1],"radius":1},{"position":[3,3,3],"radius":1}],"edges":[[0,1],[1,0]]}') -o out.nrrd

# Morph: a ball into an ellipsoid on one grid (in mm, offset: geometry travels to every frame).
$PY - <<'PY'
import numpy as np
z, y, x = np.indices((48, 48, 64)).astype(float)
ball = ((x - 32) ** 2 + (y - 24) ** 2 + (z - 24) ** 2 < 14 ** 2).astype(np.uint8)
ell = ((x - 32) ** 2 / 26 ** 2 + (y - 24) ** 2 / 10 ** 2 + (z - 24) ** 2 / 12 ** 2 < 1).astype(np.uint8)
h = (b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 64 48 48\nspace: left-posterior-superior\n"
     b"space directions: (0.5,0,0) (0,0.5,0) (0,0,0.5)\nspace origin: (10,0,-4)\nencoding: raw\n\n")
open("ball.nrrd", "wb").write(h + ball.tobytes())
open("ell.nrrd", "wb").write(h + ell.tobytes())
PY
json_cmd mo.json 'j["command"] == "morph" and j["frames"] == 6 and j["format"] == "nrrd" and j["lossless"] and j["first_frame_dice_to_a"] == 1.0 and j["last_frame_dice_to_b"] == 1.0 and min(j["successive_dice"]) >= j["dice_a_b"] and j["frame_components"] == [1] * 6 and len(j["frame_voxels"]) == 6' \
  "$VOXRIG" morph ball.nrrd ell.nrrd --frames 6 -o frames --lossless --json -q
check "six frames written" test -f frames/frame_0006.nrrd -a ! -e frames/frame_0007.nrrd
json_cmd c1.json 'j["dice"] == 1.0 and j["extra"] == 0 and j["missing"] == 0' "$VOXRIG" compare ball.nrrd frames/frame_0001.nrrd --json
json_cmd c6.json 'j["dice"] == 1.0 and j["extra"] == 0 and j["missing"] == 0' "$VOXRIG" compare ell.nrrd frames/frame_0006.nrrd --json
json_cmd i3.json 'j["grid"]["spacing"] == [0.5, 0.5, 0.5] and j["grid"]["origin"] == [10.0, 0.0, -4.0]' "$VOXRIG" info frames/frame_0003.nrrd --json
echo '{"format": "voxrig-correspondence", "pairs": [[0, 0]]}' >corr.json
json_cmd mc.json 'j["user_pairs"] == 1' "$VOXRIG" morph ball.nrrd ell.nrrd --frames 3 -o frames_c --correspondence corr.json --format vdb --json -q
check "vdb frames" test -f frames_c/frame_0003.vdb

# Simulate: the insect's legs under gravity, animated back into volumes.
check "insect" "$VOXRIG" generate insect -o insect.nrrd -q
check "insect tree" "$VOXRIG" skeleton insect.nrrd -o insect_tree.json -q
json_cmd sim.json 'j["command"] == "simulate" and j["frames"] == 20 and "root" in j["pinned"] and j["mass_g"] > 10 and j["energy_max"] <= j["energy_first"] + 1e-9 and j["energy_last"] < j["energy_first"]' \
  "$VOXRIG" simulate insect_tree.json --frames 20 -o sag.json --json -q
json_cmd anim.json 'j["frames"] == 20' "$VOXRIG" animate insect_tree.json --anim sag.json -o sag_frames --format nrrd --json -q
check "twenty sagging frames" test -f sag_frames/frame_0020.nrrd
json_cmd still_summary.json 'j["energy_last"] == 0 and j["energy_max"] == 0' "$VOXRIG" simulate insect_tree.json --frames 10 --gravity 0,0,0 -o still.json --json -q
json_cmd pin.json 'j["pinned"] == ["root"]' "$VOXRIG" simulate insect_tree.json --frames 5 --pin root --stiffness 0 --damping 0 -o limp.json --json -q

echo "model_cli: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
