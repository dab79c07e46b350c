// Curve matching and multi-sketch queries (sections 3.4.2 and 3.4.3 of the method):
// the four characteristics of Figure 5.5 with our own curves, the bit packing, rotation
// arcs, curves in query files, Equation 3.5's order and Gaussian, the whole search,
// the Vulkan curve backend against the CPU one, and the command line.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <stdexcept>

#include "core/error.h"
#include "engine/match/cpu/cpu_matcher.h"
#include "engine/match/curve.h"
#include "engine/match/curve_matcher.h"
#include "engine/match/vulkan/vulkan_curve_matcher.h"
#include "engine/match/vulkan/vulkan_matcher.h"
#include "engine/rank/combine.h"
#include "engine/sketch/query.h"
#include "eval/eval.h"
#include "tests/synthetic.h"
#include "tests/test_util.h"
#include "tests/vulkan_fixture.h"

namespace s2m::engine {
namespace {

using nlohmann::json;

// A hand's path over a second: up, a dip, up again (three sections), drawn from t0 to
// t1 of it with n points, scaled, turned by `turn` radians, moved, plus a wobble.
std::vector<glm::vec2> hand_path(int n, float t0, float t1, float scale = 1, glm::vec2 offset = {}, float wobble = 0,
                                 float turn = 0, float stretch_y = 1) {
  std::vector<glm::vec2> p;
  for (int i = 0; i < n; ++i) {
    const float t = t0 + (t1 - t0) * static_cast<float>(i) / static_cast<float>(n - 1);
    const float x = 2.0f * t + 0.1f * std::sin(3 * t);
    const float y = stretch_y * 0.6f * std::sin(2.2f * static_cast<float>(M_PI) * t) * (1 - 0.3f * t) +
                    wobble * std::sin(9.0f * t + 1);
    const float c = std::cos(turn), s = std::sin(turn);
    p.push_back(offset + scale * glm::vec2(c * x - s * y, s * x + c * y));
  }
  return p;
}

std::vector<glm::vec2> polyline(int n, const std::function<glm::vec2(float)>& f) {
  std::vector<glm::vec2> p;
  for (int i = 0; i < n; ++i) p.push_back(f(static_cast<float>(i) / static_cast<float>(n - 1)));
  return p;
}

float full_similarity(const std::vector<glm::vec2>& drawn, const std::vector<glm::vec2>& candidate) {
  const CurveCode d = encode_drawn_curve(drawn);
  return compare_curves(d, encode_curve_points([&](int k) { return candidate[static_cast<size_t>(k)]; },
                                               static_cast<int>(candidate.size()), d.axis));
}

// ---- Figure 5.5 -------------------------------------------------------------------
// The method reports 0.94, 0.81, 0.92 and 0 for its four hand-drawn pairs; ours are
// printed, and the tests hold them to "high" and "zero".

TEST(CurveTest, Figure55aSimilarCurvesScoreHigh) {
  // Another hand drawing of the same motion: a little larger across, flatter, turned by
  // 3 degrees, wobbling, with fewer points.
  const auto base = hand_path(61, 0, 1);
  const auto similar = hand_path(47, 0, 1, 1.05f, {0.3f, 0.1f}, 0.03f, 0.05f, 0.9f);
  const float full = full_similarity(similar, base);
  const TrajectoryHit window = match_polyline(encode_drawn_curve(similar), base);
  std::cout << "Figure 5.5 (a) similar curves: " << full << " (whole curve), " << window.score
            << " (best sub-window)\n";
  EXPECT_GT(full, 0.85f);
  EXPECT_GE(window.score, full);
}

TEST(CurveTest, Figure55bPartOfItselfScoresHigh) {
  // The user draws only part of the motion (from 10% to 80% of it: up, the dip, up): a
  // sub-window of the candidate matches, and it is the right stretch.
  const auto base = hand_path(61, 0, 1);
  const auto part = hand_path(30, 0.1f, 0.8f);
  const TrajectoryHit hit = match_polyline(encode_drawn_curve(part), base);
  const int32_t first = hit.start, last = hit.start + hit.length - 1;  // the part is samples 6 to 48
  const int32_t overlap = std::min(last, 48) - std::max(first, 6) + 1;
  std::cout << "Figure 5.5 (b) part of itself: " << hit.score << " (samples " << first << " to " << last
            << " of 0..60; the part is 6 to 48); whole curve against the part: " << full_similarity(part, base) << "\n";
  EXPECT_GT(hit.score, 0.8f);
  EXPECT_GE(overlap, (48 - 6 + 1) * 3 / 4);
  EXPECT_LE(hit.length, (48 - 6 + 1) * 5 / 4);
  // Compared whole, the part is a different curve: partial matching is what finds it.
  EXPECT_LT(full_similarity(part, base), hit.score);
  // With an anchor, only sub-windows through it count: one inside the part still finds
  // it, one far outside it does worse.
  const auto at = [&](int k) { return base[static_cast<size_t>(k)]; };
  const std::vector<int32_t> lengths = sub_window_lengths(61);
  const CurveCode code = encode_drawn_curve(part);
  EXPECT_NEAR(best_sub_window(code, at, 61, 30, lengths).score, hit.score, 0.05f);
  const TrajectoryHit late = best_sub_window(code, at, 61, 60, lengths);
  EXPECT_EQ(late.start + late.length - 1, 60);
  EXPECT_LT(late.score, hit.score);
}

TEST(CurveTest, Figure55cOtherScaleScoresHigh) {
  const auto base = hand_path(61, 0, 1);
  const auto small = hand_path(40, 0, 1, 0.3f, {5, 2});
  const auto large = hand_path(90, 0, 1, 40.0f, {-100, 300});
  const float s = full_similarity(small, base), l = full_similarity(large, base);
  std::cout << "Figure 5.5 (c) other scale: " << s << " (0.3 x), " << l << " (40 x)\n";
  EXPECT_GT(s, 0.95f);
  EXPECT_GT(l, 0.95f);
}

TEST(CurveTest, Figure55dDifferentShapeScoresZero) {
  const auto base = hand_path(61, 0, 1);
  const CurveCode drawn = encode_drawn_curve(base);
  // A bowl (down then up) and a straight stroke, both travelling the same way.
  const auto bowl =
      polyline(61, [](float t) { return glm::vec2(2 * t, -0.6f * std::sin(static_cast<float>(M_PI) * t)); });
  const auto line = polyline(61, [](float t) { return glm::vec2(2 * t, 0.3f * t); });
  const float b = full_similarity(base, bowl), l = full_similarity(base, line);
  const float bw = match_polyline(drawn, bowl).score, lw = match_polyline(drawn, line).score;
  std::cout << "Figure 5.5 (d) different shapes: " << b << " (bowl), " << l << " (line); best sub-windows " << bw
            << ", " << lw << "\n";
  EXPECT_EQ(b, 0.0f);
  EXPECT_EQ(l, 0.0f);
  EXPECT_EQ(lw, 0.0f);
  // Part of the bowl (its bottom and the climb out) does resemble part of the path:
  // partial matching finds it, below a true match.
  EXPECT_LT(bw, 0.8f);
}

TEST(CurveTest, DirectionIsPreserved) {
  const auto base = hand_path(61, 0, 1);
  std::vector<glm::vec2> back(base.rbegin(), base.rend());
  EXPECT_EQ(full_similarity(base, back), 0.0f) << "the same path travelled the other way";
  std::vector<glm::vec2> mirrored;
  for (const glm::vec2& p : base) mirrored.push_back({-p.x, p.y});
  EXPECT_EQ(full_similarity(base, mirrored), 0.0f) << "the path mirrored left to right";
  // Turning the whole drawing a little changes nothing (the axes turn with it).
  EXPECT_GT(full_similarity(base, hand_path(61, 0, 1, 1, {}, 0, 0.4f)), 0.99f);
}

TEST(CurveTest, CodesAreTwoBitsPerStepPackedSixteenToAWord) {
  // Right then up-right turning to down-right: in the principal frame of a right-angle
  // "roof" the first half rises (x+, y+ = 3) and the second falls (x+, y- = 1).
  const auto roof = polyline(65, [](float t) { return t < 0.5f ? glm::vec2(t, t) : glm::vec2(t, 1 - t); });
  const CurveCode c = encode_drawn_curve(roof);
  ASSERT_TRUE(c.valid);
  EXPECT_EQ(c.code[0], 0xFFFFFFFFu) << std::hex << c.code[0];  // steps 0..15: 3
  EXPECT_EQ(c.code[1], 0x55555555u) << std::hex << c.code[1];  // steps 16..31: 1
  EXPECT_NEAR(c.axis.x, 1.0f, 1e-5f);
  EXPECT_EQ(agreeing_steps(c, c), kCurveSteps);
  // Two sections, each straight: curvature 0 but at the corner, shared by both.
  EXPECT_NEAR(c.curvature[0], c.curvature[15], 1e-6f);
  EXPECT_NEAR(c.curvature[16], c.curvature[31], 1e-6f);
  // A line has one section and no curvature; a point or one sample is no curve.
  const CurveCode line = encode_drawn_curve(std::vector<glm::vec2>{{0, 0}, {3, 0}});
  EXPECT_TRUE(line.valid);
  EXPECT_EQ(line.code[0], 0xFFFFFFFFu);
  EXPECT_FLOAT_EQ(line.curvature[7], 0.0f);
  EXPECT_FALSE(encode_drawn_curve(std::vector<glm::vec2>{{1, 1}, {1, 1}}).valid);
  EXPECT_FALSE(encode_drawn_curve(std::vector<glm::vec2>{{1, 1}}).valid);
}

TEST(CurveTest, SubWindowsCoverEveryLengthAndStart) {
  const std::vector<int32_t> l = sub_window_lengths(61);
  ASSERT_FALSE(l.empty());
  EXPECT_EQ(l.front(), 61);
  EXPECT_GE(l.back(), kMinSubWindowSamples);
  EXPECT_TRUE(std::is_sorted(l.rbegin(), l.rend()));
  for (const int32_t anchor : {-1, 0, 17, 39}) {
    const int32_t n = sub_window_count(l, 40, anchor);
    std::set<std::pair<int32_t, int32_t>> seen;
    for (int32_t i = 0; i < n; ++i) {
      int32_t length = 0, start = 0;
      ASSERT_TRUE(sub_window_at(l, 40, anchor, i, length, start));
      EXPECT_LE(start + length, 40);
      if (anchor >= 0) {
        EXPECT_TRUE(start <= anchor && anchor < start + length) << anchor;
      }
      seen.insert({length, start});
    }
    EXPECT_EQ(static_cast<int32_t>(seen.size()), n);
    // Every sub-window that could hold the anchor is there.
    int32_t expect = 0;
    for (int32_t len : l)
      for (int32_t start = 0; start + len <= 40; ++start)
        expect += anchor < 0 || (start <= anchor && anchor < start + len);
    EXPECT_EQ(n, expect) << anchor;
    int32_t length = 0, start = 0;
    EXPECT_FALSE(sub_window_at(l, 40, anchor, n, length, start));
  }
}

// ---- Rotation curves --------------------------------------------------------------

// A circle of radius 1 about unit axis `n`, from angle a0 to a1 (radians, right-hand
// sense about n), seen by the camera looking down -z: screen points (x, y).
std::vector<glm::vec2> seen_circle(glm::vec3 n, float a0, float a1, int count) {
  n = glm::normalize(n);
  const glm::vec3 u = glm::normalize(glm::cross(n, std::abs(n.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0)));
  const glm::vec3 v = glm::cross(n, u);
  std::vector<glm::vec2> p;
  for (int i = 0; i < count; ++i) {
    const float a = a0 + (a1 - a0) * static_cast<float>(i) / static_cast<float>(count - 1);
    const glm::vec3 P = std::cos(a) * u + std::sin(a) * v;
    p.push_back({P.x, P.y});
  }
  return p;
}

TEST(CurveTest, RotationArcGivesTheAxisAndAngle) {
  const glm::vec3 axis = glm::normalize(glm::vec3(0.2f, 0.8f, 0.55f));  // tilted towards the viewer
  const float sweep = 5.5f;                                             // radians, most of a turn
  const DrawnRotation d = analyse_rotation_curve(seen_circle(axis, 0.3f, 0.3f + sweep, 80));
  ASSERT_TRUE(d.valid);
  // One of the two depth signs of Equation 3.4 gives the true axis.
  float best = -1;
  int which = 0;
  for (int s = 0; s < 2; ++s)
    if (glm::dot(d.axis[s], axis) > best) best = glm::dot(d.axis[s], axis), which = s;
  std::cout << "rotation arc: axis off by " << std::acos(std::min(best, 1.0f)) * 180 / M_PI << " degrees, angle "
            << d.angle[which] << " of " << sweep << " radians\n";
  EXPECT_GT(best, std::cos(8 * M_PI / 180));
  EXPECT_NEAR(d.angle[which], sweep, 0.35f);
  // The same rotation scores high; about a perpendicular axis, low. The other way round
  // is partly ambiguous: the arc also fits the mirror image in depth of the circle,
  // turning the other way about (-ax, -ay, az), which Equation 3.4's other sign finds.
  EXPECT_GT(compare_rotation(d, axis * sweep), 0.9f);
  const glm::vec3 twin(-axis.x, -axis.y, axis.z);
  EXPECT_GT(std::max(glm::dot(d.axis[0], twin), glm::dot(d.axis[1], twin)), std::cos(8 * M_PI / 180));
  EXPECT_LT(compare_rotation(d, -axis * sweep), 0.5f);
  EXPECT_LT(compare_rotation(d, glm::normalize(glm::cross(axis, glm::vec3(1, 0, 0))) * sweep), 0.2f);
  // An open arc, a third of a turn, with a wobble: the ellipse through it still reads it.
  std::vector<glm::vec2> open = seen_circle(axis, 1.0f, 3.0f, 40);
  for (size_t i = 0; i < open.size(); ++i) open[i] += 0.01f * glm::vec2(std::sin(1.7f * i), std::cos(2.3f * i));
  const DrawnRotation o = analyse_rotation_curve(open);
  ASSERT_TRUE(o.valid);
  std::cout << "open arc of 2 radians: angles " << o.angle[0] << ", " << o.angle[1] << "; score "
            << compare_rotation(o, axis * 2.0f) << "\n";
  EXPECT_GT(compare_rotation(o, axis * 2.0f), 0.8f);
  // A quarter of the angle scores a quarter; a joint at rest scores 0.
  EXPECT_NEAR(compare_rotation(d, axis * (d.angle[which] / 4)), 0.25f, 0.02f);
  EXPECT_EQ(compare_rotation(d, axis * 0.05f), 0.0f);
  // A straight stroke is no arc.
  EXPECT_FALSE(analyse_rotation_curve(std::vector<glm::vec2>{{0, 0}, {1, 1}, {2, 2}}).valid);
}

TEST(CurveTest, RotationWindowFindsTheTurnInATrack) {
  // One clip, one joint: still for a second, then a turn of 2 radians about `axis` over
  // a second, then still.
  JointTracks t;
  const int32_t n = 91;
  t.first = {0};
  t.count = {n};
  t.total = n;
  t.positions.assign(static_cast<size_t>(n) * core::kJoints * 3, 0.0f);
  t.rotations.assign(static_cast<size_t>(n) * core::kJoints, glm::quat(1, 0, 0, 0));
  const glm::vec3 axis = glm::normalize(glm::vec3(0.2f, 0.8f, 0.55f));
  for (int32_t k = 0; k < n; ++k) {
    const float a = 2.0f * std::clamp((k - 30) / 30.0f, 0.0f, 1.0f);
    t.rotations[static_cast<size_t>(k) * core::kJoints + core::kRightHand] = glm::angleAxis(a, axis);
  }
  const DrawnRotation d = analyse_rotation_curve(seen_circle(axis, 0, 2.0f, 40));
  ASSERT_TRUE(d.valid);
  const Camera front = camera_axes(0, 0);  // screen = world x, y; z toward the viewer
  const std::vector<int32_t> lengths = sub_window_lengths(n);
  const TrajectoryHit hit = best_rotation_window(d, t, core::kRightHand, 0, n, -1, front, lengths);
  std::cout << "rotation window: " << hit.score << " over samples " << hit.start << " to " << hit.start + hit.length - 1
            << "\n";
  EXPECT_GT(hit.score, 0.8f);
  EXPECT_LE(hit.start, 31);
  EXPECT_GE(hit.start + hit.length - 1, 59);
  // Seen from behind, the same turn has the opposite sense on screen.
  const TrajectoryHit behind = best_rotation_window(d, t, core::kRightHand, 0, n, -1, camera_axes(M_PI, 0), lengths);
  EXPECT_LT(behind.score, 0.5f * hit.score);
  // Anchored in the still second, no sub-window long enough to hold the turn counts.
  const TrajectoryHit still = best_rotation_window(d, t, core::kRightHand, 0, n, 2, front, sub_window_lengths(25));
  EXPECT_EQ(still.score, 0.0f);
}

// ---- Curves in query files ----------------------------------------------------------

constexpr const char* kPose = R"({"joints": {"pelvis": [100, 200], "collar": [100, 100], "right_shoulder": [80, 100],
    "right_elbow": [60, 140], "right_hand": [50, 180], "left_shoulder": [120, 100], "left_elbow": [140, 140],
    "left_hand": [160, 170], "head": [100, 70], "left_foot": [120, 300], "right_foot": [80, 300]}})";

std::string curve_error(const std::string& curves) {
  try {
    parse_query(json::parse(std::string(R"({"poses": [)") + kPose + "], \"curves\": " + curves + "}"), "q.json");
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(CurveQueryTest, RejectsMalformedCurvesSayingWhat) {
  const std::pair<const char*, const char*> cases[] = {
      {R"([{"kind": "trajectory"}])", "q.json: curves[0]: must be an object with \"points\""},
      {R"([{"points": [[0,0],[1,1]]}, 3])", "curves[1]: must be an object with \"points\""},
      {R"([{"kind": "spiral", "points": [[0,0],[1,1]]}])",
       "curves[0]: unknown \"kind\" spiral (expected trajectory or rotation)"},
      {R"([{"pose": 1, "points": [[0,0],[1,1]]}])",
       "curves[0]: \"pose\" must be the index of a key pose, 0 to 0, found 1"},
      {R"([{"pose": "first", "points": [[0,0],[1,1]]}])", "\"pose\" must be the index of a key pose"},
      {R"([{"joint": "tail", "points": [[0,0],[1,1]]}])", "curves[0]: unknown joint \"tail\""},
      {R"([{"joint": "left_hand_dummy", "points": [[0,0],[1,1]]}])", "unknown joint \"left_hand_dummy\""},
      {R"([{"points": [[0,0]]}])", "curves[0]: a trajectory curve needs at least 2 points, has 1"},
      {R"([{"kind": "rotation", "points": [[0,0],[1,1]]}])", "a rotation curve needs at least 3 points, has 2"},
      {R"([{"points": [[0,0],[0,0],[0,0]]}])", "curves[0]: has zero length"},
      {R"([{"points": [[0,0],[1,"x"]]}])", "curves[0].points[1]: must be a point [x, y]"},
      {R"([{"points": {"x": 1}}])", "\"points\" must be an array of [x, y]"},
      {R"([{"kind": "rotation", "points": [[0,0],[1,1],[2,2],[3,3]]}])", "a rotation curve must be an arc"},
  };
  for (const auto& [curves, message] : cases) {
    const std::string e = curve_error(curves);
    EXPECT_NE(e.find(message), std::string::npos) << curves << "\n  gave: " << e;
  }
  EXPECT_NE(curve_error("[]").find("no error"), std::string::npos);
  EXPECT_NE(curve_error(R"({"a": 1})").find("\"curves\" must be an array"), std::string::npos);
}

TEST(CurveQueryTest, KeyPosesMustComeInTimeOrder) {
  const std::string text =
      std::string(R"({"poses": [)") + R"({"time": 1.0, "joints": {"pelvis": [0,0], "collar": [0,1]}},
      {"time": 0.5, "joints": {"pelvis": [0,0], "collar": [0,1]}}]})";
  try {
    parse_query(json::parse(text), "q.json");
    ADD_FAILURE() << "accepted poses out of time order";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("poses[1]: \"time\" 0.5 is before poses[0]'s 1.0"), std::string::npos)
        << e.what();
  }
}

TEST(CurveQueryTest, WithoutAJointTheCurveBelongsToTheJointNearestItsLastPoint) {
  // Motion lines trail behind the moving part: drawn towards the right hand (50, 180),
  // ending beside it; and one ending at the left foot (120, 300), starting at the right hand.
  const Query q = parse_query(json::parse(std::string(R"({"poses": [)") + kPose + R"(], "curves": [
      {"points": [[-40, 120], [0, 150], [45, 178]]},
      {"points": [[50, 180], [90, 260], [118, 296]]},
      {"joint": "head", "points": [[50, 180], [90, 260], [118, 296]]},
      {"kind": "rotation", "points": [[130, 120], [150, 140], [158, 166]]}]})"),
                              "q.json");
  ASSERT_EQ(q.curves.size(), 4u);
  EXPECT_EQ(q.curves[0].joint, core::kRightHand);
  EXPECT_TRUE(q.curves[0].joint_inferred);
  EXPECT_EQ(q.curves[1].joint, core::kLeftFoot);
  EXPECT_EQ(q.curves[2].joint, core::kHead);
  EXPECT_FALSE(q.curves[2].joint_inferred);
  EXPECT_EQ(q.curves[3].kind, CurveKind::kRotation);
  EXPECT_EQ(q.curves[3].joint, core::kLeftHand);
  EXPECT_EQ(q.curves[0].pose, 0);
  // Points are kept y up, like the sketch.
  EXPECT_EQ(q.curves[0].points[0], glm::vec2(-40, -120));
}

// ---- Equation 3.5 ------------------------------------------------------------------

PoseSequence sequence(const std::vector<std::vector<float>>& scores, const std::vector<float>& times,
                      const std::vector<std::optional<double>>& desired, double sigma) {
  std::vector<std::span<const float>> spans;
  for (const auto& s : scores) spans.emplace_back(s);
  return best_pose_sequence(spans, times, desired, sigma);
}

TEST(CombineTest, PosesMatchInTheDrawnOrder) {
  // Pose 1 looks best before pose 0's best; untimed, only the order counts, so pose 1
  // takes its best snapshot at or after pose 0's.
  const std::vector<float> times = {0, 0.1f, 0.2f, 0.3f, 0.4f, 0.5f};
  const std::vector<std::vector<float>> scores = {{0.1f, 0.2f, 0.9f, 0.3f, 0.2f, 0.1f},
                                                  {0.95f, 0.2f, 0.1f, 0.3f, 0.6f, 0.2f}};
  const PoseSequence s = sequence(scores, times, {std::nullopt, std::nullopt}, 0.5);
  // Either (0 at 2, 1 at 4) = 1.5 or (0 at 0, 1 at 0) = 1.05: the first.
  EXPECT_EQ(s.pick, (std::vector<int32_t>{2, 4}));
  EXPECT_NEAR(s.total, 1.5, 1e-6);
  EXPECT_EQ(s.weight, (std::vector<float>{1, 1}));
}

TEST(CombineTest, TheGaussianPrefersTheDesiredTimeGap) {
  // Snapshots every 0.1 s over 3 s; pose 0 matches at 0.5 s; pose 1 has two good
  // matches, 0.3 s after pose 0 (score 1.0) and 1.0 s after it (score 0.9). Drawn 1 s
  // apart, the second wins with sigma 0.25 s; with a wide Gaussian the better score does.
  std::vector<float> times;
  for (int i = 0; i <= 30; ++i) times.push_back(0.1f * i);
  std::vector<std::vector<float>> scores(2, std::vector<float>(times.size(), 0.1f));
  scores[0][5] = 1.0f;
  scores[1][8] = 1.0f;
  scores[1][15] = 0.9f;
  const std::vector<std::optional<double>> desired = {2.0, 3.0};
  const PoseSequence narrow = sequence(scores, times, desired, 0.25);
  EXPECT_EQ(narrow.pick, (std::vector<int32_t>{5, 15}));
  EXPECT_NEAR(narrow.weight[1], 1.0, 1e-6);
  const PoseSequence wide = sequence(scores, times, desired, 20.0);
  EXPECT_EQ(wide.pick, (std::vector<int32_t>{5, 8}));
  EXPECT_NEAR(wide.weight[1], std::exp(-0.7 * 0.7 / (2 * 400.0)), 1e-5);
  EXPECT_NEAR(wide.total, 1.0 + wide.weight[1], 1e-5);
  // A clip where pose 1 only comes 0.3 s after pose 0 is worth less than one with the gap.
  std::vector<std::vector<float>> early = scores;
  early[1][15] = 0.1f;
  const PoseSequence e = sequence(early, times, desired, 0.25);
  EXPECT_LT(e.total, narrow.total - 0.5);
}

TEST(CombineTest, DynamicProgrammeEqualsBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const int poses = 1 + trial % 3, n = 1 + static_cast<int>(u(rng) * 9);
    std::vector<float> times;
    float t = 0;
    for (int s = 0; s < n; ++s) times.push_back(t += 0.05f + 0.3f * u(rng));
    std::vector<std::vector<float>> scores(static_cast<size_t>(poses));
    for (auto& row : scores)
      for (int s = 0; s < n; ++s) row.push_back(u(rng));
    std::vector<std::optional<double>> desired(static_cast<size_t>(poses));
    double d = u(rng);
    for (auto& x : desired) {
      if (u(rng) < 0.7f) x = d;
      d += 0.5 * u(rng);
    }
    const double sigma = 0.2 + u(rng);
    const PoseSequence s = sequence(scores, times, desired, sigma);
    // Brute force over every non-decreasing choice.
    int anchor = -1;
    for (int j = 0; j < poses; ++j)
      if (desired[static_cast<size_t>(j)] && anchor < 0) anchor = j;
    int timed = 0;
    for (const auto& x : desired) timed += x.has_value();
    double best = -1;
    std::vector<int> pick(static_cast<size_t>(poses), 0);
    std::function<void(int, int)> go = [&](int j, int from) {
      if (j == poses) {
        double total = 0;
        for (int k = 0; k < poses; ++k) {
          double g = 1;
          if (timed >= 2 && desired[static_cast<size_t>(k)] && k != anchor) {
            const double x = (times[static_cast<size_t>(pick[static_cast<size_t>(k)])] -
                              times[static_cast<size_t>(pick[static_cast<size_t>(anchor)])]) -
                             (*desired[static_cast<size_t>(k)] - *desired[static_cast<size_t>(anchor)]);
            g = std::exp(-x * x / (2 * sigma * sigma));
          }
          total += scores[static_cast<size_t>(k)][static_cast<size_t>(pick[static_cast<size_t>(k)])] * g;
        }
        best = std::max(best, total);
        return;
      }
      for (int s2 = from; s2 < n; ++s2) {
        pick[static_cast<size_t>(j)] = s2;
        go(j + 1, s2);
      }
    };
    go(0, 0);
    ASSERT_NEAR(s.total, best, 1e-9) << "trial " << trial;
    // The picks are in order and give the total they claim.
    double claimed = 0;
    for (int j = 0; j < poses; ++j) {
      if (j > 0) {
        ASSERT_GE(s.pick[static_cast<size_t>(j)], s.pick[static_cast<size_t>(j - 1)]);
      }
      claimed += scores[static_cast<size_t>(j)][static_cast<size_t>(s.pick[static_cast<size_t>(j)])] *
                 s.weight[static_cast<size_t>(j)];
    }
    ASSERT_NEAR(claimed, s.total, 1e-5) << "trial " << trial;
  }
}

// ---- The whole search on a seeded database -------------------------------------------

uint32_t test_seed(uint32_t fallback) {
  const char* s = std::getenv("S2M_TEST_SEED");
  return s && *s ? static_cast<uint32_t>(std::stoul(s)) : fallback;
}

// A query drawn from snapshot `snap` of `db` seen by (yaw, pitch): the pose, and the
// trajectory of `joint` over a second around it.
Query drawn_query(const core::Database& db, const JointTracks& tracks, int32_t snap, float yaw, float pitch,
                  int joint) {
  const Camera cam = camera_axes(yaw, pitch);
  Query q;
  KeyPose pose;
  for (int j = 0; j < core::kJoints; ++j) {
    const glm::vec3 P = db.snapshots.joint(static_cast<size_t>(snap), j);
    pose.skeleton.joints[j] = {glm::dot(cam.ex, P), glm::dot(cam.ey, P)};
    pose.skeleton.present[j] = j != core::kLeftHandDummy && j != core::kRightHandDummy;
  }
  q.poses.push_back(pose);
  const int32_t clip = db.snapshots.clip[static_cast<size_t>(snap)];
  const double t = db.snapshots.time[static_cast<size_t>(snap)];
  Curve c;
  c.joint = joint;
  for (int32_t k = tracks.sample_at(clip, t - 0.5); k <= tracks.sample_at(clip, t + 0.5); ++k) {
    const glm::vec3 P = tracks.position(joint, tracks.first[static_cast<size_t>(clip)] + k);
    c.points.push_back({glm::dot(cam.ex, P), glm::dot(cam.ey, P)});
  }
  q.curves.push_back(c);
  return q;
}

TEST(CurveSearchTest, ACurveLiftsTheTrueClipAndScoresAreConsistent) {
  const uint32_t seed = test_seed(11);
  std::cout << "seed " << seed << "\n";
  const core::Database db = testing::make_synthetic_database(seed, 12, 60);
  const JointTracks tracks = build_joint_tracks(db.motion);
  ASSERT_EQ(tracks.count[0], 60);  // 2 s at 30 fps, every frame
  const auto matcher = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  const auto curves = make_cpu_curve_matcher(tracks);
  CombineOptions so;
  so.curve_weight = 0.5;             // enough for the curve to matter on a small synthetic database
  const int32_t snap = 5 * 60 + 30;  // clip 5, 1 s in
  const Query q = drawn_query(db, tracks, snap, 0.7f, 0.3f, core::kRightHand);
  const std::vector<ClipMatch> r = search_clips(db, *matcher, &tracks, curves.get(), q, so);
  ASSERT_EQ(r.size(), 12u);
  EXPECT_EQ(r[0].clip, 5);
  EXPECT_GT(r[0].curves[0].score, 0.9f);
  for (size_t i = 0; i < r.size(); ++i) {
    const ClipMatch& m = r[i];
    EXPECT_NEAR(m.score, 0.5f * m.pose_score + 0.5f * m.curve_score, 1e-6f);
    EXPECT_EQ(m.curve_score, m.curves[0].score);
    if (i > 0) {
      EXPECT_GE(r[i - 1].score, m.score);
    }
    // The per-clip pose score is the clip's best snapshot, as match() finds it.
    EXPECT_EQ(db.snapshots.clip[static_cast<size_t>(m.poses[0].snapshot)], m.clip);
  }
  const MatchResults best = matcher->match(q.poses[0].skeleton, 12, MatchOptions{});
  for (const ClipMatch& m : r) {
    const auto at = std::find(best.snapshot.begin(), best.snapshot.end(), m.poses[0].snapshot);
    ASSERT_NE(at, best.snapshot.end());
    EXPECT_EQ(best.score[static_cast<size_t>(at - best.snapshot.begin())], m.pose_score);
  }
}

TEST(CurveSearchTest, TwoPosesRankTheClipThatHasBothInOrder) {
  const core::Database db = testing::make_synthetic_database(test_seed(12), 10, 60);
  const auto matcher = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  const JointTracks tracks = build_joint_tracks(db.motion);
  // Clip 3 at 0.3 s and at 1.5 s, drawn 1.2 s apart.
  Query q;
  for (int32_t snap : {3 * 60 + 9, 3 * 60 + 45}) {
    Query one = drawn_query(db, tracks, snap, 1.1f, 0.2f, core::kRightHand);
    one.poses[0].time = q.poses.empty() ? 0.0 : 1.2;
    q.poses.push_back(one.poses[0]);
  }
  CombineOptions so;
  so.time_sigma = 0.3;
  const std::vector<ClipMatch> r = search_clips(db, *matcher, nullptr, nullptr, q, so);
  ASSERT_FALSE(r.empty());
  EXPECT_EQ(r[0].clip, 3);
  EXPECT_NEAR(db.snapshots.time[static_cast<size_t>(r[0].poses[0].snapshot)], 0.3, 0.05);
  EXPECT_NEAR(db.snapshots.time[static_cast<size_t>(r[0].poses[1].snapshot)], 1.5, 0.05);
  EXPECT_GT(r[0].poses[1].weight, 0.95f);
  EXPECT_GT(r[0].pose_score, 0.95f);
  // The same two poses in the other order cannot both match clip 3 in time.
  std::swap(q.poses[0].skeleton, q.poses[1].skeleton);
  const std::vector<ClipMatch> back = search_clips(db, *matcher, nullptr, nullptr, q, so);
  const auto three = std::find_if(back.begin(), back.end(), [](const ClipMatch& m) { return m.clip == 3; });
  ASSERT_NE(three, back.end());
  EXPECT_LT(three->pose_score, r[0].pose_score - 0.02f);
}

// ---- The Vulkan curve backend against the CPU one -----------------------------------

// GPU vs CPU score of the same window (lavapipe gives identical scores; other devices
// round sqrt and division within a few ulp and may fuse multiply-adds).
constexpr float kCurveScoreTolerance = 1e-4f;

std::unique_ptr<CurveMatcher> try_make_vulkan_curves(const JointTracks& tracks, std::string& why) {
  try {
    return make_vulkan_curve_matcher(tracks, VulkanOptions{.validation = true});
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    if (what.rfind("no Vulkan", 0) != 0) throw;
    why = "no usable Vulkan device: " + what;
    return nullptr;
  }
}

using VulkanCurveTest = testing::SilentValidationTest;

TEST_F(VulkanCurveTest, MatchesCpuOnEveryWindowOfASeededDatabase) {
  const uint32_t seed = test_seed(21);
  std::cout << "seed " << seed << "\n";
  const core::Database db = testing::make_synthetic_database(seed, 40, 90);
  const JointTracks tracks = build_joint_tracks(db.motion);
  std::string why;
  const auto gpu = try_make_vulkan_curves(tracks, why);
  S2M_SKIP_WITHOUT_VULKAN(gpu, why);
  const auto cpu = make_cpu_curve_matcher(tracks);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  const std::vector<int32_t> lengths = sub_window_lengths(61);
  for (int query = 0; query < 4; ++query) {
    // The drawn curve: a joint of some clip, seen from some camera; windows: every clip,
    // random stretch, joint and camera, so most are poor matches and some good ones.
    const int joint = std::vector<int>{core::kRightHand, core::kLeftFoot, core::kHead, core::kLeftHand}[query];
    const int32_t clip = static_cast<int32_t>(u(rng) * 40) % 40;
    const Camera cam = camera_axes(u(rng) * 6.28f, u(rng) * 0.8f);
    std::vector<glm::vec2> drawn;
    for (int32_t k = 20; k < 60; ++k) {
      const glm::vec3 P = tracks.position(joint, tracks.first[static_cast<size_t>(clip)] + k);
      drawn.push_back({glm::dot(cam.ex, P), glm::dot(cam.ey, P)});
    }
    const CurveCode code = encode_drawn_curve(drawn);
    std::vector<TrajectoryWindow> windows;
    for (int32_t c = 0; c < 40; ++c) {
      for (int rep = 0; rep < 3; ++rep) {
        TrajectoryWindow w;
        w.clip = c;
        w.joint = rep == 0 ? joint : static_cast<int>(u(rng) * core::kJoints) % core::kJoints;
        w.count = 2 + static_cast<int32_t>(u(rng) * 60);
        w.first = static_cast<int32_t>(u(rng) * static_cast<float>(90 - w.count));
        w.camera = rep == 0 && c == clip ? cam : camera_axes(u(rng) * 6.28f, u(rng) * 0.8f);
        w.anchor = rep == 2 ? static_cast<int32_t>(u(rng) * static_cast<float>(w.count)) % w.count : -1;
        if (rep == 0 && c == clip) w.first = 0, w.count = 90, w.anchor = 40;
        windows.push_back(w);
      }
    }
    const std::vector<TrajectoryHit> a = cpu->match(code, windows, lengths);
    const std::vector<TrajectoryHit> b = gpu->match(code, windows, lengths);
    ASSERT_EQ(a.size(), b.size());
    int same_window = 0, scored = 0, off = 0;
    float worst = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      // A step whose direction sits on the flat threshold can take another code on a GPU
      // that rounds (or fuses) differently: a discrete near-tie, allowed in 1% of windows.
      off += std::fabs(a[i].score - b[i].score) > kCurveScoreTolerance;
      worst = std::max(worst, std::fabs(a[i].score - b[i].score));
      same_window += a[i].start == b[i].start && a[i].length == b[i].length;
      scored += a[i].score > 0;
    }
    EXPECT_LE(off, static_cast<int>(a.size()) / 100) << "query " << query << ": windows whose scores differ";
    // Where two sub-windows score within the tolerance either may win; nearly all agree.
    EXPECT_GE(same_window, static_cast<int>(a.size()) * 95 / 100);
    // The window holding the drawn stretch itself is found.
    const size_t own = static_cast<size_t>(clip) * 3;
    EXPECT_GT(a[own].score, 0.95f);
    std::cout << "query " << query << ": " << scored << " of " << a.size() << " windows score above 0, " << same_window
              << " pick the same sub-window on both backends, largest score difference " << worst << "\n";
  }
}

TEST_F(VulkanCurveTest, SameRankingAsCpuInTheWholeSearch) {
  const uint32_t seed = test_seed(22);
  std::cout << "seed " << seed << "\n";
  const core::Database db = testing::make_synthetic_database(seed, 30, 60);
  const JointTracks tracks = build_joint_tracks(db.motion);
  std::string why;
  const auto gpu = try_make_vulkan_curves(tracks, why);
  S2M_SKIP_WITHOUT_VULKAN(gpu, why);
  const auto cpu = make_cpu_curve_matcher(tracks);
  const auto matcher = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  CombineOptions so;
  so.curve_weight = 0.5;
  for (int32_t snap : {7 * 60 + 20, 19 * 60 + 40}) {
    const Query q = drawn_query(db, tracks, snap, 2.0f, 0.4f, core::kLeftHand);
    const std::vector<ClipMatch> a = search_clips(db, *matcher, &tracks, cpu.get(), q, so);
    const std::vector<ClipMatch> b = search_clips(db, *matcher, &tracks, gpu.get(), q, so);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      // Same clips in the same order, except where the CPU's own finals are a near-tie.
      if (a[i].clip != b[i].clip) {
        const auto other = std::find_if(a.begin(), a.end(), [&](const ClipMatch& m) { return m.clip == b[i].clip; });
        ASSERT_NE(other, a.end());
        EXPECT_NEAR(other->score, a[i].score, 2 * kCurveScoreTolerance) << "rank " << i;
      }
      EXPECT_NEAR(a[i].score, b[i].score, kCurveScoreTolerance) << "rank " << i;
    }
    EXPECT_EQ(a[0].clip, db.snapshots.clip[static_cast<size_t>(snap)]);
  }
}

TEST_F(VulkanCurveTest, NoWindowsAndUnmatchableCurves) {
  const core::Database db = testing::make_synthetic_database(test_seed(23), 3, 30);
  const JointTracks tracks = build_joint_tracks(db.motion);
  std::string why;
  const auto gpu = try_make_vulkan_curves(tracks, why);
  S2M_SKIP_WITHOUT_VULKAN(gpu, why);
  const CurveCode code = encode_drawn_curve(hand_path(30, 0, 1));
  const std::vector<int32_t> lengths = sub_window_lengths(31);
  EXPECT_TRUE(gpu->match(code, {}, lengths).empty());
  // One-sample windows have no sub-window; an invalid drawing matches nothing.
  std::vector<TrajectoryWindow> w(3);
  for (int c = 0; c < 3; ++c) w[static_cast<size_t>(c)] = {c, core::kRightHand, 5, 1, -1, camera_axes(0, 0)};
  for (const TrajectoryHit& h : gpu->match(code, w, lengths)) EXPECT_EQ(h.score, 0.0f);
  w[0].count = 30, w[0].first = 0;
  for (const TrajectoryHit& h : gpu->match(CurveCode{}, w, lengths)) EXPECT_EQ(h.score, 0.0f);
  // Windows outside a clip are refused, naming the window.
  w[1].count = 40;
  try {
    gpu->match(code, w, lengths);
    ADD_FAILURE() << "accepted a window past the clip";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("trajectory window 1: samples [5, 45) lie outside the clip's 30"),
              std::string::npos)
        << e.what();
  }
}

// ---- The command line ----------------------------------------------------------------

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

const std::filesystem::path& sample_db() { return testing::sample_database_file(); }

TEST(CurveCliTest, QueryWithAHandCurveShowsPoseCurveAndFinalScores) {
  const testing::CommandResult r =
      testing::run_app("query " + q(sample_db()) + " " +
                       q(testing::source_dir() / "data" / "sketches" / "walk_with_hand_curve.json") + " --backend cpu");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("curve 0: trajectory of right_hand (the joint nearest its last point), from pose 0"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("final"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("     1  walk "), std::string::npos) << r.output;
  const testing::CommandResult j = testing::run_app(
      "query " + q(sample_db()) + " " + q(testing::source_dir() / "data" / "sketches" / "walk_with_hand_curve.json") +
      " --backend cpu --json -k 3 --curve-weight 0.5");
  ASSERT_EQ(j.exit_code, 0) << j.output;
  const json out = json::parse(j.output);
  ASSERT_EQ(out["results"].size(), 3u);
  const json& top = out["results"][0];
  EXPECT_EQ(top["clip"], "walk");
  EXPECT_NEAR(top["score"].get<double>(),
              0.5 * top["pose_score"].get<double>() + 0.5 * top["curve_score"].get<double>(), 1e-5);
  EXPECT_EQ(top["curves"][0]["joint"], "right_hand");
  EXPECT_EQ(out["curves"][0]["joint_inferred"], true);
  EXPECT_EQ(out["curve_weight"], 0.5);
}

TEST(CurveCliTest, QueryWithTwoPosesCombinesThem) {
  const testing::CommandResult r = testing::run_app("query " + q(sample_db()) + " " +
                                                    q(testing::source_dir() / "data" / "sketches" / "two_poses.json") +
                                                    " --backend cpu --json -k 3 --time-sigma 0.4");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json out = json::parse(r.output);
  const json& top = out["results"][0];
  EXPECT_EQ(top["clip"], "squat");
  ASSERT_EQ(top["poses"].size(), 2u);
  EXPECT_LE(top["poses"][0]["time"].get<double>(), top["poses"][1]["time"].get<double>());
  EXPECT_TRUE(top["curve_score"].is_null());
  EXPECT_EQ(out["poses"].size(), 2u);  // each pose on its own too
  const testing::CommandResult text =
      testing::run_app("query " + q(sample_db()) + " " +
                       q(testing::source_dir() / "data" / "sketches" / "two_poses.json") + " --backend cpu");
  ASSERT_EQ(text.exit_code, 0) << text.output;
  EXPECT_NE(text.output.find("     1  squat "), std::string::npos) << text.output;
}

TEST(CurveCliTest, QueryRejectsABadCurveAndBadFlags) {
  testing::TempDir dir;
  testing::write_text(dir / "bad.json", std::string(R"({"poses": [)") + kPose +
                                            R"(], "curves": [{"joint": "tail", "points": [[0,0],[1,1]]}]})");
  const testing::CommandResult r = testing::run_app("query " + q(sample_db()) + " " + q(dir / "bad.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("bad.json: curves[0]: unknown joint \"tail\""), std::string::npos) << r.output;
  const std::string walk = q(testing::source_dir() / "data" / "sketches" / "walk_with_hand_curve.json");
  EXPECT_NE(testing::run_app("query " + q(sample_db()) + " " + walk + " --curve-weight 1.5").exit_code, 0);
  EXPECT_NE(testing::run_app("query " + q(sample_db()) + " " + walk + " --time-sigma 0").exit_code, 0);
  const testing::CommandResult all = testing::run_app("query " + q(sample_db()) + " " + walk + " --all-snapshots");
  EXPECT_EQ(all.exit_code, 1);
  EXPECT_NE(all.output.find("\"all_snapshots\" lists one key pose's snapshots"), std::string::npos) << all.output;
}

TEST(CurveCliTest, EvalWithACurveShowsBothRows) {
  const testing::CommandResult r = testing::run_app("eval " + q(sample_db()) +
                                                    " --queries 12 --jitter 0.02 --cost points --backend cpu "
                                                    "--with-curve right_hand --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json out = json::parse(r.output);
  ASSERT_EQ(out["rows"].size(), 2u);
  EXPECT_TRUE(out["rows"][0]["curve"].is_null());
  EXPECT_EQ(out["rows"][1]["curve"], "right_hand");
  EXPECT_EQ(out["with_curve"], "right_hand");
  const testing::CommandResult text = testing::run_app(
      "eval " + q(sample_db()) + " --queries 5 --jitter 0.02 --cost points --backend cpu --with-curve left_foot");
  ASSERT_EQ(text.exit_code, 0) << text.output;
  EXPECT_NE(text.output.find("left_foot"), std::string::npos) << text.output;
  const testing::CommandResult bad = testing::run_app("eval " + q(sample_db()) + " --with-curve tail");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("--with-curve tail: not a standard joint"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace s2m::engine
