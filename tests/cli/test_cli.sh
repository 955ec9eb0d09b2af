#!/usr/bin/env bash
# The command contract of issue #2, run through the real binary: every command and flag the
# acceptance checks use, the --json summaries, the exit statuses and the no-partial-file rule.
set -u
VOXRIG=${1:?usage: test_cli.sh path/to/voxrig}
PY=/usr/bin/python3
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0

ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*" >&2; }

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

# json_check FILE PYTHON_EXPRESSION (j is the parsed object)
json_check() {
  if $PY -c "import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if ($2) else 1)" "$1"; then ok; else bad "json check '$2' on $(cat "$1")"; fi
}

cd "$T" || exit 1

# generate / info
for v in insect ellipsoid; do
  expect_status 0 "" -- "$VOXRIG" generate $v -o $v.nrrd -q
done
"$VOXRIG" info insect.nrrd --json >info.json && ok || bad "info --json"
json_check info.json 'j["grid"]["dims"]==[128,128,128] and 50000<=j["object_voxels"]<=56000 and j["type"]=="uint8"'
"$VOXRIG" info insect.nrrd >/dev/null && ok || bad "info text"

# distance: both methods agree and keep the geometry
expect_status 0 "" -- "$VOXRIG" distance insect.nrrd -o dt_two.nrrd -q
expect_status 0 "" -- "$VOXRIG" distance insect.nrrd -o dt_peel.nrrd --method peel -q
"$VOXRIG" info dt_two.nrrd --json >dti.json && json_check dti.json 'j["type"] in ("uint16","int32") and j["grid"]["dims"]==[128,128,128] and j["max"]>0'
"$VOXRIG" compare dt_two.nrrd dt_peel.nrrd --json >cmp_dt.json && json_check cmp_dt.json 'j["missing"]==0 and j["extra"]==0'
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
"$VOXRIG" compare insect.nrrd rebuilt.nrrd --json >cmp.json && json_check cmp.json 'j["extra"]==0 and j["dice"]>0.85 and all(k in j for k in ("object","missing","extra","dice"))'
"$VOXRIG" skeleton insect.nrrd -o lossless.json --lossless -q && ok || bad "lossless"
"$VOXRIG" reconstruct lossless.json -o lossless.nii.gz -q && ok || bad "reconstruct nii.gz"
"$VOXRIG" compare insect.nrrd lossless.nii.gz --json >cmp2.json && json_check cmp2.json 'j["missing"]==0 and j["extra"]==0 and j["dice"]==1'
"$VOXRIG" info rebuilt.nrrd --json >ri.json && json_check ri.json 'j["type"]=="uint8" and j["max"]==1'
"$VOXRIG" skeleton insect.nrrd -o culled.json --cull 1.5 --json -q >cull.json && json_check cull.json 'j["components"]>1'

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

# pictures (issue #4): render, turntables, figure sheets, the report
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

# demo
expect_status 0 "" -- "$VOXRIG" demo -o demo -q
for f in insect.nrrd insect_tree.json insect_rest.nrrd insect_posed.json insect_posed.nrrd insect_posed.vdb summary.txt; do
  [[ -s demo/$f ]] && ok || bad "demo did not write $f"
done
"$VOXRIG" demo -o demo2 --json -q >demo.json && json_check demo.json '"timings" in j and j["rest_quality"]["extra"]==0 and j["posed_voxels"]>0'

echo "cli: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
