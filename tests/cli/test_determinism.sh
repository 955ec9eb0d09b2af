#!/usr/bin/env bash
# Every command that writes a file writes the same bytes with 1 and with 2 worker threads, and
# again on a second run: volumes (NRRD, NIfTI, MetaImage, VDB), tree files, PNG, GIF, MP4, BVH,
# glb and HTML. Each command runs three times (--threads 1, 2, 2) in folders of its own.
set -u
VOXRIG=$(realpath "$1")
source "$(dirname "$0")/../testlib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1
mkdir in
I=$T/in
"$VOXRIG" generate insect -o in/insect.nrrd -q
"$VOXRIG" generate phantom -o in/phantom.nrrd -q
"$VOXRIG" skeleton in/insect.nrrd -o in/tree.json -q
"$VOXRIG" skeleton in/phantom.nrrd --threshold 100 -o in/ptree.json -q
leg=$("$VOXRIG" joints in/tree.json --json | $PY -c "import json,sys; print([x['name'] for x in json.load(sys.stdin)['joints'] if x['kind']=='bend'][0])")
cat >in/pose.json <<JSON
{"rotations": [{"joint": "$leg", "axis": [1, 0, 0], "angle": 40}], "edits": [{"type": "bulge", "node": 0, "factor": 1.2, "falloff": 8}]}
JSON
cat >in/anim.json <<JSON
{"format": "voxrig-animation", "version": 1, "fps": 8,
 "keyframes": [{"time": 0, "pose": {}}, {"time": 0.5, "pose": {"rotations": [{"joint": "$leg", "axis": [1, 0, 0], "angle": 50}]}}]}
JSON

n=0
# same OUTPUT COMMAND...: COMMAND writes OUTPUT (a file or folder) in the current folder.
same() {
  local out=$1
  shift
  n=$((n + 1))
  local d=$T/run$n
  for r in t1 t2 t2b; do
    mkdir -p "$d/$r"
    (cd "$d/$r" && "$VOXRIG" "$@" --threads "${r:1:1}" -q >stdout.txt 2>stderr.txt) || {
      bad "$* failed with --threads ${r:1:1}: $(cat "$d/$r/stderr.txt")"
      return
    }
  done
  if [[ ! -e $d/t1/$out ]]; then bad "$*: wrote no $out"; return; fi
  # Measured times are the one thing allowed to differ: report cells marked class="timing" and
  # the "seconds" section that ends the demo's summary.txt.
  for r in t1 t2 t2b; do
    find "$d/$r" \( -name '*.html' -o -name summary.txt \) -print0 | while IFS= read -r -d '' f; do
      sed -i -e 's|<td class="timing">[^<]*</td>|<td class="timing"></td>|g' -e '/^  seconds$/,$d' "$f"
    done
  done
  if diff -r "$d/t1/$out" "$d/t2/$out" >/dev/null && diff -r "$d/t2/$out" "$d/t2b/$out" >/dev/null; then
    ok
  else
    bad "$*: $out differs between runs ($(diff -rq "$d/t1/$out" "$d/t2/$out" | head -3 | tr '\n' ' '))"
  fi
}

same insect.nrrd generate insect -o insect.nrrd
same trachea.vdb generate trachea -o trachea.vdb
same phantom.nii.gz generate phantom -o phantom.nii.gz
same c.mha convert "$I/phantom.nrrd" -o c.mha
same m.vdb convert "$I/phantom.nrrd" --threshold 100 -o m.vdb
same d.nrrd distance "$I/insect.nrrd" -o d.nrrd
same dp.nrrd distance "$I/insect.nrrd" --method peel -o dp.nrrd
same de.nii.gz distance "$I/insect.nrrd" --metric euclidean -o de.nii.gz
same s.json skeleton "$I/insect.nrrd" -o s.json
same sl.json skeleton "$I/insect.nrrd" --lossless -o sl.json
same se.json skeleton "$I/insect.nrrd" --metric euclidean --lossless -o se.json
same sc.json skeleton "$I/insect.nrrd" --cull 1.5 -o sc.json
same sa.json skeleton "$I/phantom.nrrd" --threshold 100 --spacing 1,1,2 -o sa.json
same r.nrrd reconstruct "$I/tree.json" -o r.nrrd
same rv.nrrd reconstruct "$I/ptree.json" --values "$I/phantom.nrrd" -o rv.nrrd
same posed.json pose "$I/tree.json" --pose "$I/pose.json" -o posed.json
same posedb.json pose "$I/tree.json" --pose "$I/pose.json" --blend -o posedb.json
same frames animate "$I/tree.json" --anim "$I/anim.json" -o frames
same framesn animate "$I/tree.json" --anim "$I/anim.json" -o framesn --format nrrd --blend
same a.mp4 animate "$I/tree.json" --anim "$I/anim.json" -o fv --format nrrd --render a.mp4 --size 96x96
same rig.bvh export "$I/tree.json" --anim "$I/anim.json" -o rig.bvh
same rig.glb export "$I/tree.json" --anim "$I/anim.json" -o rig.glb
same path.json path "$I/tree.json" -o path.json
same fly.mp4 path "$I/tree.json" -o fp.json --step 2 --fly-through fly.mp4 --size 96x64
same cam.glb path "$I/tree.json" -o fc.json --camera cam.glb
same net.vtp centerlines "$I/tree.json" -o net.vtp --csv net.csv
same tree.swc export "$I/tree.json" -o tree.swc
same tree.vtp export "$I/tree.json" -o tree.vtp
same tree.mrk.json export "$I/tree.json" -o tree.mrk.json
same graph.json joints "$I/tree.json" --graph graph.json
same r.png render "$I/insect.nrrd" -o r.png --size 160x120
same rs.png render "$I/insect.nrrd" -o rs.png --skeleton "$I/tree.json" --size 160x160
same rd.png render "$I/phantom.nrrd" -o rd.png --mode dvr --perspective --size 128x128
same rm.png render "$I/phantom.nrrd" -o rm.png --mode mip --size 128x128
same spin.gif render "$I/insect.nrrd" --turntable 4 -o spin.gif --size 64x64
same spin.mp4 render "$I/insect.nrrd" --turntable 4 -o spin.mp4 --size 64x64
same f.png figure thinness "$I/insect.nrrd" -o f.png --values 2.0,2.6
same fa.png figure alpha "$I/insect.nrrd" -o fa.png --values 0.5,0.9
same report.html report "$I/insect.nrrd" -o report.html
same demo demo -o demo

echo "determinism: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
