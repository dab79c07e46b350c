// Typical similarity (engine/rank/hubness.h), the ranking ablation eval --hub-weight measures.

#include <gtest/gtest.h>

#include "engine/rank/hubness.h"
#include "indexer/collection.h"
#include "tests/test_util.h"

namespace s2m::engine {
namespace {

const core::Database& sample() { return testing::sample_database(); }

MatchOptions options() {
  MatchOptions mo;
  mo.per_clip = true;
  return mo;
}

TEST(HubnessTest, TypicalSimilarityIsAMeanOfScoresAndSeeded) {
  const core::Database& db = sample();
  const auto m = make_matcher(db.snapshots, db.motion, Backend::kCpu);
  HubnessOptions h;
  h.references = 24;
  h.neighbours = 4;
  const std::vector<float> a = typical_similarity(db, *m, options(), h);
  ASSERT_EQ(a.size(), db.snapshots.size());
  for (float v : a) {
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 1.0f);
  }
  EXPECT_EQ(typical_similarity(db, *m, options(), h), a);
  h.seed = 2;
  EXPECT_NE(typical_similarity(db, *m, options(), h), a);
}

TEST(HubnessTest, ReferencesComeOnlyFromSearchedClipsAndNeverScoreTheirOwnClip) {
  const core::Database& db = sample();
  const auto m = make_matcher(db.snapshots, db.motion, Backend::kCpu);
  // Only clip 0 may give references: its own snapshots are then never reached.
  std::vector<uint8_t> excluded(db.motion.clips.size(), 1);
  excluded[0] = 0;
  HubnessOptions h;
  h.references = 16;
  h.neighbours = 3;
  const std::vector<float> t = typical_similarity(db, *m, options(), h, &excluded);
  for (size_t s = 0; s < db.snapshots.size(); ++s) {
    if (db.snapshots.clip[s] == 0) EXPECT_EQ(t[s], 0.0f) << s;
    else EXPECT_GT(t[s], 0.0f) << s;
  }
}

TEST(HubnessTest, SuppressionSubtractsTheWeightedTypicalScore) {
  ScoredSnapshots s;
  s.resize(3);
  s.score = {0.9f, 0.8f, 0.7f};
  suppress_hubs(s, {0.5f, 0.0f, 1.0f}, 0.2f);
  EXPECT_FLOAT_EQ(s.score[0], 0.8f);
  EXPECT_FLOAT_EQ(s.score[1], 0.8f);
  EXPECT_FLOAT_EQ(s.score[2], 0.5f);
  EXPECT_THROW(suppress_hubs(s, {0.1f}, 1.0f), std::invalid_argument);
  HubnessOptions bad;
  bad.neighbours = 0;
  const auto m = make_matcher(sample().snapshots, sample().motion, Backend::kCpu);
  EXPECT_THROW(typical_similarity(sample(), *m, options(), bad), std::invalid_argument);
}

}  // namespace
}  // namespace s2m::engine
