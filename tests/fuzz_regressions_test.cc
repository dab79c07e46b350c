// Every input the fuzzers (fuzz/, scripts/fuzz.sh) found a bug with, replayed through the
// same target function, plus each target's generated seeds: none may crash, throw
// anything but the reader's InputError (the targets let that escape), or, in the
// sanitizer build (scripts/sanitize.sh), trip ASan or UBSan. An input whose outcome is
// known is also checked for its message (kExpected).

#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>

#include "fuzz/targets.h"
#include "tests/test_util.h"

namespace s2m::testing {
namespace {

namespace fs = std::filesystem;

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// tests/fuzz_regressions/<target>/<file>: part of the outcome once the bug is fixed
// ("" when the input must be accepted). Every file there must be listed.
const std::map<std::string, std::string> kExpected = {
    // A key with a byte that is not UTF-8: the parser's message quotes it, and writing that
    // message as JSON threw inside the error handler, so the answer was a 500.
    {"http/invalid_utf8_quoted_in_an_error.http", "400 {\"error\":\"query: not valid JSON: "},
    // "Frame Time: 500000.000" for 6 frames: the resampler stepped through 90 million
    // candidate times below one frame apart (6 s under ASan; libFuzzer's 20 s timeout under
    // load). Accepted, now at the cost of its 6 frames.
    {"bvh/huge_frame_time.bvh", ""},
};

TEST(FuzzRegressionTest, EveryFoundInputIsHandled) {
  const fs::path root = source_dir() / "tests" / "fuzz_regressions";
  size_t replayed = 0;
  for (const fuzz::Target& t : fuzz::targets()) {
    if (!fs::is_directory(root / t.name)) continue;
    for (const auto& e : fs::directory_iterator(root / t.name)) {
      const std::string key = std::string(t.name) + "/" + e.path().filename().string();
      SCOPED_TRACE(key);
      const std::string outcome = t.run(bytes_of(e.path()));
      const auto it = kExpected.find(key);
      if (it == kExpected.end()) {
        ADD_FAILURE() << "no expected outcome listed for " << key << " (it gave: " << outcome << ")";
        continue;
      }
      if (it->second.empty())
        EXPECT_EQ(outcome, "");
      else
        EXPECT_NE(outcome.find(it->second), std::string::npos) << "outcome: " << outcome;
      ++replayed;
    }
  }
  EXPECT_EQ(replayed, kExpected.size()) << "a listed regression input is missing from " << root;
}

// The seeds are real files, each accepted by its target, but for those named refused_*:
// a name map for another skeleton, a request the sketch pad must answer with a 4xx.
TEST(FuzzRegressionTest, SeedsAreAccepted) {
  TempDir dir;
  fuzz::write_seeds(dir.path());
  for (const fuzz::Target& t : fuzz::targets()) {
    size_t seeds = 0;
    for (const auto& e : fs::directory_iterator(dir / t.name)) {
      const std::string name = e.path().filename().string();
      const std::string outcome = t.run(bytes_of(e.path()));
      if (name.rfind("refused_", 0) == 0)
        EXPECT_TRUE(!outcome.empty() && (std::string(t.name) != "http" || outcome[0] == '4'))
            << t.name << "/" << name << ": " << outcome;
      else
        EXPECT_EQ(outcome, "") << t.name << "/" << name;
      ++seeds;
    }
    EXPECT_GT(seeds, 0u) << t.name;
  }
}

}  // namespace
}  // namespace s2m::testing
