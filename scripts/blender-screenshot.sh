#!/usr/bin/env bash
# Remakes docs/blender-addon.png: Blender under Xvfb with the add-on (scripts/blender-addon.sh)
# talking to `sketch2mocap serve` on data/sample. Needs a build (build/app/sketch2mocap) and
# xvfb (scripts/install-deps.sh xvfb xauth); not part of CI.
#   scripts/blender-screenshot.sh [OUT.png]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$root/docs/blender-addon.png}"
case "$out" in /*) ;; *) out="$PWD/$out" ;; esac
work="$(mktemp -d)"
trap 'kill "$server" 2>/dev/null || true; rm -rf "$work"' EXIT
"$root/build/app/sketch2mocap" index "$root/data/sample" -o "$work/sample.s2m" -q
"$root/build/app/sketch2mocap" serve "$work/sample.s2m" --port 0 --backend cpu >"$work/serve.log" 2>&1 &
server=$!
for _ in $(seq 100); do grep -q "serving the sketch pad" "$work/serve.log" && break; sleep 0.1; done
url="$(grep -o 'http://127.0.0.1:[0-9]*' "$work/serve.log")"
bash "$root/scripts/blender-addon.sh" "$work/sketch2mocap.zip" >/dev/null
BLENDER_USER_CONFIG="$work/config" BLENDER_USER_SCRIPTS="$work/scripts" \
  xvfb-run -a -s "-screen 0 1500x900x24" \
  blender --factory-startup --enable-event-simulate --window-geometry 0 0 1500 900 --python "$root/blender/screenshot.py" -- \
  "$work/sketch2mocap.zip" "$url" "$root/data/sketches/walk.json" "$out"
echo "$out"
