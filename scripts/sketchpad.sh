#!/usr/bin/env bash
# Opens the sketch pad on the sample database: builds build/ when needed, indexes
# data/sample into build/out/sample.s2m once, then serves http://127.0.0.1:8080/ until
# Ctrl-C. Extra arguments go to `serve` (e.g. --port 9000, --backend cpu).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -d build ]; then
  cmake --build build -j"$(nproc)" --target sketch2mocap >/dev/null
else
  bash scripts/build.sh
fi
mkdir -p build/out
[ -f build/out/sample.s2m ] || build/app/sketch2mocap index data/sample -o build/out/sample.s2m -q
exec build/app/sketch2mocap serve build/out/sample.s2m "$@"
