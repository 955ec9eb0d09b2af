#!/usr/bin/env bash
# Centrelines through the real binary: `path`, `centerlines`, `export` to SWC/VTP/markups and
# `joints --graph`, read back by independent readers (VTK's own XML reader from python3-vtk9,
# a small SWC parser here, ffprobe), on analytic tubes written with numpy.
set -u
VOXRIG=${1:?usage: test_path_cli.sh path/to/voxrig}
source "$(dirname "$0")/../testlib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1

# Analytic volumes: a straight tube (axis on voxel centres y = z = 12, radius 6, x 10..70), the
# same at 0.5 mm, a helix tube, and two tubes apart (a forest under culling).
$PY - <<'PY'
import numpy as np
def tube(shape, pts, r):
    z, y, x = np.indices(shape[::-1]).astype(float)
    P = np.stack([x, y, z], -1)
    best = np.full(x.shape, 1e30)
    for a, b in zip(pts[:-1], pts[1:]):
        a, b = np.array(a, float), np.array(b, float)
        ab = b - a
        t = np.clip(((P - a) @ ab) / (ab @ ab), 0, 1)
        best = np.minimum(best, np.linalg.norm(P - (a + t[..., None] * ab), axis=-1))
    return (best <= r).astype(np.uint8)
tube((80, 25, 25), [(10, 12, 12), (70, 12, 12)], 6).tofile("tube.raw")
t = np.linspace(0, 3 * np.pi, 300)
helix = [(24 + 14 * np.cos(a), 24 + 14 * np.sin(a), 6 + 30 * a / (3 * np.pi)) for a in t]
tube((48, 48, 44), helix, 4.5).tofile("helix.raw")
two = tube((60, 16, 16), [(5, 8, 8), (22, 8, 8)], 3) | tube((60, 16, 16), [(34, 8, 8), (54, 8, 8)], 3)
two.tofile("two.raw")
PY
check "skeleton of the tube" "$VOXRIG" skeleton tube.raw --dims 80,25,25 --type uint8 -o tube.json -q
check "skeleton of the 0.5 mm tube" "$VOXRIG" skeleton tube.raw --dims 80,25,25 --type uint8 --spacing 0.5,0.5,0.5 -o tube05.json -q
check "skeleton of the helix" "$VOXRIG" skeleton helix.raw --dims 48,48,44 --type uint8 --thinness 1.5 -o helix.json -q
check "skeleton of two tubes, culled" "$VOXRIG" skeleton two.raw --dims 60,16,16 --type uint8 --cull 3 -o two.json -q

# The path file: the contract fields, length, radii, frames, inside the object, endpoints on nodes.
json_cmd s.json 'j["command"] == "path" and j["samples"] > 90' "$VOXRIG" path tube.json -o p.json --from 15,12,12 --to 65,12,12 --json
pycheck "path.json on the straight tube" '
import json, numpy as np, sys
p = json.load(open("p.json")); t = json.load(open("tube.json"))
m = np.fromfile("tube.raw", np.uint8).reshape(25, 25, 80)
assert p["format"] == "voxrig-path" and p["version"] == 1, p["format"]
S = p["samples"]
a = np.array(t["nodes"][p["from_node"]]["position"]); b = np.array(t["nodes"][p["to_node"]]["position"])
assert np.linalg.norm(np.array(S[0]["index"]) - a) <= 1 and np.linalg.norm(np.array(S[-1]["index"]) - b) <= 1
L = np.linalg.norm(b - a)
assert abs(p["length_mm"] - L) <= 0.01 * L, (p["length_mm"], L)
for s in S:
    i, j, k = np.rint(s["index"]).astype(int)
    assert m[k, j, i], ("outside", s["index"])
    assert abs(s["radius_mm"] - 6) <= 1, s["radius_mm"]
    f, u = np.array(s["forward"]), np.array(s["up"])
    assert abs(f @ f - 1) < 1e-9 and abs(u @ u - 1) < 1e-9 and abs(f @ u) < 1e-9
    assert np.allclose(s["world"], s["index"])
'
# --world on a 0.5 mm grid: points in mm, lengths in mm.
check "path --world" "$VOXRIG" path tube05.json -o pw.json --from 7.5,6,6 --to 32.5,6,6 --world --step 0.25 -q
pycheck "world path length in mm" '
import json; p = json.load(open("pw.json")); S = p["samples"]
assert abs(p["length_mm"] - 25) <= 0.25 + 0.5, p["length_mm"]
assert all(abs(b["s_mm"] - a["s_mm"] - 0.25) < 1e-9 for a, b in zip(S[:-2], S[1:-1]))
assert abs(S[0]["world"][0] - 7.5) <= 0.5 and abs(S[-1]["world"][0] - 32.5) <= 0.5, (S[0]["world"], S[-1]["world"])
'
# The helix: rotation-minimising up vectors turn little from sample to sample.
check "path on the helix (default ends)" "$VOXRIG" path helix.json -o ph.json -q
pycheck "helix frames" '
import json, numpy as np; p = json.load(open("ph.json")); S = p["samples"]
m = np.fromfile("helix.raw", np.uint8).reshape(44, 48, 48)
assert len(S) > 100 and p["length_mm"] > 100, p["length_mm"]
turns = [np.degrees(np.arccos(np.clip(np.dot(a["up"], b["up"]), -1, 1))) for a, b in zip(S, S[1:])]
assert max(turns) < 6, max(turns)
for s in S:
    i, j, k = np.rint(s["index"]).astype(int); assert m[k, j, i], s["index"]
'

# The network: VTK's reader sees the arrays; the CSV has a row per branch.
check "centerlines" "$VOXRIG" centerlines helix.json -o net.vtp --csv br.csv -q
pycheck "network .vtp read by VTK" '
import vtk
r = vtk.vtkXMLPolyDataReader(); r.SetFileName("net.vtp"); r.Update(); pd = r.GetOutput()
assert pd.GetNumberOfLines() >= 1 and pd.GetNumberOfPoints() > 100, (pd.GetNumberOfLines(), pd.GetNumberOfPoints())
for a in ("Radius", "MaximumInscribedSphereRadius", "Abscissa", "ParallelTransportNormals"):
    arr = pd.GetPointData().GetArray(a); assert arr is not None and arr.GetNumberOfTuples() == pd.GetNumberOfPoints(), a
assert pd.GetPointData().GetArray("ParallelTransportNormals").GetNumberOfComponents() == 3
assert pd.GetCellData().GetArray("BranchId").GetNumberOfTuples() == pd.GetNumberOfLines()
r2 = pd.GetPointData().GetArray("Radius").GetRange(); assert 0 < r2[0] and r2[1] <= 6, r2  # spurs at the caps are thin
'
pycheck "branch table" '
import csv; rows = list(csv.DictReader(open("br.csv")))
assert rows and set(["id","parent","length_mm","radius_mean_mm","radius_min_mm","radius_max_mm","curvature_per_mm","tortuosity"]) <= set(rows[0])
assert rows[0]["parent"] == "-1" and float(rows[0]["length_mm"]) > 50
'
json_cmd c.json 'j["branches"] >= 1 and j["total_length_mm"] > 50' "$VOXRIG" centerlines tube.json -o net2.vtp --json

# Exports: SWC parsed here, VTP by VTK, markups as JSON.
check "export swc" "$VOXRIG" export tube05.json -o tree.swc
pycheck "SWC: one root, parents first, radius and position in mm" '
import json
t = json.load(open("tube05.json")); rows = [l.split() for l in open("tree.swc") if l.strip() and not l.startswith("#")]
ids = [int(r[0]) for r in rows]; assert ids == list(range(1, len(rows) + 1)) and len(rows) == len(t["nodes"])
assert sum(1 for r in rows if int(r[6]) == -1) == 1
assert all(int(r[6]) < int(r[0]) for r in rows)
for r, n in zip(rows, t["nodes"]):
    assert all(abs(float(r[2 + a]) - n["world"][a]) < 1e-6 for a in range(3))
    assert abs(float(r[5]) - n["dt"] * 0.5 / 3) < 1e-6
'
check "export vtp" "$VOXRIG" export tube.json -o tree.vtp
pycheck "tree .vtp read by VTK" '
import vtk, json
t = json.load(open("tube.json"))
r = vtk.vtkXMLPolyDataReader(); r.SetFileName("tree.vtp"); r.Update(); pd = r.GetOutput()
assert pd.GetNumberOfPoints() == len(t["nodes"]) and pd.GetNumberOfLines() == len(t["nodes"]) - 1
assert pd.GetPointData().GetArray("Radius") and pd.GetPointData().GetArray("DT")
'
check "export markups" "$VOXRIG" export helix.json -o curve.mrk.json
json_check curve.mrk.json 'j["markups"][0]["type"] == "Curve" and j["markups"][0]["coordinateSystem"] == "LPS" and len(j["markups"][0]["controlPoints"]) > 10'
json_cmd jg.json 'j["command"] == "joints"' "$VOXRIG" joints helix.json --graph graph.json --json
json_check graph.json 'j["format"] == "voxrig-graph" and len(j["edges"]) >= 1 and all(e["length_mm"] > 0 for e in j["edges"])'

# The fly-through: the frames and size asked for, seen from inside; the camera glb.
json_cmd f.json 'j["fly_through"]["frames"] == j["samples"]' "$VOXRIG" path tube.json -o pf.json --from 15,12,12 --to 65,12,12 --step 2 --fly-through fly.mp4 --size 160x120 --fov 70 --camera cam.glb --json
frames=$($PY -c 'import json; print(json.load(open("f.json"))["samples"])')
probe=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames,width,height -of csv=p=0 fly.mp4)
check "fly-through frames and size ($probe, want 160,120,$frames)" test "$probe" = "160,120,$frames"
ffmpeg -v error -y -i fly.mp4 -frames:v 1 -f rawvideo -pix_fmt rgb24 first.rgb
pycheck "first frame seen from inside: no background in the centre" '
d = open("first.rgb", "rb").read(); W, H = 160, 120
assert len(d) == W * H * 3
for y in range(H // 2 - 8, H // 2 + 8):
    for x in range(W // 2 - 8, W // 2 + 8):
        r, g, b = d[3 * (y * W + x): 3 * (y * W + x) + 3]
        assert r + g + b > 40, (x, y, r, g, b)
'
pycheck "camera glb" '
import json, struct
b = open("cam.glb", "rb").read(); assert b[:4] == b"glTF"
n = struct.unpack("<I", b[12:16])[0]; j = json.loads(b[20:20 + n])
assert j["cameras"][0]["type"] == "perspective" and len(j["animations"][0]["channels"]) == 2
'

# Bad input: one line, non-zero, no output.
expect_error 2 "same point" out.json -- "$VOXRIG" path tube.json -o out.json --from 20,12,12 --to 20,12,12
expect_error 2 "outside the grid" out.json -- "$VOXRIG" path tube.json -o out.json --from 200,12,12 --to 20,12,12
expect_error 2 "nearest object voxel" out.json -- "$VOXRIG" path tube.json -o out.json --from 40,1,1 --to 20,12,12
expect_error 2 "different components" out.json -- "$VOXRIG" path two.json -o out.json --from 12,8,8 --to 44,8,8
expect_error 2 "step" out.json -- "$VOXRIG" path tube.json -o out.json --step 0
expect_error 2 "step" out.json -- "$VOXRIG" path tube.json -o out.json --step -1
expect_error 2 "both" out.json -- "$VOXRIG" path tube.json -o out.json --from 20,12,12
expect_error 2 "X,Y,Z" out.json -- "$VOXRIG" path tube.json -o out.json --from 20,12 --to 30,12,12
expect_error 2 "even" fly.gif -- "$VOXRIG" path tube.json -o out.json --fly-through fly.gif --size 161x120
check "no path file after the failed fly-through" test ! -e out.json
expect_error 2 ".vtp" out.csv -- "$VOXRIG" centerlines tube.json -o out.csv
expect_error 2 ".swc" out.txt -- "$VOXRIG" export tube.json -o out.txt

echo "test_path_cli: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
