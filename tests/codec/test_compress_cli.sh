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
  json_cmd $v.c.json 'j["command"] == "compress" and j["lossless"] and j["bytes"] > 0 and j["payload"] in ("mask", "bits", "skeleton", "labels") and all(k in j["anchors"] for k in ("gzip9", "xz9", "nrrd_gzip", "vdb", "raw")) and j["bytes"] - '$slack' < min(j["anchors"][k] for k in ("gzip9", "xz9")) and j["bytes"] < min(j["anchors"][k] for k in ("nrrd_gzip", "vdb"))' \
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


# Label maps keep their labels: uint8, uint16 and uint32, label 0 present or absent, back voxel for
# voxel in their type; under 70 % of xz -9e of the raw voxels even at this small size.
$PY - <<'PY'
import numpy as np
rng = np.random.default_rng(11)
z, y, x = np.indices((34, 30, 38))
seeds = rng.random((24, 3)) * (34, 30, 38)
d = np.full(z.shape, np.inf); cell = np.zeros(z.shape, np.int64)
for i, s in enumerate(seeds):
    dd = (z - s[0]) ** 2 + (y - s[1]) ** 2 + (x - s[2]) ** 2
    m = dd < d; d[m] = dd[m]; cell[m] = i
def nrrd(name, a, t):
    h = (f"NRRD0004\ntype: {t}\ndimension: 3\nsizes: {a.shape[2]} {a.shape[1]} {a.shape[0]}\n"
         "space: left-posterior-superior\nspace directions: (0.8,0,0) (0,0.8,0) (0,0,2.5)\nspace origin: (3,-4,5)\n"
         "encoding: raw\nendian: little\n\n")
    open(name, "wb").write(h.encode() + a.tobytes())
ball = ((x - 19) / 17) ** 2 + ((y - 15) / 14) ** 2 + ((z - 17) / 16) ** 2 <= 1
nrrd("lab8.nrrd", np.where(ball, cell * 9 + 3, 0).astype(np.uint8), "uint8")            # 0 present
nrrd("lab16.nrrd", (cell * 1000 + 17).astype(np.uint16), "uint16")                         # no 0
nrrd("lab32.nrrd", np.where(ball, cell * 150000000 + 1, 0).astype(np.uint32), "uint32")   # 0 present, wide values
nrrd("lab32n.nrrd", (cell.astype(np.uint32) * 7 + 4000000000).astype(np.uint32), "uint32")  # no 0
PY
for v in lab8 lab16 lab32 lab32n; do
  json_cmd $v.c.json 'j["payload"] == "labels" and j["lossless"] and j["type"] in ("uint8", "uint16", "uint32")' \
    "$VOXRIG" compress $v.nrrd --lossless -o $v.vxs --json -q
  json_cmd $v.d.json 'j["payload"] == "labels" and j["version"] == 2 and j["type"] == json.load(open("'$v'.c.json"))["type"]' \
    "$VOXRIG" decompress $v.vxs -o $v.back.nrrd --json -q
  pycheck "$v: labels back voxel for voxel, in their type, on their grid" "
import sys, gzip, lzma, os, re, numpy as np
T = {'uint8': np.uint8, 'unsigned char': np.uint8, 'uint16': np.uint16, 'unsigned short': np.uint16,
     'uint32': np.uint32, 'unsigned int': np.uint32}
def rd(f):
    b = open(f, 'rb').read(); h, _, d = b.partition(b'\\n\\n'); h = h.decode()
    ty = T[re.search(r'type: *(.*)', h).group(1).strip()]
    sp = [float(x) for x in re.findall(r'[-0-9.e]+', re.search(r'space directions:(.*)', h).group(1))]
    org = [float(x) for x in re.findall(r'[-0-9.e]+', re.search(r'space origin:(.*)', h).group(1))]
    return np.frombuffer(gzip.decompress(d) if 'encoding: gzip' in h else d, ty), sp + org
a, ga = rd('$v.nrrd'); b, gb = rd('$v.back.nrrd')
xz = len(lzma.compress(a.tobytes(), preset=9 | lzma.PRESET_EXTREME))
sys.exit(not (a.dtype == b.dtype and np.array_equal(a, b) and np.allclose(ga, gb, rtol=0, atol=1e-12) and os.path.getsize('$v.vxs') < 0.7 * xz))"
done
# A 0/1 mask stays an object (the mask payloads or the labels coder, whichever is smallest);
# --threshold or --label picks an object out of a label map.
json_cmd lab8obj.json 'j["payload"] in ("mask", "bits", "skeleton", "labels") and "type" not in j' \
  "$VOXRIG" compress lab8.nrrd --lossless --label 30 -o lab8obj.vxs --json -q
json_cmd lab8objd.json 'j["object_voxels"] > 0' "$VOXRIG" decompress lab8obj.vxs -o lab8obj.nrrd --json -q
pycheck "a label picked out decompresses to that label's mask (uint8 0/1)" "
import sys, gzip, numpy as np
def rd(f):
    b = open(f, 'rb').read(); h, _, d = b.partition(b'\\n\\n')
    return np.frombuffer(gzip.decompress(d) if b'encoding: gzip' in h else d, np.uint8)
sys.exit(not np.array_equal(rd('lab8obj.nrrd'), (rd('lab8.nrrd') == 30).astype(np.uint8)))"

echo "compress_cli: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
