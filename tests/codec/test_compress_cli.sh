#!/usr/bin/env bash
# compress / decompress through the real binary: the --json contract, exact lossless round trips
# (voxels by `compare`, geometry by re-coding the decompressed file to the same bytes), the tree
# a lossy file rebuilds against `voxrig skeleton`, and sizes against the anchors.
set -u
VOXRIG=${1:?usage: test_compress_cli.sh path/to/voxrig}
source "$(dirname "$0")/../testlib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1

check "generate insect" "$VOXRIG" generate insect -o insect.nrrd -q
check "generate trachea" "$VOXRIG" generate trachea -o trachea.nrrd -q
# An anisotropic, offset, rotated blob volume written by hand.
$PY - <<'PY'
import numpy as np
rng = np.random.default_rng(7)
z, y, x = np.indices((30, 36, 40))
m = ((x - 20) ** 2 / 120 + (y - 18) ** 2 / 80 + (z - 15) ** 2 / 60 < 1) | (rng.random((30, 36, 40)) < 0.01)
hdr = ("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 40 36 30\nspace: left-posterior-superior\n"
       "space directions: (0.6123724356957946,0.35355339059327373,0) (-0.28284271247461906,0.4898979485566356,0) (0,0,1.3)\n"
       "space origin: (-12.345678901234567,0.1,1e-7)\nencoding: raw\n\n")
open("blob.nrrd", "wb").write(hdr.encode() + m.astype(np.uint8).tobytes())
PY

# Smaller than every anchor; the blob's file also carries 15 doubles of geometry (120 bytes) that
# the raw-mask anchors (gzip, xz) do not.
for v in insect trachea blob; do
  slack=0
  [[ $v == blob ]] && slack=120
  json_cmd $v.c.json 'j["command"] == "compress" and j["lossless"] and j["bytes"] > 0 and j["payload"] in ("mask", "bits", "skeleton") and all(k in j["anchors"] for k in ("gzip9", "xz9", "nrrd_gzip", "vdb", "raw")) and j["bytes"] - '$slack' < min(j["anchors"][k] for k in ("gzip9", "xz9")) and j["bytes"] < min(j["anchors"][k] for k in ("nrrd_gzip", "vdb"))' \
    "$VOXRIG" compress $v.nrrd --lossless -o $v.vxs --json -q
  check "$v.vxs is the size --json states" $PY -c "import json,os,sys; sys.exit(os.path.getsize('$v.vxs') != json.load(open('$v.c.json'))['bytes'])"
  check "decompress $v" "$VOXRIG" decompress $v.vxs -o $v.back.nrrd -q
  json_cmd $v.cmp.json 'j["dice"] == 1.0 and j["missing"] == 0 and j["extra"] == 0' "$VOXRIG" compare $v.nrrd $v.back.nrrd --json
  # Geometry bit for bit: the decompressed file codes to the very same bytes.
  check "re-compress $v.back" "$VOXRIG" compress $v.back.nrrd --lossless -o $v.again.vxs -q
  check "$v: the decompressed volume has the same geometry and voxels" cmp -s $v.vxs $v.again.vxs
done

# Lossy: the skeleton at a thinness; decompressing to a tree gives `voxrig skeleton`'s tree.
json_cmd lossy.json 'not j["lossless"] and j["payload"] == "skeleton" and j["thinness"] == 1.5 and j["skeletal_voxels"] > 100' \
  "$VOXRIG" compress insect.nrrd --thinness 1.5 --alpha 0.8 -o lossy.vxs --json -q --no-anchors
check "decompress lossy to a tree" "$VOXRIG" decompress lossy.vxs -o lossy_tree.json -q
check "skeleton at the same parameters" "$VOXRIG" skeleton insect.nrrd --thinness 1.5 --alpha 0.8 -o skel_tree.json -q
check "the lossy file rebuilds the skeleton command's tree" cmp -s lossy_tree.json skel_tree.json
check "decompress lossy to a volume" "$VOXRIG" decompress lossy.vxs -o lossy.nrrd -q
check "reconstruct the same tree" "$VOXRIG" reconstruct skel_tree.json -o recon.nrrd -q
json_cmd lossy.cmp.json 'j["dice"] == 1.0' "$VOXRIG" compare recon.nrrd lossy.nrrd --json
json_cmd d.json 'j["command"] == "decompress" and j["version"] == 1 and j["payload"] == "skeleton" and j["rebuilt_voxels"] > 0' \
  "$VOXRIG" decompress lossy.vxs -o lossy2.nrrd --json -q
# The lossless file's tree is the lossless skeleton's.
check "decompress lossless to a tree" "$VOXRIG" decompress insect.vxs -o ll_tree.json -q
check "lossless skeleton" "$VOXRIG" skeleton insect.nrrd --lossless -o ll_skel.json -q
check "the lossless file rebuilds the lossless skeleton tree" cmp -s ll_tree.json ll_skel.json

# Bad input: one line, non-zero, nothing written.
head -c 100 insect.vxs >cut.vxs
expect_error 3 "truncated" out.nrrd -- "$VOXRIG" decompress cut.vxs -o out.nrrd
expect_error 2 "excludes" out.vxs -- "$VOXRIG" compress insect.nrrd --lossless --thinness 2 -o out.vxs

echo "compress_cli: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
