// The Vulkan backend against the CPU backend, the reference for "the same answer": on
// a database built from a printed seed, the same snapshots in the same order except
// where the CPU's own scores are within kTieTolerance, scores within kScoreTolerance,
// the same camera except where two cameras score alike, identical padding, and not one
// validation message. With no Vulkan device the tests are skipped and say why (set
// S2M_REQUIRE_VULKAN=1 to make that a failure, as CI on lavapipe does); S2M_TEST_SEED
// replaces the seed.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <glm/geometric.hpp>
#include <iostream>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>

#include "engine/match/cpu/cpu_matcher.h"
#include "engine/match/pose_math.h"
#include "engine/match/vulkan/vulkan_matcher.h"
#include "eval/eval.h"
#include "tests/synthetic.h"
#include "tests/vulkan_fixture.h"

namespace s2m::engine {
namespace {

constexpr float kTieTolerance = 1e-5f;    // CPU scores this close rank either way
constexpr float kScoreTolerance = 1e-4f;  // GPU score vs CPU score of the same rank
constexpr float kAngleTolerance = 0.5f;   // degrees, camera yaw and pitch

uint32_t test_seed(uint32_t fallback) {
  const char* s = std::getenv("S2M_TEST_SEED");
  return s && *s ? static_cast<uint32_t>(std::stoul(s)) : fallback;
}

// A validating Vulkan matcher, or null with the reason when this machine has no Vulkan.
// Any other failure (a failed call, a bad shader) propagates and fails the test.
std::unique_ptr<Matcher> try_make_vulkan(const core::SnapshotDb& db, size_t clips, std::string& why) {
  try {
    return make_vulkan_matcher(db, clips, VulkanOptions{.validation = true});
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    if (what.rfind("no Vulkan", 0) != 0) throw;
    why = "no usable Vulkan device: " + what;
    return nullptr;
  }
}

#define S2M_VULKAN_MATCHER_OR_SKIP(matcher, db, clips)       \
  std::unique_ptr<Matcher> matcher;                          \
  do {                                                       \
    std::string why_;                                        \
    matcher = try_make_vulkan((db), (clips), why_);          \
    S2M_SKIP_WITHOUT_VULKAN(matcher, why_);                  \
  } while (0)

// Every test must leave the validation layer silent, destruction included.
using VulkanMatcherTest = testing::SilentValidationTest;

// The score of snapshot `s` seen from the camera a result reports, by the shared
// arithmetic of engine/match/pose_math.h: the GPU's camera must really give the GPU's score.
float rescore(const core::SnapshotDb& db, const PreparedSketch& p, int32_t s, float yaw, float pitch, int labelling) {
  const Camera cam = camera_axes(yaw, pitch);
  const core::SnapshotPose pose = db.pose(static_cast<size_t>(s));
  const float* pos = pose.data();
  std::array<glm::vec2, kBones> r;
  for (int b = 0; b < kBones; ++b) {
    const float* j = pos + kBoneJoint[b] * 3;
    const float* q = pos + kBoneParent[b] * 3;
    const glm::vec3 v(j[0] - q[0], j[1] - q[1], j[2] - q[2]);
    r[b] = glm::vec2(glm::dot(cam.ex, v), glm::dot(cam.ey, v));
  }
  return score_projected(p, labelling, r);
}

float yaw_difference(float a, float b) {
  const float d = std::fmod(std::abs(a - b), 360.0f);
  return std::min(d, 360.0f - d);
}

// Compares one query's answers. `cpu_score` is the CPU's score of every snapshot.
void expect_same_answer(const core::SnapshotDb& db, const Sketch2D& sketch, const MatchOptions& options,
                        const MatchResults& cpu, const MatchResults& gpu, const std::vector<float>& cpu_score) {
  ASSERT_EQ(gpu.size(), cpu.size());
  const PreparedSketch prepared = prepare_sketch(sketch, options.cost);
  std::set<int32_t> seen_snapshots, seen_clips;
  int camera_ties = 0;
  for (size_t i = 0; i < cpu.size(); ++i) {
    SCOPED_TRACE("rank " + std::to_string(i) + ": cpu snapshot " + std::to_string(cpu.snapshot[i]) + " score " +
                 std::to_string(cpu.score[i]) + ", vulkan snapshot " + std::to_string(gpu.snapshot[i]) + " score " +
                 std::to_string(gpu.score[i]));
    if (cpu.snapshot[i] < 0) {
      // Padding exactly as MatchResults::resize makes it.
      EXPECT_EQ(gpu.snapshot[i], -1);
      EXPECT_EQ(gpu.score[i], 0.0f);
      EXPECT_EQ(gpu.yaw[i], 0.0f);
      EXPECT_EQ(gpu.pitch[i], 0.0f);
      EXPECT_EQ(gpu.labelling[i], 0);
      continue;
    }
    ASSERT_GE(gpu.snapshot[i], 0);
    ASSERT_LT(static_cast<size_t>(gpu.snapshot[i]), db.size());
    EXPECT_TRUE(seen_snapshots.insert(gpu.snapshot[i]).second) << "snapshot listed twice";
    if (options.per_clip) {
      EXPECT_TRUE(seen_clips.insert(db.clip[gpu.snapshot[i]]).second) << "clip listed twice";
    }
    EXPECT_NEAR(gpu.score[i], cpu.score[i], kScoreTolerance);
    if (gpu.snapshot[i] != cpu.snapshot[i]) {
      // A different snapshot is the same answer only if the CPU scores it as a tie.
      EXPECT_NEAR(cpu_score[static_cast<size_t>(gpu.snapshot[i])], cpu.score[i], kTieTolerance)
          << "a different snapshot where the CPU sees no tie";
    }
    // The reported camera and labelling must give the reported score.
    const float again = rescore(db, prepared, gpu.snapshot[i], gpu.yaw[i], gpu.pitch[i], gpu.labelling[i]);
    EXPECT_NEAR(again, gpu.score[i], kScoreTolerance) << "the reported camera does not give the reported score";
    EXPECT_GE(gpu.yaw[i], 0.0f);
    EXPECT_LT(gpu.yaw[i], static_cast<float>(2 * M_PI));
    if (gpu.snapshot[i] == cpu.snapshot[i]) {
      const bool same_camera = yaw_difference(yaw_degrees(gpu.yaw[i]), yaw_degrees(cpu.yaw[i])) <= kAngleTolerance &&
                               std::abs(degrees(gpu.pitch[i] - cpu.pitch[i])) <= kAngleTolerance &&
                               gpu.labelling[i] == cpu.labelling[i];
      if (!same_camera) {
        // Two cameras (or labellings) of one snapshot that score alike: the CPU's camera,
        // scored the same way, must be as good as the GPU's.
        ++camera_ties;
        const float cpu_again = rescore(db, prepared, cpu.snapshot[i], cpu.yaw[i], cpu.pitch[i], cpu.labelling[i]);
        EXPECT_NEAR(cpu_again, again, kTieTolerance)
            << "different cameras: cpu yaw " << cpu.yaw[i] << " pitch " << cpu.pitch[i] << " swapped "
            << int(cpu.labelling[i]) << ", vulkan yaw " << gpu.yaw[i] << " pitch " << gpu.pitch[i] << " swapped "
            << int(gpu.labelling[i]);
      }
    }
  }
  if (camera_ties > 0) std::cout << "  " << camera_ties << " result(s) with a different but equally good camera\n";
}

// The CPU's score of every snapshot, for judging ties.
std::vector<float> all_scores(const Matcher& cpu, const core::SnapshotDb& db, const Sketch2D& sketch,
                              MatchOptions options) {
  options.per_clip = false;
  const MatchResults all = cpu.match(sketch, static_cast<int>(db.size()), options);
  std::vector<float> score(db.size(), NAN);
  for (size_t i = 0; i < all.size(); ++i) score[static_cast<size_t>(all.snapshot[i])] = all.score[i];
  return score;
}

// Runs both backends on `queries` drawn sketches, both costs, both modes, every k.
void compare_backends(const core::Database& db, const Matcher& cpu, const Matcher& gpu, uint32_t seed, int queries,
                      const std::vector<int>& ks_per_snapshot, const std::vector<int>& ks_per_clip,
                      const std::vector<Cost>& costs = {Cost::kPoints, Cost::kAngle}) {
  for (int qi = 0; qi < queries; ++qi) {
    const EvalQuery query = make_eval_query(db.snapshots, seed, qi, 0.02, -1, 0);
    for (Cost cost : costs) {
      MatchOptions options;
      options.cost = cost;
      const std::vector<float> cpu_score = all_scores(cpu, db.snapshots, query.sketch, options);
      for (bool per_clip : {true, false}) {
        options.per_clip = per_clip;
        for (int k : per_clip ? ks_per_clip : ks_per_snapshot) {
          SCOPED_TRACE("query " + std::to_string(qi) + " (snapshot " + std::to_string(query.snapshot) + "), cost " +
                       to_string(cost) + (per_clip ? ", per clip" : ", per snapshot") + ", k " + std::to_string(k));
          const MatchResults want = cpu.match(query.sketch, k, options);
          const MatchResults got = gpu.match(query.sketch, k, options);
          expect_same_answer(db.snapshots, query.sketch, options, want, got, cpu_score);
          if (::testing::Test::HasFatalFailure()) return;
        }
      }
    }
  }
}

TEST_F(VulkanMatcherTest, MatchesCpuOnSmallDatabase) {
  const uint32_t seed = test_seed(20240611);
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::cout << "seed " << seed << "\n";
  const core::Database db = testing::make_synthetic_database(seed, 12, 40);  // 480 snapshots
  S2M_VULKAN_MATCHER_OR_SKIP(gpu, db.snapshots, db.motion.clips.size());
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  EXPECT_EQ(gpu->name().rfind("vulkan (", 0), 0u) << gpu->name();
  // 1024 is more than the 480 snapshots; 100 and 1024 more than the 12 clips.
  compare_backends(db, *cpu, *gpu, seed, 3, {1, 10, 100, 1024}, {1, 10, 100, 1024});
}

// Clips left out (MatchOptions::excluded_clips): the GPU's answer is the CPU's with the
// same mask, and no result is of a left-out clip.
TEST_F(VulkanMatcherTest, ExcludedClipsMatchTheCpu) {
  const uint32_t seed = test_seed(20261223);
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::cout << "seed " << seed << "\n";
  const core::Database db = testing::make_synthetic_database(seed, 12, 40);
  const size_t clips = db.motion.clips.size();
  S2M_VULKAN_MATCHER_OR_SKIP(gpu, db.snapshots, clips);
  const auto cpu = make_cpu_matcher(db.snapshots, clips);
  std::vector<uint8_t> mask(clips, 0);
  for (size_t c = 0; c < clips; c += 3) mask[c] = 1;
  for (int qi = 0; qi < 2; ++qi) {
    const EvalQuery query = make_eval_query(db.snapshots, seed, qi, 0.02, -1, 0);
    MatchOptions options;
    const std::vector<float> cpu_score = all_scores(*cpu, db.snapshots, query.sketch, options);
    options.excluded_clips = &mask;
    for (bool per_clip : {true, false}) {
      options.per_clip = per_clip;
      SCOPED_TRACE("query " + std::to_string(qi) + (per_clip ? ", per clip" : ", per snapshot"));
      const MatchResults want = cpu->match(query.sketch, 10, options);
      const MatchResults got = gpu->match(query.sketch, 10, options);
      expect_same_answer(db.snapshots, query.sketch, options, want, got, cpu_score);
      for (int32_t s : got.snapshot)
        if (s >= 0) {
          EXPECT_EQ(mask[static_cast<size_t>(db.snapshots.clip[static_cast<size_t>(s)])], 0) << s;
        }
    }
  }
}

TEST_F(VulkanMatcherTest, RepeatedQueriesGiveTheSameAnswer) {
  const uint32_t seed = test_seed(7);
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::cout << "seed " << seed << "\n";
  const core::Database db = testing::make_synthetic_database(seed, 20, 30);
  S2M_VULKAN_MATCHER_OR_SKIP(gpu, db.snapshots, db.motion.clips.size());
  const Sketch2D sketch = make_eval_query(db.snapshots, seed, 0, 0.02, -1, 0).sketch;
  MatchOptions options;
  options.per_clip = false;
  const MatchResults first = gpu->match(sketch, 50, options);
  for (int round = 0; round < 3; ++round) {
    const MatchResults again = gpu->match(sketch, 50, options);
    EXPECT_EQ(again.snapshot, first.snapshot);
    EXPECT_EQ(again.score, first.score);
    EXPECT_EQ(again.yaw, first.yaw);
  }
  // Two threads at once: the matcher serialises them.
  MatchResults from_thread[2];
  std::thread a([&] { from_thread[0] = gpu->match(sketch, 50, options); });
  std::thread b([&] { from_thread[1] = gpu->match(sketch, 50, options); });
  a.join();
  b.join();
  for (const MatchResults& r : from_thread) EXPECT_EQ(r.snapshot, first.snapshot);
}

// 20,000 snapshots: the top-k takes several passes (20,000 -> 10,240 -> 5,120 -> ...).
TEST_F(VulkanMatcherTest, MatchesCpuOnLargerDatabase) {
  const uint32_t seed = test_seed(31337);
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::cout << "seed " << seed << "\n";
  const core::Database db = testing::make_synthetic_database(seed, 100, 200);
  S2M_VULKAN_MATCHER_OR_SKIP(gpu, db.snapshots, db.motion.clips.size());
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  compare_backends(db, *cpu, *gpu, seed, 1, {1024, 37}, {100});
}

// 200,000 snapshots, the most the top-k is meant for: 98 chunks in the first pass, then
// 49, 25, 13, 7, 4, 2 and the final one for k = 1024. The default cost only, to keep
// the test quick on lavapipe.
TEST_F(VulkanMatcherTest, MatchesCpuOn200000Snapshots) {
  const uint32_t seed = test_seed(4242);
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::cout << "seed " << seed << "\n";
  const core::Database db = testing::make_synthetic_database(seed, 1000, 200);
  S2M_VULKAN_MATCHER_OR_SKIP(gpu, db.snapshots, db.motion.clips.size());
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  // Per clip, 1024 is more than the 1000 clips.
  compare_backends(db, *cpu, *gpu, seed, 1, {1024, 1, 513}, {1024}, {Cost::kPoints});
}

// Identical snapshots score identically on each backend: their order is the tie rule
// alone, lower snapshot index first, also across the top-k passes.
TEST_F(VulkanMatcherTest, TiesGoToTheLowerSnapshotIndex) {
  const uint32_t seed = test_seed(99);
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::cout << "seed " << seed << "\n";
  const core::Database base = testing::make_synthetic_database(seed, 30, 100);
  constexpr int kCopies = 3;
  core::Database db = base;
  const int32_t n = static_cast<int32_t>(base.snapshots.size()), clips = static_cast<int32_t>(base.motion.clips.size());
  for (int copy = 1; copy < kCopies; ++copy) {
    const core::SnapshotDb& s = base.snapshots;
    db.snapshots.positions.insert(db.snapshots.positions.end(), s.positions.begin(), s.positions.end());
    for (int32_t c : s.clip) db.snapshots.clip.push_back(c + copy * clips);
    db.snapshots.frame.insert(db.snapshots.frame.end(), s.frame.begin(), s.frame.end());
    db.snapshots.time.insert(db.snapshots.time.end(), s.time.begin(), s.time.end());
  }
  const size_t clip_count = static_cast<size_t>(clips) * kCopies;
  S2M_VULKAN_MATCHER_OR_SKIP(gpu, db.snapshots, clip_count);
  const auto cpu = make_cpu_matcher(db.snapshots, clip_count);
  const Sketch2D sketch = make_eval_query(db.snapshots, seed, 0, 0.02, -1, 0).sketch;
  for (bool per_clip : {false, true}) {
    MatchOptions options;
    options.per_clip = per_clip;
    SCOPED_TRACE(per_clip ? "per clip" : "per snapshot");
    const MatchResults got = gpu->match(sketch, 999, options);  // groups of three copies
    size_t real = 0;
    while (real < got.size() && got.snapshot[real] >= 0) ++real;
    EXPECT_EQ(real, per_clip ? clip_count : got.size());
    for (size_t i = 0; i + kCopies <= real; i += kCopies) {
      for (int c = 1; c < kCopies; ++c) {
        EXPECT_EQ(got.score[i + c], got.score[i]) << "rank " << i + c;
        EXPECT_EQ(got.snapshot[i + c], got.snapshot[i] + c * n) << "rank " << i + c;
      }
      EXPECT_LT(got.snapshot[i], n) << "rank " << i;
    }
    expect_same_answer(db.snapshots, sketch, options, cpu->match(sketch, 999, options), got,
                       all_scores(*cpu, db.snapshots, sketch, options));
  }
}

TEST_F(VulkanMatcherTest, SingleSnapshot) {
  const uint32_t seed = test_seed(5);
  SCOPED_TRACE("seed " + std::to_string(seed));
  const core::Database db = testing::make_synthetic_database(seed, 1, 1);
  S2M_VULKAN_MATCHER_OR_SKIP(gpu, db.snapshots, db.motion.clips.size());
  const auto cpu = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  compare_backends(db, *cpu, *gpu, seed, 1, {1, 5}, {1, 5});
}

TEST_F(VulkanMatcherTest, EmptyDatabasePadsEveryResult) {
  const core::Database empty = testing::make_synthetic_database(1, 0, 0);
  const core::Database other = testing::make_synthetic_database(1, 1, 5);
  S2M_VULKAN_MATCHER_OR_SKIP(gpu, empty.snapshots, 0);
  const auto cpu = make_cpu_matcher(empty.snapshots, 0);
  const Sketch2D sketch = make_eval_query(other.snapshots, 1, 0, 0.02, -1, 0).sketch;
  for (bool per_clip : {true, false}) {
    MatchOptions options;
    options.per_clip = per_clip;
    expect_same_answer(empty.snapshots, sketch, options, cpu->match(sketch, 7, options), gpu->match(sketch, 7, options),
                       {});
  }
}

TEST_F(VulkanMatcherTest, RejectsMoreThan1024Results) {
  const core::Database db = testing::make_synthetic_database(1, 2, 10);
  S2M_VULKAN_MATCHER_OR_SKIP(gpu, db.snapshots, db.motion.clips.size());
  const Sketch2D sketch = make_eval_query(db.snapshots, 1, 0, 0.02, -1, 0).sketch;
  try {
    gpu->match(sketch, 5000, MatchOptions{});
    FAIL() << "k = 5000 was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("at most 1024 results (asked for 5000)"), std::string::npos) << e.what();
  }
  EXPECT_EQ(gpu->match(sketch, 1024, MatchOptions{}).size(), 1024u);
  EXPECT_EQ(gpu->match(sketch, 0, MatchOptions{}).size(), 0u);
}

TEST_F(VulkanMatcherTest, TwoMatchersCreateAndDestroyCleanly) {
  const core::Database db = testing::make_synthetic_database(3, 5, 20);
  const Sketch2D sketch = make_eval_query(db.snapshots, 3, 0, 0.02, -1, 0).sketch;
  MatchResults first;
  {
    S2M_VULKAN_MATCHER_OR_SKIP(a, db.snapshots, db.motion.clips.size());
    S2M_VULKAN_MATCHER_OR_SKIP(b, db.snapshots, db.motion.clips.size());
    first = a->match(sketch, 10, MatchOptions{});
    EXPECT_EQ(b->match(sketch, 10, MatchOptions{}).snapshot, first.snapshot);
    a.reset();
    EXPECT_EQ(b->match(sketch, 10, MatchOptions{}).snapshot, first.snapshot);
  }
  S2M_VULKAN_MATCHER_OR_SKIP(c, db.snapshots, db.motion.clips.size());
  EXPECT_EQ(c->match(sketch, 10, MatchOptions{}).snapshot, first.snapshot);
}

}  // namespace
}  // namespace s2m::engine
