#!/usr/bin/env bash
# Installs, builds and runs the whole test suite (GoogleTest through CTest).
# Tests that need ../shared/mocap or a Vulkan device say so and skip when they are absent.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
cd build
ctest --output-on-failure -j"$(nproc)" --timeout 900
