#!/usr/bin/env bash
# Builds the Blender add-on's zip (blender/sketch2mocap/), for Edit > Preferences > Add-ons >
# Install, or: blender -b --python-expr "import bpy; bpy.ops.preferences.addon_install(filepath='ZIP')"
#   scripts/blender-addon.sh [OUT.zip]        default build/sketch2mocap-blender.zip
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$root/build/sketch2mocap-blender.zip}"
case "$out" in /*) ;; *) out="$PWD/$out" ;; esac
mkdir -p "$(dirname "$out")"
stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
mkdir "$stage/sketch2mocap"
cp "$root"/blender/sketch2mocap/*.py "$stage/sketch2mocap/"
rm -f "$out"
(cd "$stage" && cmake -E tar cf "$out" --format=zip sketch2mocap)
echo "$out"
