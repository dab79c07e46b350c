#!/usr/bin/env bash
# The unit suite under AddressSanitizer and UndefinedBehaviorSanitizer: a second build in
# build-sanitize/ (CMake option S2M_SANITIZE=address,undefined; -O1 with line tables and
# assertions on, no benchmarks), then the whole unit program s2m_tests (every test but the
# browser's, s2m_e2e: Chromium is not ours to sanitize). Any report aborts the shard that
# made it, and the output names the test.
# CI runs this after scripts/test.sh (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" \
  -DS2M_SANITIZE=address,undefined -DS2M_BUILD_BENCH=OFF >/dev/null
cmake --build build-sanitize -j"$(nproc)"
cd build-sanitize
# LeakSanitizer is on (lavapipe and the validation layer leak nothing it sees), with one
# suppression: assimp's own leak on one real FBX (scripts/lsan-suppressions.txt says
# which); the programs the tests start (sketch2mocap) run under the same options.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1"
export LSAN_OPTIONS="suppressions=$PWD/../scripts/lsan-suppressions.txt:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# The whole unit program in one process per core (gtest shards), not one process per test
# as CTest runs it: every test process would index the sample again at sanitizer speed.
# The browser test (s2m_e2e) is not part of it.
shards=$(nproc)
start=$(date +%s)
pids=()
for ((i = 0; i < shards; i++)); do
  GTEST_TOTAL_SHARDS=$shards GTEST_SHARD_INDEX=$i tests/s2m_tests >"shard$i.log" 2>&1 &
  pids+=($!)
done
status=0
for ((i = 0; i < shards; i++)); do
  if wait "${pids[$i]}"; then
    tail -n 1 "shard$i.log"
  else
    status=1
    echo "sanitize: shard $i of $shards failed:"
    cat "shard$i.log"
  fi
done
echo "sanitize: $shards shards in $(($(date +%s) - start)) s, exit $status"
exit $status
