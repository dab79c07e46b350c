#!/usr/bin/env bash
# Installs, builds and runs the main job on the embedded sample: index data/sample
# into a database and print its summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
app=build/app/sketch2mocap
out=build/out
mkdir -p "$out"
"$app" index data/sample -o "$out/sample.s2m"
"$app" info "$out/sample.s2m" --clips
# A sketched walking pose against the sample: the walk clip should come first.
"$app" query "$out/sample.s2m" data/sketches/walk.json --top 5
