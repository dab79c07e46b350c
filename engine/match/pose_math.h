#pragma once
// The arithmetic every pose-matching backend shares: which bones are compared, the
// camera, the sketch prepared for the four left/right labellings, the two costs and
// the search grid. shaders/pose_match.comp mirrors it line for line.

#include <array>
#include <cmath>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "core/camera.h"
#include "core/skeleton.h"
#include "engine/match/matcher.h"

namespace s2m::engine {

// The compared bones: every joint with a Table 4.1 weight, from its parent, except that
// a hand is compared from its elbow (the hand dummy is never drawn).
inline constexpr int kBones = 18;
inline constexpr std::array<int, kBones> kBoneJoint = {
    core::kLeftHip,    core::kRightHip,  core::kLowerSpine,   core::kUpperSpine,    core::kCollar,
    core::kLeftKnee,   core::kRightKnee, core::kLeftFoot,     core::kRightFoot,     core::kLowerNeck,
    core::kUpperNeck,  core::kHead,      core::kLeftShoulder, core::kRightShoulder, core::kLeftElbow,
    core::kRightElbow, core::kLeftHand,  core::kRightHand};
inline constexpr std::array<int, kBones> kBoneParent = {
    core::kPelvis,   core::kPelvis,   core::kPelvis,       core::kLowerSpine,    core::kUpperSpine, core::kLeftHip,
    core::kRightHip, core::kLeftKnee, core::kRightKnee,    core::kCollar,        core::kLowerNeck,  core::kUpperNeck,
    core::kCollar,   core::kCollar,   core::kLeftShoulder, core::kRightShoulder, core::kLeftElbow,  core::kRightElbow};

// For each bone, the bone that ends at its parent joint, or -1 when its parent is the
// pelvis: chaining bone vectors in index order gives every joint relative to the pelvis.
inline constexpr std::array<int, kBones> kBoneParentBone = {-1, -1, -1, 2, 3, 0,  1,  5,  6,
                                                            4,  9,  10, 4, 4, 12, 13, 14, 15};

// The labelling bit that swaps a joint with its mirror: 1 for the arms' joints, 2 for
// the legs', 0 for the others.
constexpr int swap_bit(int joint) {
  using namespace core;
  switch (joint) {
    case kLeftShoulder:
    case kRightShoulder:
    case kLeftElbow:
    case kRightElbow:
    case kLeftHandDummy:
    case kRightHandDummy:
    case kLeftHand:
    case kRightHand: return 1;
    case kLeftHip:
    case kRightHip:
    case kLeftKnee:
    case kRightKnee:
    case kLeftFoot:
    case kRightFoot: return 2;
    default: return 0;
  }
}

// Joint relabelling of a sketch for labelling `labelling` (bit 0: arms swapped, bit 1: legs).
int relabel(int joint, int labelling);

// The orthographic camera is core/camera.h's, the one the viewer renders with.
using Camera = core::CameraAxes;
using core::camera_axes;

// The sketch ready for comparison, for each of the four labellings c:
//   kAngle:  dir[c][b] is the drawn bone b as a unit vector, weight[c][b] its Table 4.1
//            weight (0 when not drawn), weight_sum[c] the sum of the weights.
//   kPoints: dir[c][b] is the drawn joint at the end of bone b, relative to the centroid
//            of the drawn points (the pelvis and those joints), the whole set scaled to
//            unit size: sum w |p|^2 = 1 with the pelvis's own term included;
//            weight[c][b] is 1 when that joint was drawn, 0 when not; weight_sum[c] counts
//            the drawn points, pelvis included (it is required). The pelvis's centred
//            position is -sum_b weight dir, since the weighted centred points sum to 0.
struct PreparedSketch {
  Cost cost;
  std::array<std::array<glm::vec2, kBones>, 4> dir{};
  std::array<std::array<float, kBones>, 4> weight{};
  std::array<float, 4> weight_sum{};
};

// Throws core::InputError when too little was drawn to compare (fewer than two weighted
// bones for kAngle; no pelvis, or fewer than three points, for kPoints).
PreparedSketch prepare_sketch(const Sketch2D& sketch, Cost cost);

// Score of projected bone vectors r[b] (screen units) for labelling `labelling`; the points
// of kPoints are rebuilt from the bones with kBoneParentBone.
float score_projected(const PreparedSketch& p, int labelling, const std::array<glm::vec2, kBones>& r);

// The search grid: camera (i, j), i, j in 0..4, of an iteration centred on (yaw, pitch)
// (radians; ignored in iteration 0).
struct GridStep {
  float yaw_step, pitch_step;  // radians between neighbouring cameras
};
inline GridStep grid_step(const CameraSearch& s, int iteration) {
  const float shrink = std::pow(1.0f / s.shrink, static_cast<float>(iteration));
  const float pitch_span = s.pitch_max - s.pitch_min;
  return {static_cast<float>(2 * M_PI / 5) * shrink, pitch_span / 4 * shrink};
}
inline float grid_yaw(const CameraSearch& s, int iteration, int i, float centre) {
  const GridStep g = grid_step(s, iteration);
  return iteration == 0 ? i * g.yaw_step : centre + (i - 2) * g.yaw_step;
}
inline float grid_pitch(const CameraSearch& s, int iteration, int j, float centre) {
  const GridStep g = grid_step(s, iteration);
  const float lo = s.pitch_min, hi = s.pitch_max;
  const float p = iteration == 0 ? lo + j * g.pitch_step : centre + (j - 2) * g.pitch_step;
  return std::fmin(std::fmax(p, lo), hi);
}

// Yaw wrapped to [0, 2 pi) radians.
float wrap_yaw(float yaw_radians);
// Yaw in degrees in [0, 360): for the JSON and text edges only.
float yaw_degrees(float yaw_radians);
inline double degrees(double radians) { return radians * (180.0 / M_PI); }

// cos t(yaw) = a + b cos(yaw) + c sin(yaw): the cosine between unit bones u (fixed) and v turned by
// yaw about the vertical, with a = u.y v.y, b = u.x v.x + u.z v.z, c = u.x v.z - u.z v.x (eval/pose_floor.h
// bounds pose errors with it; engine/rank/consensus.h turns a pose by its best yaw).
struct TurnCosine {
  double a, b, c;
};
inline TurnCosine turn_cosine(const glm::vec3& u, const glm::vec3& v) {
  return {static_cast<double>(u.y) * v.y, static_cast<double>(u.x) * v.x + static_cast<double>(u.z) * v.z,
          static_cast<double>(u.x) * v.z - static_cast<double>(u.z) * v.x};
}

}  // namespace s2m::engine
