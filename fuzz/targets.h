#pragma once
// The fuzz targets: each feeds one input of arbitrary bytes to one reader, or to the
// sketch pad's HTTP dispatcher, and accepts only the reader's documented outcomes: a
// result, or core::InputError (a message naming file, line and field). Anything else is
// a finding: another exception escapes, the sanitizers abort, or (http) an answer is a
// 500, which the target turns into abort(). libFuzzer programs (fuzz/fuzzer_main.cc, run
// by scripts/fuzz.sh) and the normal test suite (tests/fuzz_regressions_test.cc, which
// replays tests/fuzz_regressions/<target>/ and the seeds) call the same functions.

#include <filesystem>
#include <span>
#include <string>
#include <string_view>

namespace s2m::fuzz {

struct Target {
  const char* name;  // "asf", "amc", "bvh", "name_map", "query", "timeline", "database", "image", "http"
  const char* what;  // one line for `scripts/fuzz.sh --list`
  // Runs one input; returns "" when it was accepted, else the InputError's message.
  std::string (*run)(std::string_view input);
};

std::span<const Target> targets();
const Target* find_target(std::string_view name);

// Writes every target's seed inputs to `dir`/<target>/, made from data/sample and
// data/sketches of the source tree (S2M_SOURCE_DIR): real files, short versions of
// them, and what our own writers make of them (a BVH, a database, HTTP requests).
void write_seeds(const std::filesystem::path& dir);

}  // namespace s2m::fuzz
