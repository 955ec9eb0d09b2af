#!/usr/bin/env bash
# Label maps through the real binary: skeleton and rig --all-labels against --label L for every
# label (byte for byte), the index, --labels, the centrelines of a label folder in VTK, labels
# carried through reconstruct and animate, and the refusals (one line, nothing left behind).
set -u
VOXRIG=${1:?usage: test_labels_cli.sh path/to/voxrig}
source "$(dirname "$0")/../testlib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1

# A uint16 Voronoi label map (labels 5, 12, 19, ...) on an anisotropic grid, a float volume, and
# a volume of 600 labels.
$PY - <<'PY'
import numpy as np
rng = np.random.default_rng(3)
n = (36, 40, 44)  # z, y, x
z, y, x = np.indices(n)
seeds = rng.random((14, 3)) * n
d = np.full(n, np.inf); lab = np.zeros(n, np.uint16)
for i, s in enumerate(seeds):
    dd = (z - s[0]) ** 2 + (y - s[1]) ** 2 + (x - s[2]) ** 2
    m = dd < d; d[m] = dd[m]; lab[m] = 5 + 7 * i
lab[((x - 22) / 20) ** 2 + ((y - 20) / 18) ** 2 + ((z - 18) / 16) ** 2 > 1] = 0
def nrrd(name, a, t):
    h = (f"NRRD0004\ntype: {t}\ndimension: 3\nsizes: {a.shape[2]} {a.shape[1]} {a.shape[0]}\n"
         "space: left-posterior-superior\nspace directions: (0.9,0,0) (0,0.9,0) (0,0,1.7)\nspace origin: (-5,3,11)\n"
         "encoding: raw\nendian: little\n\n")
    open(name, "wb").write(h.encode() + a.tobytes())
nrrd("labels.nrrd", lab, "uint16")
nrrd("grey.nrrd", lab.astype(np.float32) * 0.5, "float")
many = (np.arange(10 * 10 * 6).reshape(6, 10, 10) + 1).astype(np.uint16)
nrrd("many.nrrd", many, "uint16")
PY

json_cmd all.json 'j["command"] == "skeleton" and j["labels"] == 14 and j["written"] == 14 and j["skipped"] == 0 and all(k in j["timings"] for k in ("read", "label_runs", "skeletons", "write")) and len(j["per_label"]) == 14' \
  "$VOXRIG" skeleton labels.nrrd --all-labels -o out/ --json -q
pycheck "labels.json lists every label with voxels, nodes, pieces, box" "
import json, sys
j = json.load(open('out/labels.json'))
L = j['labels']
sys.exit(not (j['format'] == 'voxrig-labels' and [e['label'] for e in L] == [5 + 7 * i for i in range(14)]
              and all(e['voxels'] > 0 and e['nodes'] > 0 and e['pieces'] >= 1 and len(e['box']['lo']) == 3 and e['file'] == 'label_%d.json' % e['label'] for e in L)))"
# Each label's file is the very file --label L writes.
for l in $($PY -c "import json; print(' '.join(str(e['label']) for e in json.load(open('out/labels.json'))['labels']))"); do
  "$VOXRIG" skeleton labels.nrrd --label $l -o one.json -q && cmp -s one.json out/label_$l.json && ok || bad "label $l differs from --label $l"
done
# The Euclidean metric, lossless, and a rig folder.
check "euclidean lossless labels" "$VOXRIG" skeleton labels.nrrd --all-labels --metric euclidean --lossless -o eu -q
for l in 5 54 96; do
  "$VOXRIG" skeleton labels.nrrd --label $l --metric euclidean --lossless -o one.json -q && cmp -s one.json eu/label_$l.json && ok || bad "euclidean label $l"
done
json_cmd rigs.json 'j["command"] == "rig" and j["written"] == 14 and all("joints" in e for e in j["per_label"])' \
  "$VOXRIG" rig labels.nrrd --all-labels -o rigs --json -q
for l in 12 40 96; do
  "$VOXRIG" rig labels.nrrd --label $l -o one.json -q && cmp -s one.json rigs/label_$l.json && ok || bad "rig of label $l"
done
# --labels picks some; the folder of a new run replaces the index.
json_cmd some.json 'j["labels"] == 4 and sorted(e["label"] for e in j["per_label"]) == [5, 12, 19, 82]' \
  "$VOXRIG" skeleton labels.nrrd --labels 5,10-20,82 -o some --json -q
# Centrelines of a label folder: one .vtp, a Label array on points and cells, read by VTK.
json_cmd cl.json 'j["labels"] >= 10 and j["branches"] > 0' "$VOXRIG" centerlines out -o all.vtp --json
pycheck "VTK reads the label network" "
import sys, vtk
r = vtk.vtkXMLPolyDataReader(); r.SetFileName('all.vtp'); r.Update(); p = r.GetOutput()
c = p.GetCellData().GetArray('Label'); q = p.GetPointData().GetArray('Label'); b = p.GetCellData().GetArray('BranchId')
labels = {int(c.GetValue(i)) for i in range(c.GetNumberOfTuples())}
ids = [int(b.GetValue(i)) for i in range(b.GetNumberOfTuples())]
sys.exit(not (p.GetNumberOfCells() > 0 and q.GetNumberOfTuples() == p.GetNumberOfPoints() and labels <= {5 + 7 * i for i in range(14)}
              and len(labels) >= 10 and len(set(ids)) == len(ids)))"

# Labels carried: the identity from a lossless tree gives the map back; a pose holds only its labels.
check "union lossless tree" "$VOXRIG" skeleton labels.nrrd --lossless -o union.json -q
check "reconstruct --labels" "$VOXRIG" reconstruct union.json --values labels.nrrd --labels -o back.nrrd -q
json_cmd same.json 'j["missing"] == 0 and j["extra"] == 0' "$VOXRIG" compare labels.nrrd back.nrrd --json
pycheck "identity labels voxel for voxel" "
import sys, gzip, numpy as np
def rd(f):
    b = open(f, 'rb').read(); h, _, d = b.partition(b'\\n\\n')
    return np.frombuffer(gzip.decompress(d) if b'encoding: gzip' in h else d, np.uint16)
sys.exit(not np.array_equal(rd('labels.nrrd'), rd('back.nrrd')))"
printf '{"format": "voxrig-animation", "version": 1, "fps": 4, "duration": 0.75, "keyframes": [{"time": 0, "pose": {}}, {"time": 0.75, "pose": {"rotations": [{"label": 61, "labels": "labels.nrrd", "axis": [1, 0, 0], "angle": 50}]}}]}' >anim.json
check "animate --values inverse --labels" "$VOXRIG" animate union.json --anim anim.json --values inverse --rest labels.nrrd --labels --format nrrd -o frames -q
pycheck "posed frames hold only input labels" "
import sys, glob, gzip, numpy as np
def rd(f):
    b = open(f, 'rb').read(); h, _, d = b.partition(b'\\n\\n')
    return np.frombuffer(gzip.decompress(d) if b'encoding: gzip' in h else d, np.uint16)
inp = set(rd('labels.nrrd').tolist())
frames = sorted(glob.glob('frames/frame_*.nrrd'))
moved = (rd(frames[-1]) != rd('labels.nrrd')).sum() if frames else 0
ok = len(frames) == 4 and all(set(rd(f).tolist()) <= inp for f in frames) and moved > 1000
sys.exit(not ok)"

# pose --volume --values --labels: the posed label map beside the posed tree.
echo '{"format": "voxrig-pose", "rotations": [{"label": 61, "labels": "labels.nrrd", "axis": [1, 0, 0], "angle": 50}]}' >p61.json
json_cmd pose.json 'j["rebuilt_voxels"] > 20000 and j["volume"] == "posed.nrrd"' \
  "$VOXRIG" pose union.json --pose p61.json -o posed.json --volume posed.nrrd --values labels.nrrd --labels --json -q
pycheck "pose --labels: only input labels, and the limb moved" "
import sys, gzip, numpy as np
def rd(f):
    b = open(f, 'rb').read(); h, _, d = b.partition(b'\\n\\n')
    return np.frombuffer(gzip.decompress(d) if b'encoding: gzip' in h else d, np.uint16)
a, b = rd('labels.nrrd'), rd('posed.nrrd')
sys.exit(not (set(b.tolist()) <= set(a.tolist()) and (a != b).sum() > 1000))"
expect_error 2 "requires --values" p4.json -- "$VOXRIG" pose union.json --pose p61.json -o p4.json --labels

# Centrelines as SWC: a neurite-like uint32 map, every label a label_<L>.swc of 7 columns whose
# nodes lie in their own label; --dust; one object as SWC; a folder of SWC into one .vtp.
json_cmd gen.json 'j["name"] == "neurites" and j["object_voxels"] > 50000' \
  "$VOXRIG" generate neurites --size 64 --seed 4 -o cells.nrrd --json -q
json_cmd swc.json 'j["written"] == j["labels"] and j["labels"] > 20 and j["nodes"] > 0' \
  "$VOXRIG" skeleton cells.nrrd --all-labels --format swc -o swc/ --json -q
pycheck "SWC files: 7 columns, world mm, one root per piece, nodes in their label" "
import json, sys, gzip, numpy as np
j = json.load(open('swc/labels.json'))
b = open('cells.nrrd', 'rb').read(); h, _, d = b.partition(b'\\n\\n')
v = np.frombuffer(gzip.decompress(d) if b'encoding: gzip' in h else d, np.uint32).reshape(64, 64, 64)  # z, y, x
ok = j['files'] == 'swc' and j['centerline']['step'] == 1
for e in j['labels']:
    rows = [l.split() for l in open('swc/' + e['file']) if not l.startswith('#')]
    ok &= all(len(r) == 7 for r in rows)
    a = np.array(rows, float)
    ok &= int((a[:, 6] == -1).sum()) == e['pieces']
    x, y, z = (np.rint(a[:, 2:5]).astype(int)).T
    ok &= bool((v[z, y, x] == e['label']).all())
    ok &= set(a[:, 6].astype(int).tolist()) - {-1} <= set(a[:, 0].astype(int).tolist())
sys.exit(not ok)"
json_cmd dust.json 'j["skipped"] > 0 and j["written"] + j["skipped"] == j["labels"]' \
  "$VOXRIG" skeleton cells.nrrd --all-labels --format swc --dust 2000 -o dusty/ --json -q
pycheck "dust: labels under 2000 voxels are listed with the reason and get no file" "
import json, sys, os
j = json.load(open('dusty/labels.json'))
small = [e for e in j['labels'] if e['voxels'] < 2000]
ok = j['dust'] == 2000 and small and all('file' not in e and e['skipped'].startswith('dust') for e in small)
ok &= all(os.path.exists('dusty/' + e['file']) for e in j['labels'] if 'file' in e)
sys.exit(not ok)"
json_cmd one.json 'j["format"] == "swc" and j["nodes"] > 0 and j["roots"] == j["pieces"]' \
  "$VOXRIG" skeleton cells.nrrd --label 3 -o three.swc --json -q
json_cmd vtp.json 'j["labels"] > 10 and j["branches"] > 10' \
  "$VOXRIG" centerlines swc -o cells.vtp --json -q
expect_error 2 "--lossless" nof -- "$VOXRIG" skeleton cells.nrrd --all-labels --format swc --lossless -o nof
expect_error 2 "--dust must be" nof -- "$VOXRIG" skeleton cells.nrrd --all-labels --format swc --dust -5 -o nof
expect_error 2 "writes an .swc file" nof.json -- "$VOXRIG" skeleton cells.nrrd --label 3 --format swc -o nof.json

# Refusals: one line, exit 2, nothing left.
expect_error 2 "float32" nof -- "$VOXRIG" skeleton grey.nrrd --all-labels -o nof
expect_error 2 "more than 500 labels" nof -- "$VOXRIG" skeleton many.nrrd --all-labels --max-labels 500 -o nof
expect_error 2 "not in the volume (6, 7)" nof -- "$VOXRIG" skeleton labels.nrrd --labels 5,6,7 -o nof
expect_error 2 "list of labels" nof -- "$VOXRIG" skeleton labels.nrrd --labels 5- -o nof
expect_error 2 "folder" nof.json -- "$VOXRIG" skeleton labels.nrrd --all-labels -o nof.json
expect_error 2 "inverse" nof -- "$VOXRIG" animate union.json --anim anim.json --values forward --rest labels.nrrd --labels -o nof
check "600 labels with --max-labels 600" "$VOXRIG" skeleton many.nrrd --all-labels --max-labels 600 -o many -q

echo "labels_cli: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
