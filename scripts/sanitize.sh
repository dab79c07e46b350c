#!/usr/bin/env bash
# The unit suite under AddressSanitizer and UndefinedBehaviorSanitizer: a second build in
# build-sanitize/ (CMake option S2M_SANITIZE=address,undefined; -O1 with line tables and
# assertions on, no benchmarks), then every CTest test except the browser's (s2m_e2e:
# Chromium is not ours to sanitize). Any report aborts the test that caused it.
# CI runs this after scripts/test.sh (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" \
  -DS2M_SANITIZE=address,undefined -DS2M_BUILD_BENCH=OFF >/dev/null
cmake --build build-sanitize -j"$(nproc)"
cd build-sanitize
# Leaks are checked in our code only: the Vulkan loader, Mesa's lavapipe and the
# validation layer keep allocations alive until exit (scripts/lsan.supp).
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1"
export LSAN_OPTIONS="suppressions=$PWD/../scripts/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --output-on-failure -j"$(nproc)" --timeout 900 -E '^s2m_e2e$'
