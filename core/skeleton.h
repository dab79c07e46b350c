#pragma once
// The standard skeleton of the method (Yoo 2012, Figure 3.2): 21 joints that every
// clip is converted to, whatever skeleton it was captured with.
//
// Joint positions are points; the bone of joint j runs from kParent[j] to j. A
// joint's rotation (in the motion database) turns its own bone, so branching
// joints (pelvis, collar) need no extra dummy bones.

#include <array>
#include <glm/vec3.hpp>
#include <string_view>

namespace s2m::core {

inline constexpr int kJoints = 21;
// The positions of one pose's joints, [joint], metres, y up: the one joint-positions type.
using JointPositions = std::array<glm::vec3, kJoints>;

enum Joint : int {
  kPelvis = 0,
  kLeftHip,
  kRightHip,
  kLowerSpine,
  kUpperSpine,
  kCollar,
  kLeftKnee,
  kRightKnee,
  kLeftFoot,   // ankle: toes are dropped
  kRightFoot,
  kLowerNeck,
  kUpperNeck,
  kHead,       // top of the head
  kLeftShoulder,
  kRightShoulder,
  kLeftElbow,
  kRightElbow,
  kLeftHandDummy,  // wrist: carries the hand's bone, never matched (weight 0)
  kRightHandDummy,
  kLeftHand,       // end of the wrist segment: fingers and thumbs are dropped
  kRightHand,
};

// Parent of each joint, -1 for the pelvis (the root). Parents come before children,
// so one pass in index order does forward kinematics.
inline constexpr std::array<int, kJoints> kParent = {
    -1,                          // pelvis
    kPelvis, kPelvis,            // hips
    kPelvis, kLowerSpine,        // spine
    kUpperSpine,                 // collar
    kLeftHip, kRightHip,         // knees
    kLeftKnee, kRightKnee,       // feet
    kCollar, kLowerNeck,         // neck
    kUpperNeck,                  // head
    kCollar, kCollar,            // shoulders
    kLeftShoulder, kRightShoulder,   // elbows
    kLeftElbow, kRightElbow,         // hand dummies
    kLeftHandDummy, kRightHandDummy  // hands
};

// Matching weight of each joint's bone, Table 4.1 of the method.
inline constexpr std::array<float, kJoints> kMatchWeight = {
    0.0f,                 // pelvis
    0.008f, 0.008f,       // hips
    0.032f, 0.016f,       // lower, upper spine
    0.032f,               // collar
    0.113f, 0.113f,       // knees
    0.129f, 0.129f,       // feet
    0.016f, 0.016f,       // lower, upper neck
    0.048f,               // head
    0.008f, 0.008f,       // shoulders
    0.081f, 0.081f,       // elbows
    0.0f, 0.0f,           // hand dummies
    0.081f, 0.081f,       // hands
};

// The same joint on the other side; central joints map to themselves.
inline constexpr std::array<int, kJoints> kMirror = {
    kPelvis,     kRightHip,      kLeftHip,      kLowerSpine,     kUpperSpine,     kCollar,    kRightKnee,
    kLeftKnee,   kRightFoot,     kLeftFoot,     kLowerNeck,      kUpperNeck,      kHead,      kRightShoulder,
    kLeftShoulder, kRightElbow,  kLeftElbow,    kRightHandDummy, kLeftHandDummy,  kRightHand, kLeftHand,
};

// snake_case names, as used in name maps, query files and JSON output.
inline constexpr std::array<std::string_view, kJoints> kJointName = {
    "pelvis",          "left_hip",         "right_hip",  "lower_spine", "upper_spine",    "collar",
    "left_knee",       "right_knee",       "left_foot",  "right_foot",  "lower_neck",     "upper_neck",
    "head",            "left_shoulder",    "right_shoulder", "left_elbow", "right_elbow", "left_hand_dummy",
    "right_hand_dummy", "left_hand",       "right_hand",
};

// Index of a joint by its snake_case name, or -1.
int joint_from_name(std::string_view name);

}  // namespace s2m::core
