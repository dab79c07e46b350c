// The CPU kernel's pruning (engine/cpu): match() with the default cost searches in full
// only the snapshots whose upper bound reaches the k-th best score, and must return
// exactly what the exhaustive pass (score_all, then the top k) returns: the same clips
// and frames in the same order, the same scores, cameras and labellings. The bound
// itself must lie above every score the search finds.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "engine/match/cpu/cpu_matcher.h"
#include "engine/match/cpu/kernel.h"
#include "engine/match/pose_math.h"
#include "engine/match/reference_matcher.h"
#include "engine/match/scored.h"
#include "engine/sketch/query.h"
#include "eval/eval.h"
#include "indexer/collection.h"
#include "tests/synthetic.h"
#include "tests/test_util.h"

namespace s2m::engine {
namespace {

// Sketches to try on `db`: its own snapshots drawn with little and with much jitter and
// distortion (high and low k-th best scores), and `others` (drawn from elsewhere).
std::vector<Sketch2D> sketches_for(const core::SnapshotDb& db, uint32_t seed, int count,
                                   const std::vector<Sketch2D>& others = {}) {
  std::vector<Sketch2D> out = others;
  for (int q = 0; q < count; ++q) {
    out.push_back(make_eval_query(db, seed, q, 0.02, 0.04, 0.1).sketch);
    out.push_back(make_eval_query(db, seed + 1, q, 0.08, 0.15, 0.4).sketch);
  }
  return out;
}

// `s` without the joints of `drop`: partial drawings, whose four labellings weight the
// joints differently when the dropped parts are one-sided (one whitening each).
Sketch2D without(Sketch2D s, std::initializer_list<int> drop) {
  for (int j : drop) s.present[static_cast<size_t>(j)] = false;
  return s;
}

std::vector<Sketch2D> partial_sketches(const Sketch2D& full) {
  using namespace core;
  return {without(full, {kLeftShoulder, kLeftElbow, kLeftHandDummy, kLeftHand}),
          without(full, {kLeftKnee, kLeftFoot, kRightKnee, kRightFoot}),
          without(full, {kRightKnee, kRightFoot, kLeftElbow, kLeftHandDummy, kLeftHand, kHead, kUpperNeck})};
}

std::vector<Sketch2D> example_sketches() {
  std::vector<Sketch2D> out;
  for (const auto& entry : std::filesystem::directory_iterator(testing::source_dir() / "data" / "sketches"))
    for (const KeyPose& pose : read_query(entry.path().string()).poses) out.push_back(pose.skeleton);
  return out;
}

// match() against the exhaustive pass, field for field; returns how many of the
// comparisons searched fewer snapshots than there are.
int expect_pruned_equals_exhaustive(const core::Database& db, const std::vector<Sketch2D>& sketches,
                                    const std::vector<int>& ks) {
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  MatchOptions opt;
  int pruned = 0;
  for (size_t q = 0; q < sketches.size(); ++q) {
    const ScoredSnapshots all = cpu->score_all(sketches[q], opt);
    for (bool per_clip : {true, false}) {
      opt.per_clip = per_clip;
      for (int k : ks) {
        SCOPED_TRACE("sketch " + std::to_string(q) + " per_clip " + std::to_string(per_clip) + " k " +
                     std::to_string(k));
        const MatchResults want = select_top_k(all, db.snapshots, db.motion.clips.size(), k, per_clip);
        const MatchResults got = cpu->match(sketches[q], k, opt);
        pruned += cpu_last_searched(*cpu) < db.snapshots.size();
        EXPECT_EQ(want.size(), got.size());
        if (want.size() != got.size()) continue;
        for (size_t i = 0; i < want.size(); ++i) {
          EXPECT_EQ(want.snapshot[i], got.snapshot[i]) << "rank " << i;
          // The same kernel on the same block: the very same floats.
          EXPECT_EQ(want.score[i], got.score[i]) << "rank " << i;
          EXPECT_EQ(want.yaw[i], got.yaw[i]) << "rank " << i;
          EXPECT_EQ(want.pitch[i], got.pitch[i]) << "rank " << i;
          EXPECT_EQ(want.labelling[i], got.labelling[i]) << "rank " << i;
        }
      }
    }
  }
  return pruned;
}

// The largest amount by which a searched score exceeds its snapshot's bound (negative
// when every bound holds with room), over `sketches`, for both kernels; snapshots that
// score 0 (no camera sees a positive correlation) are left out, as they cannot fail.
float worst_bound_excess(const core::SnapshotDb& db, const std::vector<Sketch2D>& sketches) {
  const cpu::Blocks blocks = cpu::make_blocks(db);
  const auto cpu = make_cpu_matcher(db, 1);
  std::vector<cpu::BlockBound> generic(blocks.size()), best(blocks.size());
  float worst = -INFINITY;
  for (const Sketch2D& s : sketches) {
    const PreparedSketch p = prepare_sketch(s, Cost::kPoints);
    // Each labelling's whitening, by both builds.
    std::vector<cpu::Whitening> wg[4], wb[4];
    const cpu::Whitening *pg[4], *pb[4];
    for (int c = 0; c < 4; ++c) {
      wg[c].resize(blocks.size()), wb[c].resize(blocks.size());
      cpu::invert_blocks_generic(blocks.data(), blocks.size(), p.weight[c].data(), wg[c].data());
      cpu::best_invert()(blocks.data(), blocks.size(), p.weight[c].data(), wb[c].data());
      pg[c] = wg[c].data(), pb[c] = wb[c].data();
    }
    cpu::bound_blocks_generic(blocks.data(), pg, blocks.size(), p, generic.data());
    cpu::best_bound()(blocks.data(), pb, blocks.size(), p, best.data());
    const ScoredSnapshots all = cpu->score_all(s, MatchOptions{});
    for (size_t i = 0; i < db.size(); ++i) {
      const float g = generic[i / cpu::kLanes].bound[i % cpu::kLanes], b = best[i / cpu::kLanes].bound[i % cpu::kLanes];
      EXPECT_NEAR(g, b, 1e-5f * std::max(1.0f, std::abs(g))) << "snapshot " << i;
      if (all.score[i] > 0) worst = std::max({worst, all.score[i] - g, all.score[i] - b});
    }
  }
  return worst;
}

TEST(CpuPruningTest, SameTopKAsExhaustiveOnSeededData) {
  const uint32_t seed = 20261215;
  SCOPED_TRACE("database seed " + std::to_string(seed));
  const core::Database db = testing::make_synthetic_database(seed, 40, 120);
  const core::Database other = testing::make_synthetic_database(seed + 7, 4, 10);
  std::vector<Sketch2D> foreign;
  for (int q = 0; q < 3; ++q) foreign.push_back(make_eval_query(other.snapshots, seed, q, 0.02, 0.04, 0.1).sketch);
  for (const Sketch2D& p : partial_sketches(make_eval_query(db.snapshots, seed, 9, 0.02, 0.04, 0.1).sketch))
    foreign.push_back(p);
  const int pruned =
      expect_pruned_equals_exhaustive(db, sketches_for(db.snapshots, seed, 4, foreign), {1, 10, 30, 4000});
  // The comparison means something only if the bounds did skip snapshots.
  EXPECT_GT(pruned, 0) << "no query skipped a single snapshot";
}

TEST(CpuPruningTest, SameTopKAsExhaustiveOnTheSample) {
  const core::Database& db = testing::sample_database();
  const int pruned =
      expect_pruned_equals_exhaustive(db, sketches_for(db.snapshots, 11, 4, example_sketches()), {1, 10});
  EXPECT_GT(pruned, 0) << "no query skipped a single snapshot";
}

// Leaving clips out (MatchOptions::excluded_clips: a text filter, eval's
// leave-one-subject-out) keeps the bounds and returns what the exhaustive pass with the
// same mask returns, field for field.
TEST(CpuPruningTest, ExcludedClipsGiveTheExhaustiveAnswerOfTheRest) {
  const uint32_t seed = 20261220;
  SCOPED_TRACE("database seed " + std::to_string(seed));
  const core::Database db = testing::make_synthetic_database(seed, 40, 120);
  const size_t clips = db.motion.clips.size();
  const auto cpu = make_cpu_matcher(db.snapshots, clips);
  const auto reference = make_reference_matcher(db.snapshots, clips);
  // Every other clip, all but three, none, and all: blocks wholly and partly excluded.
  std::vector<std::vector<uint8_t>> masks(4, std::vector<uint8_t>(clips, 0));
  for (size_t c = 0; c < clips; ++c) masks[0][c] = c % 2, masks[1][c] = c >= 3, masks[3][c] = 1;
  std::vector<Sketch2D> sketches = sketches_for(db.snapshots, seed, 3);
  for (const Sketch2D& p : partial_sketches(sketches[0])) sketches.push_back(p);
  MatchOptions opt;
  int pruned = 0;
  for (size_t q = 0; q < sketches.size(); ++q) {
    const ScoredSnapshots all = cpu->score_all(sketches[q], opt);
    for (size_t mi = 0; mi < masks.size(); ++mi)
      for (bool per_clip : {true, false})
        for (int k : {1, 10, 40}) {
          SCOPED_TRACE("sketch " + std::to_string(q) + " mask " + std::to_string(mi) + " per_clip " +
                       std::to_string(per_clip) + " k " + std::to_string(k));
          opt.per_clip = per_clip;
          opt.excluded_clips = &masks[mi];
          const MatchResults want = select_top_k(all, db.snapshots, clips, k, per_clip, &masks[mi]);
          const MatchResults got = cpu->match(sketches[q], k, opt);
          pruned += cpu_last_searched(*cpu) < db.snapshots.size();
          EXPECT_EQ(want.snapshot, got.snapshot);
          EXPECT_EQ(want.score, got.score);
          EXPECT_EQ(want.yaw, got.yaw);
          EXPECT_EQ(want.pitch, got.pitch);
          EXPECT_EQ(want.labelling, got.labelling);
          if (q == 0 && k == 10) {  // the reference matcher honours the mask too
            const MatchResults ref = reference->match(sketches[q], k, opt);
            EXPECT_EQ(select_top_k(reference->score_all(sketches[q], opt), db.snapshots, clips, k, per_clip, &masks[mi])
                          .snapshot,
                      ref.snapshot);
            for (int32_t s : ref.snapshot)
              if (s >= 0) {
                EXPECT_EQ(masks[mi][static_cast<size_t>(db.snapshots.clip[static_cast<size_t>(s)])], 0);
              }
          }
        }
  }
  EXPECT_GT(pruned, 0) << "no query skipped a single snapshot";
  // A mask of the wrong length is refused, not read past its end.
  std::vector<uint8_t> short_mask(clips - 1, 0);
  opt.excluded_clips = &short_mask;
  EXPECT_THROW(cpu->match(sketches[0], 10, opt), std::invalid_argument);
  EXPECT_THROW(reference->match(sketches[0], 10, opt), std::invalid_argument);
}

TEST(CpuPruningTest, OtherCostsAndTinyDatabasesSearchEverything) {
  const core::Database db = testing::make_synthetic_database(5, 2, 3);  // six snapshots: one block
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  const Sketch2D sketch = make_eval_query(db.snapshots, 5, 0, 0.02, 0.04, 0.1).sketch;
  MatchOptions opt;
  const MatchResults want = select_top_k(cpu->score_all(sketch, opt), db.snapshots, 2, 5, true);
  const MatchResults got = cpu->match(sketch, 5, opt);
  EXPECT_EQ(want.snapshot, got.snapshot);
  EXPECT_EQ(want.score, got.score);
  EXPECT_EQ(cpu_last_searched(*cpu), db.snapshots.size());
  // k larger than the clips there are: nothing can be skipped, two results and padding.
  EXPECT_EQ(got.snapshot[2], -1);
  opt.cost = Cost::kAngle;
  EXPECT_EQ(select_top_k(cpu->score_all(sketch, opt), db.snapshots, 2, 5, true).snapshot,
            cpu->match(sketch, 5, opt).snapshot);
}

TEST(CpuPruningTest, BoundLiesAboveEveryScore) {
  const core::Database db = testing::make_synthetic_database(77, 20, 50);
  EXPECT_LT(worst_bound_excess(db.snapshots, sketches_for(db.snapshots, 77, 4, example_sketches())), 1e-5f);
  EXPECT_LT(worst_bound_excess(db.snapshots, partial_sketches(make_eval_query(db.snapshots, 77, 5, 0.02, 0.04, 0.1).sketch)),
            1e-5f);
  const core::Database& sample = testing::sample_database();
  EXPECT_LT(worst_bound_excess(sample.snapshots, sketches_for(sample.snapshots, 78, 4, example_sketches())), 1e-5f);
}

// The case: every frame of ../shared/mocap, the benchmark's database.
TEST(CpuPruningTest, SharedCorpusEveryFrame) {
  S2M_REQUIRE_SHARED_MOCAP();
  indexer::IndexOptions opt;
  opt.resample.method = core::ResampleMethod::kTime;
  opt.resample.snapshot_rate = 120;
  std::vector<indexer::Rejected> rejected;
  const auto files = indexer::find_motion_files({testing::shared_mocap()}, opt, rejected);
  const core::Database db = indexer::index_files(files, opt, {}).database;
  ASSERT_GT(db.snapshots.size(), 150000u);
  const std::vector<Sketch2D> sketches = sketches_for(db.snapshots, 42, 2, example_sketches());
  const int pruned = expect_pruned_equals_exhaustive(db, sketches, {10});
  EXPECT_GT(pruned, 0);
  const float worst = worst_bound_excess(db.snapshots, sketches);
  std::printf("worst score above its bound over %zu snapshots x %zu sketches: %g\n", db.snapshots.size(),
              sketches.size(), worst);
  EXPECT_LT(worst, 1e-5f);  // a tenth of the margin match() prunes with
}

}  // namespace
}  // namespace s2m::engine
