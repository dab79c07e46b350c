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
# Fit the estimate of each result's pose error on the sample's own leave-out queries
# (written beside it as sample.s2m.calibration.json; the tables then show "~error").
"$app" eval "$out/sample.s2m" --leave-out each --input strokes --queries 40 --cost points --calibrate > /dev/null
# A sketched walking pose against the sample: the walk clip should come first.
"$app" query "$out/sample.s2m" data/sketches/walk.json --top 5
# Two key poses, and a pose with the path its hand travels drawn beside it.
"$app" query "$out/sample.s2m" data/sketches/two_poses.json --top 3
"$app" query "$out/sample.s2m" data/sketches/walk_with_hand_curve.json --top 3
# Blend the query's top three results into one animation: BVH for Blender, a contact
# sheet seen from the camera the query matched, and a reference sheet for 2D animators.
"$app" query "$out/sample.s2m" data/sketches/walk.json --top 3 --json > "$out/walk-query.json"
"$app" blend "$out/sample.s2m" --from-query "$out/walk-query.json" --top 3 -o "$out/blend.bvh" \
  --save-timeline "$out/blend-timeline.json"
"$app" render "$out/blend.bvh" --from-query "$out/walk-query.json" -o "$out/blend.png"
"$app" render "$out/sample.s2m" --timeline "$out/blend-timeline.json" --sheet -o "$out/blend-sheet.png"
echo "wrote $out/blend.bvh, $out/blend.png and $out/blend-sheet.png"
echo "the sketch pad on this sample: bash scripts/sketchpad.sh  (then open http://127.0.0.1:8080/)"
