// Pose matching: the CPU backend against the literal reference on seeded databases,
// the search finding the camera a sketch was drawn from, and the costs' basic promises.

#include <gtest/gtest.h>

#include "engine/match/cpu/cpu_matcher.h"
#include "engine/match/cpu/kernel.h"
#include "engine/match/pose_math.h"
#include "engine/match/reference_matcher.h"
#include "eval/eval.h"
#include "tests/synthetic.h"

namespace s2m::engine {
namespace {

// Same answer: the same ids in the same order, except that where the reference's
// neighbouring scores are within `tie` the two may swap; scores within `tol`.
void expect_same(const MatchResults& want, const MatchResults& got, float tol, float tie) {
  ASSERT_EQ(want.size(), got.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_NEAR(want.score[i], got.score[i], tol) << "rank " << i;
    if (want.snapshot[i] == got.snapshot[i]) continue;
    const bool near_tie = (i > 0 && want.score[i - 1] - want.score[i] < tie) ||
                          (i + 1 < want.size() && want.score[i] - want.score[i + 1] < tie);
    EXPECT_TRUE(near_tie) << "rank " << i << ": reference " << want.snapshot[i] << " (" << want.score[i] << "), got "
                          << got.snapshot[i] << " (" << got.score[i] << ")";
  }
}

class BackendAgreementTest : public ::testing::TestWithParam<Cost> {};

TEST_P(BackendAgreementTest, CpuMatchesReference) {
  const uint32_t seed = 20261213;
  SCOPED_TRACE("database seed " + std::to_string(seed));
  const core::Database db = testing::make_synthetic_database(seed, 12, 40);
  const auto ref = make_reference_matcher(db.snapshots, db.motion.clips.size());
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  MatchOptions opt;
  opt.cost = GetParam();
  for (int q = 0; q < 6; ++q) {
    const EvalQuery query = make_eval_query(db.snapshots, seed, q, 0.02, 0.04, 0.1);
    for (bool per_clip : {true, false}) {
      opt.per_clip = per_clip;
      for (int k : {1, 7, 30, 600}) {
        SCOPED_TRACE("query " + std::to_string(q) + " per_clip " + std::to_string(per_clip) + " k " + std::to_string(k));
        const MatchResults want = ref->match(query.sketch, k, opt);
        const MatchResults got = cpu->match(query.sketch, k, opt);
        expect_same(want, got, 2e-5f, 1e-4f);
        // The labelling agrees too, except where two labellings tie (a symmetric pose),
        // which the fast atan2 may break the other way: allow 1% of ranks.
        size_t compared = 0, differ = 0;
        for (size_t i = 0; i < want.size(); ++i) {
          EXPECT_EQ(want.snapshot[i] < 0, got.snapshot[i] < 0);
          if (want.snapshot[i] != got.snapshot[i] || want.snapshot[i] < 0) continue;
          ++compared;
          differ += want.labelling[i] != got.labelling[i];
        }
        EXPECT_LE(differ, compared / 100) << differ << " of " << compared << " labellings differ";
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Costs, BackendAgreementTest, ::testing::Values(Cost::kPoints, Cost::kAngle),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(PoseMatchTest, FindsTheDrawnSnapshotAndCamera) {
  const core::Database db = testing::make_synthetic_database(7, 20, 30);
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  MatchOptions opt;
  opt.per_clip = false;
  int exact = 0;
  const int n = 20;
  for (int q = 0; q < n; ++q) {
    const EvalQuery query = make_eval_query(db.snapshots, 7, q, 0.0, -1, 0.0);
    const MatchResults r = cpu->match(query.sketch, 3, opt);
    SCOPED_TRACE("query " + std::to_string(q));
    // The adaptive search can end in a neighbouring basin of the cost (4 of 200 exact
    // queries on the CMU corpus), but never far from a perfect fit.
    EXPECT_GT(r.score[0], 0.99f);
    float dy = std::abs(yaw_degrees(r.yaw[0]) - yaw_degrees(query.yaw));
    dy = std::min(dy, 360 - dy);
    if (r.snapshot[0] == query.snapshot && r.score[0] > 0.9999f && dy < 1.5f &&
        std::abs(degrees(r.pitch[0] - query.pitch)) < 1.5)
      ++exact;
  }
  EXPECT_GE(exact, n - 2) << "exact snapshot and camera (within 1.5 degrees) in " << exact << " of " << n;
}

TEST(PoseMatchTest, BothCostsScoreOneAtTheTrueCamera) {
  const core::Database db = testing::make_synthetic_database(8, 4, 10);
  for (Cost cost : {Cost::kPoints, Cost::kAngle}) {
    for (int q = 0; q < 10; ++q) {
      const EvalQuery query = make_eval_query(db.snapshots, 8, q, 0.0, -1, 0.0);
      const PreparedSketch p = prepare_sketch(query.sketch, cost);
      const Camera cam = camera_axes(query.yaw, query.pitch);
      std::array<glm::vec2, kBones> r;
      const core::SnapshotPose pose = db.snapshots.pose(static_cast<size_t>(query.snapshot));
      const float* x = pose.data();
      for (int b = 0; b < kBones; ++b) {
        const glm::vec3 v(x[kBoneJoint[b] * 3] - x[kBoneParent[b] * 3], x[kBoneJoint[b] * 3 + 1] - x[kBoneParent[b] * 3 + 1],
                          x[kBoneJoint[b] * 3 + 2] - x[kBoneParent[b] * 3 + 2]);
        r[b] = glm::vec2(glm::dot(cam.ex, v), glm::dot(cam.ey, v));
      }
      EXPECT_NEAR(score_projected(p, 0, r), 1.0f, 2e-4f) << to_string(cost) << " query " << q;
      // The other labellings compare the arms or legs crosswise and score less.
      EXPECT_LT(score_projected(p, 3, r), 0.9999f);
    }
  }
}

TEST(PoseMatchTest, MirroredSketchIsFoundWithSwappedSides) {
  const core::Database db = testing::make_synthetic_database(11, 5, 20);
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  EvalQuery q = make_eval_query(db.snapshots, 11, 3, 0.0, -1, 0.0);
  // Relabel the drawing: its left arm is the snapshot's right arm.
  Sketch2D swapped = q.sketch;
  for (int j = 0; j < core::kJoints; ++j) swapped.joints[j] = q.sketch.joints[relabel(j, 1)];
  MatchOptions opt;
  opt.per_clip = false;
  const MatchResults r = cpu->match(swapped, 1, opt);
  EXPECT_EQ(r.snapshot[0], q.snapshot);
  EXPECT_EQ(r.labelling[0], 1);
  EXPECT_GT(r.score[0], 0.999f);
}

TEST(PoseMatchTest, VectorCostIgnoresTheDrawingsScaleAndPosition) {
  const core::Database db = testing::make_synthetic_database(5, 4, 10);
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  const EvalQuery q = make_eval_query(db.snapshots, 5, 1, 0.01, -1, 0.0);
  Sketch2D moved = q.sketch;
  for (auto& p : moved.joints) p = p * 37.0f + glm::vec2(400, -300);
  MatchOptions opt;
  opt.per_clip = false;
  const MatchResults a = cpu->match(q.sketch, 5, opt), b = cpu->match(moved, 5, opt);
  EXPECT_EQ(a.snapshot, b.snapshot);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a.score[i], b.score[i], 1e-5);
}

TEST(PoseMatchTest, PadsWithMinusOneAndRejectsAnEmptySketch) {
  const core::Database db = testing::make_synthetic_database(3, 3, 4);
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  const EvalQuery q = make_eval_query(db.snapshots, 3, 0, 0.0, -1, 0.0);
  MatchOptions opt;
  const MatchResults r = cpu->match(q.sketch, 5, opt);  // 3 clips
  ASSERT_EQ(r.size(), 5u);
  EXPECT_GE(r.snapshot[2], 0);
  EXPECT_EQ(r.snapshot[3], -1);
  EXPECT_EQ(r.snapshot[4], -1);
  Sketch2D one_bone;
  one_bone.present[core::kPelvis] = one_bone.present[core::kLeftHip] = true;
  one_bone.joints[core::kLeftHip] = glm::vec2(1, 0);
  EXPECT_THROW(cpu->match(one_bone, 5, opt), std::exception);
}

TEST(PoseMatchTest, FastAtan2IsAccurate) {
  float worst = 0;
  for (int i = 0; i <= 2000; ++i) {
    const float a = static_cast<float>(i) / 2000 * static_cast<float>(M_PI);
    const float y = std::abs(std::sin(a)), x = std::cos(a);
    worst = std::max(worst, std::abs(cpu::atan2_nonneg(y, x) - std::atan2(y, x)));
  }
  EXPECT_LT(worst, 1e-6f);
  EXPECT_FLOAT_EQ(cpu::atan2_nonneg(0, -1), static_cast<float>(M_PI));
}

TEST(EvalTest, PoseErrorIsZeroForTheSamePoseAndBlindToLabelling) {
  const core::Database db = testing::make_synthetic_database(9, 3, 10);
  EXPECT_NEAR(pose_error(db.snapshots, 4, 4), 0.0, 0.05);
  EXPECT_GT(pose_error(db.snapshots, 0, 25), 5.0);
}

}  // namespace
}  // namespace s2m::engine
