// Query files and stroke-based skeleton extraction (section 3.3).

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "engine/sketch/query.h"
#include "tests/test_util.h"

namespace s2m::engine {
namespace {

using nlohmann::json;

std::string error_of(const std::string& text) {
  try {
    parse_query(json::parse(text), "q.json");
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(QueryTest, RejectsMalformedQueriesSayingWhat) {
  EXPECT_NE(error_of("[1, 2]").find("must be a JSON object"), std::string::npos);
  EXPECT_NE(error_of("{\"poses\": []}").find("non-empty array"), std::string::npos);
  EXPECT_NE(error_of("{\"width\": -3, \"poses\": [{}]}").find("\"width\" must be a positive number"), std::string::npos);
  EXPECT_NE(error_of("{\"poses\": [{}]}").find("poses[0]: needs either \"strokes\" or \"joints\""), std::string::npos);
  const std::string unknown =
      error_of(R"({"poses": [{"strokes": [{"part": "spine", "points": [[0,0],[0,1]]}, {"part": "tail", "points": [[0,0],[1,1]]}]}]})");
  EXPECT_NE(unknown.find("poses[0].strokes[1]: unknown part \"tail\""), std::string::npos) << unknown;
  const std::string short_stroke = error_of(R"({"poses": [{"strokes": [{"part": "spine", "points": [[0,0]]}]}]})");
  EXPECT_NE(short_stroke.find("needs at least two points, has 1"), std::string::npos) << short_stroke;
  const std::string bad_point = error_of(R"({"poses": [{"strokes": [{"points": [[0,0],[1,"x"]]}]}]})");
  EXPECT_NE(bad_point.find("strokes[0].points[1]: must be a point [x, y]"), std::string::npos) << bad_point;
  const std::string no_spine = error_of(R"({"poses": [{"strokes": [{"part": "head", "points": [[0,0],[1,1]]}]}]})");
  EXPECT_NE(no_spine.find("needs a spine stroke"), std::string::npos) << no_spine;
  const std::string three_arms = error_of(
      R"({"poses": [{"strokes": [{"part": "spine", "points": [[0,0],[0,1]]}, {"part": "arm", "points": [[0,0],[1,1]]},
          {"part": "arm", "points": [[0,0],[1,1]]}, {"part": "arm", "points": [[0,0],[1,1]]}]}]})");
  EXPECT_NE(three_arms.find("a third arm stroke"), std::string::npos) << three_arms;
  const std::string bad_joint = error_of(R"({"poses": [{"joints": {"pelvis": [0,0], "collar": [0,1], "tail": [1,1]}}]})");
  EXPECT_NE(bad_joint.find("unknown joint \"tail\""), std::string::npos) << bad_joint;
  const std::string no_collar = error_of(R"({"poses": [{"joints": {"pelvis": [0,0]}}]})");
  EXPECT_NE(no_collar.find("needs at least \"pelvis\" and \"collar\""), std::string::npos) << no_collar;
  // JSON text has no NaN, but a program can hand one over.
  json nan_query = json::parse(R"({"poses": [{"joints": {"pelvis": [0, 0], "collar": [0,1]}}]})");
  nan_query["poses"][0]["joints"]["pelvis"][1] = std::nan("");
  try {
    parse_query(nan_query, "q.json");
    ADD_FAILURE() << "NaN accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("joints.pelvis: is not a finite point"), std::string::npos) << e.what();
  }
}

TEST(QueryTest, ReadsFilesAndNamesThemInErrors) {
  testing::TempDir dir;
  testing::write_text(dir / "broken.json", "{\"poses\": [");
  try {
    read_query((dir / "broken.json").string());
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.json: not valid JSON"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_query((dir / "missing.json").string()), core::InputError);
  // A number too large for a double is bad input too, not a crash.
  testing::write_text(dir / "huge.json", R"({"poses": [{"joints": {"pelvis": [0, 1e999], "collar": [0,1]}}]})");
  EXPECT_THROW(read_query((dir / "huge.json").string()), core::InputError);
}

// A figure drawn in canvas coordinates (y down), standing with one bent arm.
const char* kStrokes = R"({"width": 800, "height": 600, "poses": [{"time": 1.5, "strokes": [
  {"points": [[400, 200], [400, 250], [400, 300], [400, 350]]},
  {"points": [[400, 140], [420, 160], [400, 180], [380, 160], [400, 140]]},
  {"points": [[400, 205], [440, 240], [480, 275], [520, 240], [560, 205]]},
  {"points": [[330, 280], [365, 242], [400, 205]]},
  {"part": "leg", "points": [[400, 350], [420, 425], [440, 500]]},
  {"part": "leg", "points": [[400, 350], [385, 425], [370, 500]]}]}]})";

TEST(SkeletonExtractionTest, FollowsTheDrawingOrderAndFindsTheJoints) {
  const Query q = parse_query(json::parse(kStrokes), "q.json");
  ASSERT_EQ(q.poses.size(), 1u);
  EXPECT_EQ(*q.poses[0].time, 1.5);
  const Sketch2D& s = q.poses[0].skeleton;
  auto at = [&](int j) { return glm::vec2(s.joints[j].x, -s.joints[j].y); };  // back to canvas y-down
  // The spine was drawn top-down; the end nearer the head is the collar.
  EXPECT_NEAR(glm::distance(at(core::kCollar), glm::vec2(400, 200)), 0, 1e-3);
  EXPECT_NEAR(glm::distance(at(core::kPelvis), glm::vec2(400, 350)), 0, 1e-3);
  EXPECT_NEAR(glm::distance(at(core::kLowerSpine), glm::vec2(400, 300)), 0, 1e-3);
  EXPECT_NEAR(glm::distance(at(core::kUpperSpine), glm::vec2(400, 250)), 0, 1e-3);
  // A closed head stroke: the head is its centre, the neck runs from the collar to its rim.
  EXPECT_NEAR(glm::distance(at(core::kHead), glm::vec2(400, 160)), 0, 1.5);
  EXPECT_LT(at(core::kUpperNeck).y, 200);
  EXPECT_GT(at(core::kUpperNeck).y, at(core::kHead).y);
  // The bent arm's elbow is where it turns; the straight arm was drawn hand first, and is
  // turned round to start at the collar, its elbow halfway.
  EXPECT_NEAR(glm::distance(at(core::kLeftElbow), glm::vec2(480, 275)), 0, 8);
  EXPECT_NEAR(glm::distance(at(core::kLeftHand), glm::vec2(560, 205)), 0, 1e-3);
  EXPECT_NEAR(glm::distance(at(core::kRightShoulder), glm::vec2(400, 205)), 0, 1e-3);
  EXPECT_NEAR(glm::distance(at(core::kRightHand), glm::vec2(330, 280)), 0, 1e-3);
  EXPECT_NEAR(glm::distance(at(core::kRightElbow), glm::vec2(365, 242.5)), 0, 2);
  EXPECT_NEAR(glm::distance(at(core::kLeftFoot), glm::vec2(440, 500)), 0, 1e-3);
  EXPECT_NEAR(glm::distance(at(core::kLeftKnee), glm::vec2(420, 425)), 0, 2);
  for (int j = 0; j < core::kJoints; ++j) EXPECT_TRUE(s.present[j]) << core::kJointName[j];
}

TEST(SkeletonExtractionTest, AHandDrawnBackToTheChestStartsAtTheShoulder) {
  // Both ends lie near the collar: the stroke's first point is the shoulder.
  const Query q = parse_query(json::parse(R"({"poses": [{"strokes": [
      {"part": "spine", "points": [[0, 100], [0, 0]]},
      {"part": "left_arm", "points": [[5, 2], [40, 30], [10, 20]]}]}]})"),
                              "q.json");
  const Sketch2D& s = q.poses[0].skeleton;
  EXPECT_NEAR(s.joints[core::kLeftShoulder].x, 5, 1e-4);
  EXPECT_NEAR(s.joints[core::kLeftHand].x, 10, 1e-4);
  EXPECT_NEAR(s.joints[core::kLeftElbow].x, 40, 1.0);
  EXPECT_FALSE(s.present[core::kRightHand]);
  EXPECT_FALSE(s.present[core::kHead]);
}

TEST(SkeletonExtractionTest, SampleSketchesParse) {
  for (const char* name : {"walk.json", "squat.json", "wave.json"}) {
    const Query q = read_query((testing::source_dir() / "data" / "sketches" / name).string());
    ASSERT_EQ(q.poses.size(), 1u) << name;
    EXPECT_TRUE(q.poses[0].skeleton.present[core::kLeftFoot]) << name;
  }
}

}  // namespace
}  // namespace s2m::engine
