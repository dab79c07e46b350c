#!/usr/bin/env bash
# Fuzzing the readers and the sketch pad's HTTP handler (fuzz/targets.h) with libFuzzer,
# built with clang, AddressSanitizer and UndefinedBehaviorSanitizer in build-fuzz/ (its
# own build: CI's builds are not instrumented; CI replays the regressions and seeds
# through tests/fuzz_regressions_test.cc instead).
#
#   scripts/fuzz.sh --list                      the targets, with what each reads
#   scripts/fuzz.sh TARGET SECONDS [FLAGS...]   fuzz TARGET for SECONDS (libFuzzer FLAGS after)
#   scripts/fuzz.sh all SECONDS                 every target in turn, SECONDS each
#   scripts/fuzz.sh --coverage TARGET           edges of each of our source files its corpus reaches
#
# Seeds are generated from data/sample and data/sketches (build-fuzz/seeds/TARGET); the
# corpus grows in build-fuzz/corpus/TARGET and is kept between runs; a crashing input is
# written to build-fuzz/crashes/TARGET/. Once its bug is fixed, copy it to
# tests/fuzz_regressions/TARGET/ and list its expected outcome in
# tests/fuzz_regressions_test.cc. Each run appends "target runs cov ft corpus seconds" to
# build-fuzz/summary.tsv. The machine is shared: long runs go under `nice -n 10`.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
build=$root/build-fuzz

usage() {
  echo "usage: scripts/fuzz.sh --list | TARGET SECONDS [libFuzzer flags...] | all SECONDS | --coverage TARGET" >&2
  exit 2
}
[ $# -ge 1 ] || usage

# clang and its runtimes (libFuzzer, the sanitizers) on top of the usual dependencies.
bash scripts/install-deps.sh clang libclang-rt-14-dev >&2
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S . -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_CXX_FLAGS_DEBUG="-O1 -gline-tables-only" -DS2M_FUZZ=ON -DS2M_SANITIZE=address,undefined \
    -DS2M_BUILD_TESTS=OFF -DS2M_BUILD_BENCH=OFF >/dev/null
fi
jobs=$(nproc)
[ "$jobs" -gt 2 ] && jobs=2

if [ "$1" = "--list" ]; then
  cmake --build "$build" -j"$jobs" --target s2m_fuzz_seeds >/dev/null
  "$build/fuzz/s2m_fuzz_seeds" --list
  exit 0
fi
[ $# -ge 2 ] || usage
if [ "$1" = "--coverage" ]; then
  # The corpus replayed once; libFuzzer's per-function edge counts summed per file. The
  # edges include the sanitizers' checks, whose failure branches a correct program never
  # takes, so the shares are lower bounds.
  ASAN_OPTIONS=detect_leaks=0 "$build/fuzz/s2m_fuzz_$2" -runs=0 -print_coverage=1 "$build/corpus/$2" 2>&1 |
    awk -v root="$root/" '/^(COVERED|UNCOVERED)_FUNC:/ {
      split($5, e, "/"); file = $NF; sub(/:[0-9]+$/, "", file)
      while (sub(/[^\/]+\/\.\.\//, "", file)) {}
      if (index(file, root) != 1 || file ~ /\/fuzz\//) next
      file = substr(file, length(root) + 1); hit[file] += e[1]; all[file] += e[2]
    } END { for (f in all) if (hit[f] > 0) printf "%-28s %6d / %6d edges  %5.1f%%\n", f, hit[f], all[f], 100 * hit[f] / all[f] }' |
    sort -k5 -rn
  exit 0
fi
target=$1 seconds=$2
shift 2
if [ "$target" = "all" ]; then
  for t in $("$0" --list | cut -d' ' -f1); do "$0" "$t" "$seconds" "$@"; done
  exit 0
fi

cmake --build "$build" -j"$jobs" --target s2m_fuzz_seeds "s2m_fuzz_$target"
rm -rf "$build/seeds"
"$build/fuzz/s2m_fuzz_seeds" "$build/seeds"
[ -d "$build/seeds/$target" ] || { echo "no fuzz target $target (scripts/fuzz.sh --list)" >&2; exit 2; }
mkdir -p "$build/corpus/$target" "$build/crashes/$target" "$build/logs"
dirs=("$build/corpus/$target" "$build/seeds/$target")
[ -d "tests/fuzz_regressions/$target" ] && dirs+=("tests/fuzz_regressions/$target")
case $target in
  asf | amc) dict=fuzz/dicts/asf.dict ;;
  bvh) dict=fuzz/dicts/bvh.dict ;;
  http) dict=fuzz/dicts/http.dict ;;
  database | image) dict="" ;;
  *) dict=fuzz/dicts/json.dict ;;
esac
flags=(-max_total_time="$seconds" -print_final_stats=1 -timeout=20 -rss_limit_mb=2048
  -artifact_prefix="$build/crashes/$target/")
[ -n "$dict" ] && flags+=(-dict="$dict")
log=$build/logs/$target.log
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
set +e
"$build/fuzz/s2m_fuzz_$target" "${flags[@]}" "$@" "${dirs[@]}" 2>&1 | tee "$log" | grep -E "^#[0-9]+ +(INITED|DONE|pulse)|ERROR|SUMMARY|==[0-9]+==|Test unit written|stat::"
status=${PIPESTATUS[0]}
set -e
runs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || true)
last=$(grep -E '^#[0-9]+' "$log" | grep 'cov:' | tail -1)
cov=$(echo "$last" | grep -o 'cov: [0-9]*' | grep -o '[0-9]*$' || true)
ft=$(echo "$last" | grep -o 'ft: [0-9]*' | grep -o '[0-9]*$' || true)
corpus=$(find "$build/corpus/$target" -type f | wc -l)
printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$target" "${runs:-?}" "${cov:-?}" "${ft:-?}" "$corpus" "$seconds" >>"$build/summary.tsv"
echo "fuzz $target: ${runs:-?} runs, cov ${cov:-?}, ft ${ft:-?}, corpus $corpus (exit $status)"
exit "$status"
