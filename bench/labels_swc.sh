#!/usr/bin/env bash
# Label maps at connectomics scale: a neurite-like label map (voxrig generate neurites), its
# every-label skeleton trees as JSON beside its centrelines as SWC, and the centrelines of the SWC
# folder in one .vtp: wall time, peak memory and bytes written, one run each, and the SWC's
# quality (bench/swc_quality.py). kimimaro's figures are its own, on its hardware, printed beside.
#
# Usage: bench/labels_swc.sh path/to/voxrig [SIZE]     (SIZE 512 unless told: ~2,500 labels)
set -eu
VOXRIG=$(realpath "${1:?usage: labels_swc.sh path/to/voxrig [SIZE]}")
SIZE=${2:-512}
HERE=$(cd "$(dirname "$0")" && pwd)
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cd "$T"
"$VOXRIG" generate neurites --size "$SIZE" -o cells.nrrd -q
labels=$("$VOXRIG" info cells.nrrd --json | /usr/bin/python3 -c "import json,sys; print(len(json.load(sys.stdin)['labels']) - 1)")
row() {  # name, written path, command...: one line of the table
  local name=$1 out=$2
  shift 2
  /usr/bin/time -f "%e %M" -o t.txt "$@" >/dev/null
  read -r wall kb <t.txt
  printf '%-44s %8s %8s %10s\n' "$name" "$wall" "$((kb / 1024))" "$(du -sm "$out" | cut -f1)"
}
echo "neurites ${SIZE}^3: $labels labels (uint32, $((SIZE * SIZE * SIZE * 4 / 1048576)) MB)"
printf '%-44s %8s %8s %10s\n' "step" "wall s" "peak MB" "written MB"
for f in json swc; do
  row "skeleton --all-labels --format $f" $f "$VOXRIG" skeleton cells.nrrd --all-labels --format $f -o $f/ -q
done
row "skeleton --all-labels --format swc --dust 1000" dust "$VOXRIG" skeleton cells.nrrd --all-labels --format swc --dust 1000 -o dust/ -q
row "centerlines SWC_DIR -o all.vtp" all.vtp "$VOXRIG" centerlines swc -o all.vtp -q
if PYTHONPATH="$(dirname "$VOXRIG")/python" /usr/bin/python3 -c "import voxrig, scipy" 2>/dev/null; then
  echo "SWC quality: $(PYTHONPATH="$(dirname "$VOXRIG")/python" /usr/bin/python3 "$HERE/swc_quality.py" cells.nrrd swc --json)"
fi
echo "kimimaro (its own figures, its hardware; pinky40 512^3, 2,523 labels): 187 s on an Apple M1 (README);"
echo "  kimimaro 5.8 in a public comparison: 233 s on one core at 3.6 GiB, 108 s on 32 workers at 12.7 GiB"
