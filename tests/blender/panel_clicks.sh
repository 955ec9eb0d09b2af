#!/usr/bin/env bash
# Run under xvfb-run by test_addon.sh: opens BLEND in a real Blender window with check_panel.py,
# and clicks down the sidebar's tab strip (xdotool) until the voxrig tab's panel has drawn and
# check_panel.py has saved OUT/panel.png and OUT/panel.json.
set -u
BLEND=$1 OUT=$2 HERE=$(cd "$(dirname "$0")" && pwd)
blender "$BLEND" --python "$HERE/check_panel.py" -- --out "$OUT" >"$OUT/gui.log" 2>&1 &
pid=$!
for _ in $(seq 100); do [[ -s $OUT/region.json ]] && break; sleep 0.2; done
[[ -s $OUT/region.json ]] || { echo "no window" >&2; kill $pid; exit 1; }
read -r tab_x top <<<"$(/usr/bin/python3 -c "
import json; r = json.load(open('$OUT/region.json'))
win_h = r['window'][3]; x, y, w, h = r['region']
print(int(r['tab_x']), int(win_h - (y + h)))")"
wid=$(xdotool search --sync --onlyvisible --name "Blender" | head -1)
for k in $(seq 0 24); do
  [[ -s $OUT/panel.json ]] && break
  xdotool mousemove --window "$wid" "$tab_x" $((top + 20 + 18 * k)) click 1
  sleep 0.6
done
for _ in $(seq 50); do kill -0 $pid 2>/dev/null || break; sleep 0.2; done
kill $pid 2>/dev/null
[[ -s $OUT/panel.json && -s $OUT/panel.png ]]
