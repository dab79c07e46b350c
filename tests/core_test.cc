// Standard skeleton tables, forward kinematics against hand-computed positions, and
// quaternion averaging.

#include <gtest/gtest.h>

#include <glm/gtc/quaternion.hpp>
#include <random>

#include "core/pose.h"
#include "core/skeleton.h"

namespace s2m::core {
namespace {

TEST(SkeletonTest, ParentsComeFirstAndMirrorIsAnInvolution) {
  for (int j = 1; j < kJoints; ++j) EXPECT_LT(kParent[j], j) << kJointName[j];
  EXPECT_EQ(kParent[kPelvis], -1);
  for (int j = 0; j < kJoints; ++j) {
    EXPECT_EQ(kMirror[kMirror[j]], j);
    EXPECT_FLOAT_EQ(kMatchWeight[j], kMatchWeight[kMirror[j]]) << kJointName[j];
    EXPECT_EQ(joint_from_name(kJointName[j]), j);
  }
  EXPECT_EQ(joint_from_name("left_toe"), -1);
  // Table 4.1.
  EXPECT_FLOAT_EQ(kMatchWeight[kLeftFoot], 0.129f);
  EXPECT_FLOAT_EQ(kMatchWeight[kLeftKnee], 0.113f);
  EXPECT_FLOAT_EQ(kMatchWeight[kHead], 0.048f);
  EXPECT_FLOAT_EQ(kMatchWeight[kLeftHandDummy], 0.0f);
}

TEST(ForwardKinematicsTest, HandComputedChain) {
  std::array<glm::vec3, kJoints> rest{};
  std::array<glm::quat, kJoints> local;
  local.fill(glm::quat(1, 0, 0, 0));
  for (int j = 1; j < kJoints; ++j) rest[j] = glm::vec3(0, 0.1f, 0);
  rest[kLeftHip] = glm::vec3(0.1f, 0, 0);
  rest[kLeftKnee] = glm::vec3(0, -0.4f, 0);
  rest[kLeftFoot] = glm::vec3(0, -0.4f, 0);
  // Root turned 90 degrees about y: +x goes to -z.
  local[kPelvis] = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));
  // Knee bent 90 degrees about x (relative to the hip bone): -y goes to -z... in the hip frame.
  local[kLeftKnee] = glm::angleAxis(glm::radians(90.0f), glm::vec3(1, 0, 0));
  const glm::vec3 root(1, 2, 3);
  std::array<glm::vec3, kJoints> p;
  forward_kinematics(rest, local, root, p);
  EXPECT_NEAR(glm::distance(p[kPelvis], root), 0, 1e-6);
  // Hip: root + Ry(90) * (0.1,0,0) = root + (0,0,-0.1).
  EXPECT_NEAR(glm::distance(p[kLeftHip], root + glm::vec3(0, 0, -0.1f)), 0, 1e-6);
  // Knee bone: Ry(90) * Rx(90) * (0,-0.4,0). Rx(90): (0,-0.4,0) -> (0,0,-0.4); Ry(90): (0,0,-0.4) -> (-0.4,0,0).
  EXPECT_NEAR(glm::distance(p[kLeftKnee], p[kLeftHip] + glm::vec3(-0.4f, 0, 0)), 0, 1e-6);
  // The foot inherits the knee's rotation.
  EXPECT_NEAR(glm::distance(p[kLeftFoot], p[kLeftKnee] + glm::vec3(-0.4f, 0, 0)), 0, 1e-6);
  // An unrotated spine stays vertical above the root.
  EXPECT_NEAR(glm::distance(p[kCollar], root + glm::vec3(0, 0.3f, 0)), 0, 1e-6);
}

TEST(AverageRotationTest, IsBlindToSignAndFindsTheMean) {
  const glm::vec3 axis = glm::normalize(glm::vec3(1, 2, 3));
  std::vector<glm::quat> qs;
  for (float deg : {20.0f, 30.0f, 40.0f}) qs.push_back(glm::angleAxis(glm::radians(deg), axis));
  qs[1] = -qs[1];  // same rotation, other sign
  const glm::quat m = average_rotation(qs);
  const glm::quat want = glm::angleAxis(glm::radians(30.0f), axis);
  EXPECT_GT(std::abs(glm::dot(m, want)), 1 - 1e-6);
  EXPECT_EQ(average_rotation({}), glm::quat(1, 0, 0, 0));
}

TEST(AverageRotationTest, AgreesWithEulerBlindAverageOnWrappedAngles) {
  // Angles of 170 and -170 degrees about y: the mean is 180, not 0 as an Euler average says.
  std::vector<glm::quat> qs = {glm::angleAxis(glm::radians(170.0f), glm::vec3(0, 1, 0)),
                               glm::angleAxis(glm::radians(-170.0f), glm::vec3(0, 1, 0))};
  const glm::quat m = average_rotation(qs);
  EXPECT_GT(std::abs(glm::dot(m, glm::angleAxis(glm::radians(180.0f), glm::vec3(0, 1, 0)))), 1 - 1e-5);
}

}  // namespace
}  // namespace s2m::core
