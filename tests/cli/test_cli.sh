#!/usr/bin/env bash
# The command contract of the core pipeline, run through the real binary: every command and flag the
# acceptance checks use, the --json summaries, the exit statuses and the no-partial-file rule.
set -u
VOXRIG=${1:?usage: test_cli.sh path/to/voxrig}
source "$(dirname "$0")/../testlib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT

# expect_status CODE OUTPUT_THAT_MUST_NOT_EXIST -- command...
expect_status() {
  local want=$1 must_not_exist=$2
  shift 3
  local err
  err=$("$@" 2>&1 >/dev/null)
  local got=$?
  if [[ $got -ne $want ]]; then bad "exit $got (want $want): $*: $err"; return; fi
  if [[ $(printf '%s' "$err" | grep -c .) -gt 1 ]]; then bad "error is not one line: $*: $err"; return; fi
  if [[ $want -ne 0 && -z $err ]]; then bad "no message: $*"; return; fi
  if [[ -n $must_not_exist && -e $must_not_exist ]]; then bad "left a file behind: $must_not_exist"; return; fi
  if ls -a "$(dirname "${must_not_exist:-$T/x}")" | grep -q voxrig-tmp; then bad "left a staging folder: $*"; return; fi
  ok
}


cd "$T" || exit 1

# generate / info
for v in insect ellipsoid; do
  expect_status 0 "" -- "$VOXRIG" generate $v -o $v.nrrd -q
done

# The format backends load on first use: --version loads none of ITK, GDCM and OpenVDB; info of
# a NRRD loads ITK's readers, not GDCM or OpenVDB; a .vdb loads OpenVDB.
loaded() { LD_DEBUG=libs "$@" 2>&1 >/dev/null | grep -E 'calling init: .*lib(ITK|itk|gdcm|openvdb)' | sed -E 's/.*\/(lib[A-Za-z]+).*/\1/' | sort -u | tr '\n' ' '; }
v=$(loaded "$VOXRIG" --version)
if [[ -z $v ]]; then ok; else bad "--version loaded $v"; fi
v=$(loaded "$VOXRIG" info insect.nrrd)
if [[ $v == *ITK* && $v != *gdcm* && $v != *openvdb* ]]; then ok; else bad "info of a NRRD loaded '$v'"; fi
"$VOXRIG" convert insect.nrrd -o insect_backend.vdb -q
v=$(loaded "$VOXRIG" info insect_backend.vdb)
if [[ $v == *openvdb* && $v != *gdcm* ]]; then ok; else bad "info of a VDB loaded '$v'"; fi
"$VOXRIG" info insect.nrrd --json >info.json && ok || bad "info --json"
json_check info.json 'j["grid"]["dims"]==[128,128,128] and 50000<=j["object_voxels"]<=56000 and j["type"]=="uint8"'
"$VOXRIG" info insect.nrrd >/dev/null && ok || bad "info text"

# distance: both methods agree and keep the geometry
expect_status 0 "" -- "$VOXRIG" distance insect.nrrd -o dt_two.nrrd -q
expect_status 0 "" -- "$VOXRIG" distance insect.nrrd -o dt_peel.nrrd --method peel -q
json_cmd dti.json 'j["type"] in ("uint16","int32") and j["grid"]["dims"]==[128,128,128] and j["max"]>0' "$VOXRIG" info dt_two.nrrd --json
json_cmd cmp_dt.json 'j["missing"]==0 and j["extra"]==0' "$VOXRIG" compare dt_two.nrrd dt_peel.nrrd --json
$PY - <<PYEOF && ok || bad "peel and two-pass differ"
a=open("dt_two.nrrd","rb").read(); b=open("dt_peel.nrrd","rb").read()
raise SystemExit(0 if a==b else 1)
PYEOF

# skeleton -> tree file contract
"$VOXRIG" skeleton insect.nrrd -o tree.json --thinness 2.0 --alpha 0.9 --json -q >sk.json && ok || bad "skeleton --json"
json_check sk.json '"timings" in j and j["skeletal_voxels"]>0 and j["components"]==1'
json_check tree.json 'j["format"]=="voxrig-skeleton-tree" and j["version"]==1 and j["metric"]=="chamfer345" and j["root"]==0 and len(j["grid"]["direction"])==9 and all(k in j["nodes"][0] for k in ("id","voxel","position","dt","parent")) and j["nodes"][0]["parent"]==-1 and all(n["position"]==n["voxel"] for n in j["nodes"])'

# reconstruct + compare: TP regrowth is inside the object; lossless regrowth is exact
expect_status 0 "" -- "$VOXRIG" reconstruct tree.json -o rebuilt.nrrd -q
json_cmd cmp.json 'j["extra"]==0 and j["dice"]>0.85 and all(k in j for k in ("object","missing","extra","dice"))' "$VOXRIG" compare insect.nrrd rebuilt.nrrd --json
"$VOXRIG" skeleton insect.nrrd -o lossless.json --lossless -q && ok || bad "lossless"
"$VOXRIG" reconstruct lossless.json -o lossless.nii.gz -q && ok || bad "reconstruct nii.gz"
json_cmd cmp2.json 'j["missing"]==0 and j["extra"]==0 and j["dice"]==1' "$VOXRIG" compare insect.nrrd lossless.nii.gz --json
json_cmd ri.json 'j["type"]=="uint8" and j["max"]==1' "$VOXRIG" info rebuilt.nrrd --json
json_cmd cull.json 'j["components"]>1' "$VOXRIG" skeleton insect.nrrd -o culled.json --cull 1.5 --json -q

# every reader: .raw with its layout, .vdb, .mha, threshold and label rules
"$VOXRIG" generate ellipsoid -o e.raw -q && ok || bad "raw write"
"$VOXRIG" skeleton e.raw --dims 96,64,64 --type uint8 -o e.json -q && ok || bad "raw read"
"$VOXRIG" generate ellipsoid -o e.vdb -q && "$VOXRIG" skeleton e.vdb -o ev.json --threshold 0.5 -q && ok || bad "vdb"
"$VOXRIG" generate ellipsoid -o e.mha -q && "$VOXRIG" skeleton e.mha -o el.json --label 1 -q && ok || bad "label"
$PY -c "import json;a=json.load(open('e.json'));b=json.load(open('ev.json'));c=json.load(open('el.json'));raise SystemExit(0 if len(a['nodes'])==len(b['nodes'])==len(c['nodes']) else 1)" && ok || bad "readers disagree"

# bad input: one line, the right status, no output file
expect_status 4 out.json -- "$VOXRIG" skeleton missing.nrrd -o out.json
expect_status 2 out.json -- "$VOXRIG" skeleton insect.xyz -o out.json
expect_status 2 out.xyz -- "$VOXRIG" generate insect -o out.xyz
expect_status 2 out.json -- "$VOXRIG" skeleton insect.nrrd -o out.json --thinness 4.1
expect_status 2 out.json -- "$VOXRIG" skeleton insect.nrrd -o out.json --thinness -1
expect_status 2 out.json -- "$VOXRIG" skeleton insect.nrrd -o out.json --alpha 1.5
expect_status 2 "" -- "$VOXRIG" skeleton
expect_status 2 "" -- "$VOXRIG" frobnicate
expect_status 3 out.json -- "$VOXRIG" skeleton insect.nrrd -o out.json --threshold 5
head -c 300000 e.raw >short.raw
expect_status 3 out.json -- "$VOXRIG" skeleton short.raw --dims 96,64,64 --type uint8 -o out.json
expect_status 2 out.json -- "$VOXRIG" skeleton e.raw -o out.json
cp insect.nrrd trunc.nrrd && truncate -s 1000000 trunc.nrrd
expect_status 3 out.json -- "$VOXRIG" skeleton trunc.nrrd -o out.json
printf 'NRRD0004\ntype: uint8\ndimension: 3\nsizes: 100 100 100\nencoding: raw\n\nabc' >small.nrrd
expect_status 3 out.nrrd -- "$VOXRIG" distance small.nrrd -o out.nrrd
echo '{"format": "voxrig-skeleton-tree", "version": 1, "nodes": [' >broken.json
expect_status 3 out.nrrd -- "$VOXRIG" reconstruct broken.json -o out.nrrd
expect_status 4 "" -- "$VOXRIG" reconstruct tree.json -o /nonexistent-dir/out.nrrd
expect_status 4 "" -- "$VOXRIG" compare insect.nrrd nothing.nrrd
"$VOXRIG" generate trachea -o tr.nrrd -q
expect_status 3 "" -- "$VOXRIG" compare insect.nrrd tr.nrrd

# pictures: render, turntables, figure sheets, the report
expect_status 0 "" -- "$VOXRIG" render insect.nrrd -o r.png -q
$PY -c "import sys; b=open('r.png','rb').read(); sys.exit(0 if b[:8]==b'\x89PNG\r\n\x1a\n' and len(b)>5000 else 1)" && ok || bad "render wrote no PNG"
expect_status 0 "" -- "$VOXRIG" render tree.json -o rt.png --view 120,30 --size 320x240 --perspective -q
expect_status 0 "" -- "$VOXRIG" render insect.nrrd -o rs.png --skeleton tree.json --mode mip -q
"$VOXRIG" generate phantom -o ph.nrrd -q && ok || bad "phantom"
expect_status 0 "" -- "$VOXRIG" render ph.nrrd -o pd.png --mode dvr --size 200x200 -q
expect_status 0 "" -- "$VOXRIG" render ph.nrrd -o pi.png --iso 500 --size 200x200 -q
expect_status 0 "" -- "$VOXRIG" render insect.nrrd --turntable 8 -o spin.mp4 --size 160x120 -q
expect_status 0 "" -- "$VOXRIG" render insect.nrrd --turntable 6 -o spin.gif --size 161x121 -q
frames=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames -of csv=p=0 spin.mp4 2>/dev/null)
[[ $frames == 8 ]] && ok || bad "spin.mp4 has '$frames' frames, want 8"
frames=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames -of csv=p=0 spin.gif 2>/dev/null)
[[ $frames == 6 ]] && ok || bad "spin.gif has '$frames' frames, want 6"
expect_status 0 "" -- "$VOXRIG" figure thinness insect.nrrd -o ft.png --values 2.0,2.6,2.85 --panel 200 -q
expect_status 0 "" -- "$VOXRIG" figure alpha insect.nrrd -o fa.png --values 0.5,0.75,0.95 --panel 200 -q
expect_status 0 "" -- "$VOXRIG" report insect.nrrd -o report.html -q
$PY - <<'PYEOF' && ok || bad "report is not self-contained HTML with pictures and tables"
import re
h = open("report.html").read()
assert h.startswith("<!DOCTYPE html>")
assert len(re.findall(r'src="data:image/png;base64,', h)) >= 4
assert "Dice" in h and "object voxels" in h and "timings" in h.lower()
assert not re.search(r'src="(?!data:)', h)
# The thinness sweep: two charts and their numbers, TP 0 .. 4, plain and lossless; the lossless
# skeleton misses nothing, and the TP 2 row is the report's own skeleton (558 voxels).
assert h.count("<svg") == 2 and "Thinness sweep" in h
sweep = h[h.index("Thinness sweep"):]
rows = re.findall(r"<tr><td>([0-9.]+)</td><td>(\d+)</td><td>(\d+)</td><td>([0-9.e-]+)</td><td>(\d+)</td><td>(\d+)</td><td>([0-9.e-]+)</td></tr>", sweep)
assert len(rows) == 17, len(rows)
by_tp = {float(r[0]): r for r in rows}
assert by_tp[2.0][1] == "558", by_tp[2.0]
assert all(r[5] == "0" and float(r[6]) == 1 for r in rows)
counts = [int(r[1]) for r in rows]
assert counts == sorted(counts, reverse=True) and counts[0] > counts[-1]
PYEOF
expect_status 2 out.png -- "$VOXRIG" render insect.nrrd -o out.png --mode xray
expect_status 2 out.png -- "$VOXRIG" render insect.nrrd -o out.png --size 0x100
expect_status 2 out.png -- "$VOXRIG" render insect.nrrd -o out.png --size 20000x100
expect_status 2 out.png -- "$VOXRIG" render insect.nrrd -o out.png --view nan,10
expect_status 2 out.png -- "$VOXRIG" render insect.nrrd -o out.png --size big
expect_status 4 "" -- "$VOXRIG" render insect.nrrd -o /nonexistent-dir/out.png
expect_status 4 out.mp4 -- env VOXRIG_FFMPEG=/nonexistent/ffmpeg "$VOXRIG" render insect.nrrd --turntable 4 -o out.mp4
VOXRIG_FFMPEG=/nonexistent/ffmpeg "$VOXRIG" render insect.nrrd --turntable 4 -o out.mp4 2>&1 | grep -q "apt-get install ffmpeg" && ok || bad "missing ffmpeg message"
expect_status 2 out.png -- "$VOXRIG" figure thinness insect.nrrd -o out.png --values 5.0
expect_status 2 out.png -- "$VOXRIG" figure alpha insect.nrrd -o out.png --values 1.2

# articulation: joints, pose, animate, export, import
"$VOXRIG" joints tree.json --json >joints.json && ok || bad "joints --json"
json_check joints.json 'len(j["joints"])>=9 and all(all(k in x for k in ("name","node","position","world","radius","degree","parent")) for x in j["joints"]) and j["joints"][0]["name"]=="root" and j["joints"][0]["parent"] is None'
"$VOXRIG" joints tree.json >/dev/null && ok || bad "joints text"
leg=$($PY -c "import json; j=json.load(open('joints.json'))['joints']; print([x['name'] for x in j if x['kind']=='bend'][0])")
cat >pose.json <<JSON
{"format": "voxrig-pose", "rotations": [{"joint": "$leg", "axis": [1, 0, 0], "angle": 40}],
 "edits": [{"type": "bulge", "node": 0, "factor": 1.3, "falloff": 10}]}
JSON
expect_status 0 "" -- "$VOXRIG" pose tree.json --pose pose.json -o posed.json -q
json_check posed.json 'any(n["position"]!=n["voxel"] for n in j["nodes"]) and j["nodes"][0]["dt"]>0'
expect_status 0 "" -- "$VOXRIG" reconstruct posed.json -o posed.nrrd -q
json_cmd pc.json 'j["missing"]>0 and j["extra"]>0' "$VOXRIG" compare rebuilt.nrrd posed.nrrd --json
# ... and the leg went where a 40 degree turn about x at the joint puts it: every moved node keeps
# its distance to the joint and turned by 40 degrees about the x axis through it.
pycheck "posed leg is the 40 degree rotation of the rest leg" "
import json, math
t = json.load(open('posed.json')); J = json.load(open('joints.json'))['joints']
jn = [x for x in J if x['name'] == '$leg'][0]['node']
c = t['nodes'][jn]['voxel']
moved = [n for n in t['nodes'] if n['position'] != n['voxel']]
assert len(moved) > 10, len(moved)
for n in moved:
    v = [n['voxel'][k] - c[k] for k in range(3)]; p = [n['position'][k] - c[k] for k in range(3)]
    assert abs(v[0] - p[0]) < 1e-9, n
    a = math.degrees(math.atan2(p[2], p[1]) - math.atan2(v[2], v[1]))
    a = (a + 180) % 360 - 180
    assert math.hypot(v[1], v[2]) < 1 or abs(a - 40) < 1e-6, (n, a)
"
# BVH and glTF carry rotations and root motion (radius edits stay in voxrig's own files).
printf '{"rotations": [{"joint": "%s", "euler": [10, 20, -30], "order": "ZXY"}], "root_translation": [1, -2, 0.5]}' "$leg" >pose_rot.json
cat >anim.json <<JSON
{"format": "voxrig-animation", "version": 1, "fps": 8, "interpolation": "smooth",
 "keyframes": [{"time": 0, "pose": {}},
               {"time": 0.5, "pose": "pose_rot.json"},
               {"time": 1.0, "pose": {"rotations": [{"joint": "$leg", "quaternion": [0.9659258, 0.258819, 0, 0]}]}}]}
JSON
expect_status 0 "" -- "$VOXRIG" animate tree.json --anim anim.json -o frames -q
[[ $(ls frames | grep -c '^frame_[0-9]\{4\}\.vdb$') == 9 ]] && ok || bad "animate wrote $(ls frames | wc -l) frames, want 9"
json_cmd f5.json 'j["grid"]["dims"]==[128,128,128] and j["max"]==1.0' "$VOXRIG" info frames/frame_0005.vdb --json
expect_status 0 "" -- "$VOXRIG" animate insect.nrrd --anim anim.json -o framesn --format nii --render anim.mp4 --size 160x160 -q
[[ -s framesn/frame_0009.nii.gz && -s anim.mp4 ]] && ok || bad "animate --format nii --render"
# animate --render framed the whole grid, so a small structure filled a few pixels, and drew a
# grey animation's mask instead of its grey values. It now frames the object (one camera for
# every frame) and draws grey frames as render does (dvr); --fit grid and slices remain.
# (NumPy writes the NRRD itself: the sanitizer build has no Python module.)
/usr/bin/python3 -c "
import numpy as np
z, y, x = np.ogrid[:128, :128, :128]
m = (((x - 30) ** 2 + (y - 40) ** 2 + (z - 50) ** 2 < 64) | (((x - 30) ** 2 + (y - 40) ** 2 < 9) & (z > 50) & (z < 75))).astype(np.uint8)
open('small.nrrd', 'wb').write(b'NRRD0004\ntype: uint8\ndimension: 3\nsizes: 128 128 128\nencoding: raw\n\n' + m.tobytes())
"
echo '{"format":"voxrig-animation","version":1,"fps":4,"keyframes":[{"time":0,"pose":{}},{"time":0.5,"pose":{}}]}' > still.json
"$VOXRIG" animate small.nrrd --anim still.json -o framesg --render fit_grid.mp4 --fit grid --size 160x160 -q &&
  "$VOXRIG" animate small.nrrd --anim still.json -o frameso --render fit_object.mp4 --size 160x160 -q &&
  "$VOXRIG" animate insect.nrrd --anim anim.json -o framesv --values inverse --render grey.mp4 --size 160x160 -q &&
  "$VOXRIG" animate insect.nrrd --anim anim.json -o framess --render slices.mp4 --montage 4 --size 320x160 -q && ok || bad "animate --render with render's options"
for v in fit_grid fit_object grey slices; do ffmpeg -loglevel error -y -i $v.mp4 -vf "select=eq(n\,0)" -vframes 1 $v.png; done
/usr/bin/python3 - <<'PYEOF' && ok || bad "animate --render framing: $(cat framing.txt)"
from PIL import Image
def covered(path):  # pixels that differ from the background's dark gradient
    im = Image.open(path).convert("RGB")
    return sum(1 for p in im.getdata() if max(p) > 90) / (im.width * im.height)
g, o, v, s = (covered(f + ".png") for f in ("fit_grid", "fit_object", "grey", "slices"))
open("framing.txt", "w").write(f"grid {g:.3f} object {o:.3f} grey {v:.3f} slices {s:.3f}")
assert o > 4 * g and o > 0.05, (g, o)
assert v > 0.02 and s > 0.01, (v, s)
PYEOF
expect_status 0 "" -- "$VOXRIG" export tree.json --anim anim.json -o rig.bvh -q
expect_status 0 "" -- "$VOXRIG" export tree.json --anim anim.json -o rig.glb -q
expect_status 0 "" -- "$VOXRIG" export tree.json -o rest.bvh -q
grep -q "^Frames: 9" rig.bvh && ok || bad "rig.bvh frames"
expect_status 0 "" -- "$VOXRIG" animate tree.json --anim rig.bvh -o fb --format nrrd -q
expect_status 0 "" -- "$VOXRIG" animate tree.json --anim rig.glb -o fg --format nrrd -q
expect_status 0 "" -- "$VOXRIG" animate tree.json --anim anim.json -o fa --format nrrd -q
for f in 0001 0005 0009; do
  json_cmd rb.json 'j["missing"]==0 and j["extra"]==0' "$VOXRIG" compare fa/frame_$f.nrrd fb/frame_$f.nrrd --json
  json_cmd rg.json 'j["missing"]==0 and j["extra"]==0' "$VOXRIG" compare fa/frame_$f.nrrd fg/frame_$f.nrrd --json
done
# bad animation input: a clear message naming the file and the place, no frames
printf '{"rotations": [{"joint": "knee_77", "axis": [1,0,0], "angle": 5}]}' >p_bad1.json
expect_status 3 pb.json -- "$VOXRIG" pose tree.json --pose p_bad1.json -o pb.json
"$VOXRIG" pose tree.json --pose p_bad1.json -o pb.json 2>&1 | grep -q "p_bad1.json: rotations\[0\].joint: unknown joint 'knee_77'" && ok || bad "unknown joint message"
printf '{"rotations": [{"joint": 0, "child": 300, "axis": [1,0,0], "angle": 5}]}' >p_bad2.json
expect_status 3 pb.json -- "$VOXRIG" pose tree.json --pose p_bad2.json -o pb.json
printf '{"rotations": [{"joint": "%s", "axis": [0,0,0], "angle": 5}]}' "$leg" >p_bad3.json
expect_status 3 pb.json -- "$VOXRIG" pose tree.json --pose p_bad3.json -o pb.json
printf '{"rotations": [{"joint": "%s", "axis": [1,0,0], "angle": NaN}]}' "$leg" >p_bad4.json
expect_status 3 pb.json -- "$VOXRIG" pose tree.json --pose p_bad4.json -o pb.json
printf '{"rotations": [{"joint": "%s", "axis": [1,0,0], "angle": 1e999}]}' "$leg" >p_bad5.json
expect_status 3 pb.json -- "$VOXRIG" pose tree.json --pose p_bad5.json -o pb.json
printf '{"format": "voxrig-animation", "keyframes": [{"time": 1, "pose": {}}, {"time": 0.5, "pose": {}}]}' >a_bad1.json
expect_status 3 nof/frame_0001.vdb -- "$VOXRIG" animate tree.json --anim a_bad1.json -o nof
"$VOXRIG" animate tree.json --anim a_bad1.json -o nof 2>&1 | grep -q "out of order" && ok || bad "out-of-order message"
[[ ! -e nof ]] && ok || bad "a failed animate left its folder"
printf '{"format": "voxrig-animation", "keyframes": [{"time": 0, "pose": {}}, {"time": 1, "pose": {"rotations": [{"joint": "nope", "axis": [1,0,0], "angle": 5}]}}]}' >a_bad2.json
mkdir -p keep && expect_status 3 keep/frame_0001.vdb -- "$VOXRIG" animate tree.json --anim a_bad2.json -o keep
"$VOXRIG" skeleton ellipsoid.nrrd -o ell.json -q && "$VOXRIG" export ell.json -o ell.bvh -q && "$VOXRIG" export ell.json -o ell.glb -q
expect_status 3 nof/frame_0001.vdb -- "$VOXRIG" animate tree.json --anim ell.bvh -o nof
"$VOXRIG" animate tree.json --anim ell.bvh -o nof 2>&1 | grep -q "different armature" && ok || bad "different armature (bvh)"
expect_status 3 nof/frame_0001.vdb -- "$VOXRIG" animate tree.json --anim ell.glb -o nof
head -c 700 rig.bvh >trunc.bvh
expect_status 3 nof/frame_0001.vdb -- "$VOXRIG" animate tree.json --anim trunc.bvh -o nof
printf 'glTF not really' >bad.glb
expect_status 3 nof/frame_0001.vdb -- "$VOXRIG" animate tree.json --anim bad.glb -o nof
printf '{"format": "voxrig-animation", ' >a_bad3.json
expect_status 3 nof/frame_0001.vdb -- "$VOXRIG" animate tree.json --anim a_bad3.json -o nof
expect_status 2 nof/frame_0001.vdb -- "$VOXRIG" animate tree.json --anim anim.json -o nof --format tiff
expect_status 2 x.fbx -- "$VOXRIG" export tree.json -o x.fbx

# demo (once: it is the slowest command, and under the sanitizers the slowest by minutes)
json_cmd demo.json '"timings" in j and j["rest_quality"]["extra"]==0 and j["posed_voxels"]>0' "$VOXRIG" demo -o demo --json -q
for f in insect.nrrd insect_tree.json insect_rest.nrrd insect_posed.json insect_posed.nrrd insect_posed.vdb summary.txt \
         rig.bvh rig.glb fold/frame_0001.vdb fold/frame_0024.vdb leg_fold.mp4 report.html insect.png fig_thinness.png fig_alpha.png; do
  [[ -s demo/$f ]] && ok || bad "demo did not write $f"
done

# info printed "direction 1 -0 -0 -0 1 -0 0 0 1" for a NIfTI (its RAS to LPS flip negates zeros).
"$VOXRIG" generate ellipsoid -o e.nrrd -q && "$VOXRIG" convert e.nrrd -o e.nii -q
"$VOXRIG" info e.nii | grep -q -- "direction 1 0 0 0 1 0 0 0 1$" && ok || bad "info prints -0: $("$VOXRIG" info e.nii | grep direction)"
# joints showed radii without a unit: the table's radius is in mm (and chamfer units beside it).
"$VOXRIG" skeleton e.nrrd -o e_tree.json -q && "$VOXRIG" joints e_tree.json | head -1 | grep -q "radius (mm)" && ok || bad "joints: no radius unit"

echo "cli: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
