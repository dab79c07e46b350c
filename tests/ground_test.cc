// The ground line (engine/rank/ground.h): its model agrees with itself, it lowers only the
// scores of poses whose height disagrees with it, and a query reads and refuses it.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/camera.h"
#include "core/error.h"
#include "engine/rank/ground.h"
#include "engine/search/collection.h"
#include "tests/test_util.h"

namespace s2m::engine {
namespace {

const core::Database& sample() { return testing::sample_database(); }

// Snapshot `s` seen through (yaw, pitch) as exact 2D joints (screen metres, y up), and
// the ground line through the floor under its support foot, `lift` metres of screen
// lower (positive: the figure drawn above the line, as if airborne).
struct Drawn {
  Sketch2D sketch;
  GroundLine ground;
};
Drawn draw_snapshot(const core::Database& db, const std::vector<float>& heights, int32_t s, float yaw, float pitch,
                    float lift = 0) {
  const core::CameraAxes cam = core::camera_axes(yaw, pitch);
  Drawn d;
  for (int j = 0; j < core::kJoints; ++j) {
    const glm::vec3 x = db.snapshots.joint(static_cast<size_t>(s), j);
    d.sketch.joints[j] = glm::vec2(glm::dot(cam.ex, x), glm::dot(cam.ey, x));
    d.sketch.present[j] = true;
  }
  const glm::vec3 lf = db.snapshots.joint(static_cast<size_t>(s), core::kLeftFoot),
                  rf = db.snapshots.joint(static_cast<size_t>(s), core::kRightFoot);
  const glm::vec3 foot = lf.y <= rf.y ? lf : rf;
  const float y = glm::dot(cam.ey, glm::vec3(foot.x, -heights[static_cast<size_t>(s)], foot.z)) - lift;
  d.ground = {glm::vec2(-1.0f, y), glm::vec2(1.0f, y)};
  return d;
}

SearcherOptions cpu_options() {
  SearcherOptions o;
  o.backend = Backend::kCpu;
  return o;
}

int32_t clip_named(const core::Database& db, const std::string& name) {
  for (size_t c = 0; c < db.motion.clips.size(); ++c)
    if (db.motion.clips[c].name == name) return static_cast<int32_t>(c);
  return -1;
}

TEST(GroundTest, EveryClipHasAFloorAndAStandingPelvisIsAboutALegAboveIt) {
  const core::Database& db = sample();
  const std::vector<float> h = pelvis_heights(db);
  ASSERT_EQ(h.size(), db.snapshots.size());
  for (size_t s = 0; s < h.size(); ++s) ASSERT_TRUE(std::isfinite(h[s])) << s;
  // The walk's pelvis stays about a leg's length over the floor (the sample's legs are
  // 0.8-0.9 m, the ankle over the sole included).
  const core::ClipInfo& walk = db.motion.clips[static_cast<size_t>(clip_named(db, "walk"))];
  for (int32_t s = walk.first_snapshot; s < walk.first_snapshot + walk.snapshot_count; ++s) {
    EXPECT_GT(h[static_cast<size_t>(s)], 0.75f) << s;
    EXPECT_LT(h[static_cast<size_t>(s)], 1.05f) << s;
  }
  // The squat's lowest pelvis is far below its standing one.
  const core::ClipInfo& squat = db.motion.clips[static_cast<size_t>(clip_named(db, "squat"))];
  float lo = INFINITY, hi = 0;
  for (int32_t s = squat.first_snapshot; s < squat.first_snapshot + squat.snapshot_count; ++s)
    lo = std::min(lo, h[static_cast<size_t>(s)]), hi = std::max(hi, h[static_cast<size_t>(s)]);
  EXPECT_GT(hi - lo, 0.25f);
}

TEST(GroundTest, TheDrawnLineAndTheSnapshotThroughItsCameraSayTheSameClearance) {
  const core::Database& db = sample();
  const std::vector<float> h = pelvis_heights(db);
  for (int32_t s = 0; s < static_cast<int32_t>(db.snapshots.size()); s += 3) {
    for (float pitch : {0.0f, 0.3f, 0.7f}) {
      const float yaw = 0.37f * static_cast<float>(s);
      const Drawn d = draw_snapshot(db, h, s, yaw, pitch);
      EXPECT_NEAR(drawn_ground_height(d.sketch, d.ground), predicted_ground_height(db.snapshots, h, d.sketch, s, yaw, pitch, 0),
                  1e-3)
          << "snapshot " << s << " pitch " << pitch;
    }
  }
}

TEST(GroundTest, OnlyPosesWhoseClearanceDisagreesLoseScore) {
  const core::Database& db = sample();
  const std::vector<float> h = pelvis_heights(db);
  const Collection searcher(db, "test", cpu_options());
  const MatchOptions mo = searcher.searcher(0).match_options(SearchRequest{});
  // The jump's highest snapshot: both feet well off the floor.
  const core::ClipInfo& jump = db.motion.clips[static_cast<size_t>(clip_named(db, "jump"))];
  int32_t peak = jump.first_snapshot;
  for (int32_t s = jump.first_snapshot; s < jump.first_snapshot + jump.snapshot_count; ++s)
    if (h[static_cast<size_t>(s)] > h[static_cast<size_t>(peak)]) peak = s;
  const Drawn d = draw_snapshot(db, h, peak, 0.4f, 0.2f);
  const ScoredSnapshots plain = searcher.searcher(0).matcher().score_all(d.sketch, mo);

  // The true line: the peak keeps its score; every grounded pose the line contradicts loses.
  ScoredSnapshots with = plain;
  apply_ground(with, db.snapshots, h, d.sketch, d.ground);
  const size_t p = static_cast<size_t>(peak);
  EXPECT_FLOAT_EQ(with.score[p], plain.score[p]);
  int lowered = 0;
  for (size_t s = 0; s < plain.size(); ++s) {
    ASSERT_LE(with.score[s], plain.score[s]) << s;  // the line never raises a score
    const double miss = std::abs(drawn_ground_height(d.sketch, d.ground) -
                                 predicted_ground_height(db.snapshots, h, d.sketch, static_cast<int32_t>(s),
                                                         plain.yaw[s], plain.pitch[s], plain.labelling[s]));
    if (miss > kGroundTolerance) {
      EXPECT_NEAR(plain.score[s] - with.score[s], kGroundWeight * std::pow(miss - kGroundTolerance, 2), 1e-5) << s;
      ++lowered;
    } else {
      EXPECT_EQ(with.score[s], plain.score[s]) << s;
    }
  }
  EXPECT_GT(lowered, static_cast<int>(plain.size()) / 2);  // most of the sample stands on the floor

  // The same figure standing on its line (drawn touching its lower foot): the peak loses.
  Drawn standing = d;
  const glm::vec2 lf = d.sketch.joints[core::kLeftFoot], rf = d.sketch.joints[core::kRightFoot];
  const float foot_y = std::min(lf.y, rf.y) - 0.08f;
  standing.ground = {glm::vec2(-1.0f, foot_y), glm::vec2(1.0f, foot_y)};
  ScoredSnapshots grounded = plain;
  apply_ground(grounded, db.snapshots, h, d.sketch, standing.ground);
  EXPECT_LT(grounded.score[p], plain.score[p] - 0.01f);

  // A line drawn absurdly far below: every score stays finite.
  ScoredSnapshots far = plain;
  apply_ground(far, db.snapshots, h, d.sketch, GroundLine{glm::vec2(-1.0f, -1e30f), glm::vec2(1.0f, -1e30f)});
  for (float score : far.score) ASSERT_TRUE(std::isfinite(score));
}

TEST(GroundTest, AFigureDrawnAboveItsLineBringsAnAirbornePose) {
  const core::Database& db = sample();
  const std::vector<float> h = pelvis_heights(db);
  const Collection searcher(db, "test", cpu_options());
  // The jump's first snapshot: standing, before the counter-movement.
  const core::ClipInfo& jump = db.motion.clips[static_cast<size_t>(clip_named(db, "jump"))];
  const int32_t stand = jump.first_snapshot;
  auto first = [&](const Drawn& d, bool ground) {
    Query q;
    KeyPose p;
    p.skeleton = d.sketch;
    if (ground) p.ground = d.ground;
    q.poses.push_back(p);
    SearchRequest request;
    request.top = 5;
    const SearchResult r = searcher.search(q, request);
    EXPECT_FALSE(r.poses[0].hits.empty());
    return r.poses[0].hits.empty() ? SnapshotHit{} : r.poses[0].hits[0];
  };
  // Without a line, or on its own line, the standing figure finds a standing pose.
  const Drawn on_floor = draw_snapshot(db, h, stand, 1.1f, 0.1f);
  for (bool ground : {false, true}) {
    const SnapshotHit hit = first(on_floor, ground);
    ASSERT_GE(hit.snapshot, 0);
    EXPECT_LT(h[static_cast<size_t>(hit.snapshot)], h[static_cast<size_t>(stand)] + 0.05f) << "line " << ground;
  }
  // The same figure drawn 0.3 m of screen above its line is in the air: the first result
  // is a pose of the jump's flight, the pelvis well above standing height.
  const SnapshotHit hit = first(draw_snapshot(db, h, stand, 1.1f, 0.1f, 0.3f), true);
  ASSERT_GE(hit.snapshot, 0);
  EXPECT_EQ(db.motion.clips[static_cast<size_t>(hit.clip)].name, "jump");
  EXPECT_GT(h[static_cast<size_t>(hit.snapshot)], h[static_cast<size_t>(stand)] + 0.15f);
}

TEST(GroundTest, AQueryReadsTheLineAndRefusesOneItCannotUse) {
  const nlohmann::json pose = {{"joints", {{"pelvis", {400, 300}}, {"collar", {400, 180}}, {"left_foot", {380, 500}}}}};
  auto with_ground = [&](const nlohmann::json& g) {
    nlohmann::json p = pose;
    p["ground"] = g;
    return nlohmann::json{{"poses", {p}}};
  };
  const Query q = parse_query(with_ground({{100, 510}, {700, 520}}), "q.json");
  ASSERT_TRUE(q.poses[0].ground.has_value());
  EXPECT_FLOAT_EQ(q.poses[0].ground->a.y, -510.0f);  // y up, as the sketch
  EXPECT_FLOAT_EQ(q.poses[0].ground->b.x, 700.0f);
  EXPECT_FALSE(parse_query(nlohmann::json{{"poses", {pose}}}, "q.json").poses[0].ground.has_value());
  auto message = [&](const nlohmann::json& g) {
    try {
      parse_query(with_ground(g), "q.json");
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message({{100, 510}}).find("q.json: poses[0].ground: must be a line of two points"), std::string::npos);
  EXPECT_NE(message({{400, 100}, {410, 500}}).find("closer to horizontal"), std::string::npos);
  EXPECT_NE(message({{400, 500}, {400, 500}}).find("closer to horizontal"), std::string::npos);
  EXPECT_NE(message({{"a", 500}, {400, 500}}).find("poses[0].ground[0]"), std::string::npos);
  EXPECT_NE(message({{1e39, 500}, {400, 500}}).find("does not fit a float"), std::string::npos);
}

}  // namespace
}  // namespace s2m::engine
