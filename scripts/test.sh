#!/usr/bin/env bash
# Installs, builds and runs the whole test suite (GoogleTest through CTest).
# Tests that need ../shared/mocap or a Vulkan device say so and skip when they are absent;
# the browser test (s2m_e2e) skips without Chromium or tests/e2e/node_modules.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
bash scripts/install-e2e.sh   # node, npm ci in tests/e2e: the sketch pad's browser test
cd build
ctest --output-on-failure -j"$(nproc)" --timeout 900
