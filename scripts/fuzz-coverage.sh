#!/usr/bin/env bash
# Line coverage of our sources by the fuzz corpora that scripts/fuzz.sh grew
# (build-fuzz/corpus/TARGET): a second build, build-fuzz-cov/, with clang's source-based
# coverage and no sanitizers, replays every corpus once (libFuzzer -runs=0) and
# llvm-cov reports the lines each reader's files had run, all targets merged.
#   scripts/fuzz-coverage.sh [FILE...]   (default: the files the targets are about)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
build=$root/build-fuzz-cov
bash scripts/install-deps.sh clang libclang-rt-14-dev llvm-14 >&2
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S . -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_CXX_FLAGS_DEBUG="-O1 -fprofile-instr-generate -fcoverage-mapping" \
    -DCMAKE_EXE_LINKER_FLAGS="-fprofile-instr-generate" -DS2M_FUZZ=ON \
    -DS2M_BUILD_TESTS=OFF -DS2M_BUILD_BENCH=OFF >/dev/null
fi
targets=$(ls "$root/build-fuzz/corpus")
jobs=$(nproc)
[ "$jobs" -gt 2 ] && jobs=2
cmake --build "$build" -j"$jobs" $(for t in $targets; do echo --target "s2m_fuzz_$t"; done) >/dev/null
rm -rf "$build/profiles"
mkdir -p "$build/profiles"
binaries=()
for t in $targets; do
  # The seeds too: libFuzzer keeps in the corpus only what they did not already cover.
  dirs=("$root/build-fuzz/corpus/$t")
  [ -d "$root/build-fuzz/seeds/$t" ] && dirs+=("$root/build-fuzz/seeds/$t")
  LLVM_PROFILE_FILE="$build/profiles/$t.profraw" "$build/fuzz/s2m_fuzz_$t" -runs=0 "${dirs[@]}" \
    >"$build/profiles/$t.log" 2>&1
  binaries+=("$build/fuzz/s2m_fuzz_$t")
done
llvm-profdata merge -sparse "$build"/profiles/*.profraw -o "$build/profiles/all.profdata"
files=("$@")
if [ ${#files[@]} -eq 0 ]; then
  files=(indexer/asf_amc.cc indexer/bvh.cc indexer/text.cc indexer/name_map.cc indexer/builder.cc indexer/resample.cc
    core/database.cc core/json_text.cc engine/sketch/query.cc app/timeline_io.cc viewer/timeline.cc app/server_api.cc
    app/sketch_pad.cc)
fi
objects=()
for b in "${binaries[@]:1}"; do objects+=(-object "$b"); done
llvm-cov report "${binaries[0]}" "${objects[@]}" -instr-profile="$build/profiles/all.profdata" \
  "${files[@]/#/$root/}" | sed "s|$root/||"
