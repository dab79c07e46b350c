#pragma once
// The arithmetic every pose-matching backend shares: which bones are compared, the
// camera, the sketch prepared for the four left/right labellings, the two costs and
// the search grid. shaders/pose_match.comp mirrors it line for line.

#include <array>
#include <cmath>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "core/skeleton.h"
#include "engine/matcher.h"

namespace s2m::engine {

// The compared bones: every joint with a Table 4.1 weight, from its parent, except that
// a hand is compared from its elbow (the hand dummy is never drawn).
inline constexpr int kBones = 18;
inline constexpr std::array<int, kBones> kBoneJoint = {
    core::kLeftHip,      core::kRightHip,      core::kLowerSpine, core::kUpperSpine, core::kCollar,
    core::kLeftKnee,     core::kRightKnee,     core::kLeftFoot,   core::kRightFoot,  core::kLowerNeck,
    core::kUpperNeck,    core::kHead,          core::kLeftShoulder, core::kRightShoulder, core::kLeftElbow,
    core::kRightElbow,   core::kLeftHand,      core::kRightHand};
inline constexpr std::array<int, kBones> kBoneParent = {
    core::kPelvis,       core::kPelvis,        core::kPelvis,     core::kLowerSpine, core::kUpperSpine,
    core::kLeftHip,      core::kRightHip,      core::kLeftKnee,   core::kRightKnee,  core::kCollar,
    core::kLowerNeck,    core::kUpperNeck,     core::kCollar,     core::kCollar,     core::kLeftShoulder,
    core::kRightShoulder, core::kLeftElbow,    core::kRightElbow};

// Joint relabelling of a sketch for labelling `combo` (bit 0: arms swapped, bit 1: legs).
int relabel(int joint, int combo);

// Screen axes of the orthographic camera at yaw / pitch (radians): a point P lands at
// (dot(ex, P), dot(ey, P)), y up. Pitch > 0 looks down from above the horizon.
struct Camera {
  glm::vec3 ex, ey;
};
inline Camera camera_axes(float yaw, float pitch) {
  const float cy = std::cos(yaw), sy = std::sin(yaw), cp = std::cos(pitch), sp = std::sin(pitch);
  return {glm::vec3(cy, 0.0f, sy), glm::vec3(sp * sy, cp, -sp * cy)};
}

// The sketch ready for comparison, for each of the four labellings:
//   dir[c][b]: the drawn bone vector, for kVector divided by the drawing's weighted size
//              sqrt(sum w |v|^2), for kAngle a unit vector;
//   weight[c][b]: the bone's Table 4.1 weight, 0 when the bone was not drawn.
struct PreparedSketch {
  Cost cost;
  std::array<std::array<glm::vec2, kBones>, 4> dir{};
  std::array<std::array<float, kBones>, 4> weight{};
  std::array<float, 4> weight_sum{};
};

// Throws core::InputError when fewer than two weighted bones were drawn.
PreparedSketch prepare_sketch(const Sketch2D& sketch, Cost cost);

// Score of projected bone vectors r[b] (screen units) for labelling `combo`.
float score_projected(const PreparedSketch& p, int combo, const std::array<glm::vec2, kBones>& r);

// The search grid: camera (i, j), i, j in 0..4, of an iteration centred on (yaw, pitch)
// (radians; ignored in iteration 0).
struct GridStep {
  float yaw_step, pitch_step;  // radians between neighbouring cameras
};
inline GridStep grid_step(const CameraSearch& s, int iteration) {
  const float shrink = std::pow(1.0f / s.shrink, static_cast<float>(iteration));
  const float pitch_span = (s.pitch_max - s.pitch_min) * static_cast<float>(M_PI / 180.0);
  return {static_cast<float>(2 * M_PI / 5) * shrink, pitch_span / 4 * shrink};
}
inline float grid_yaw(const CameraSearch& s, int iteration, int i, float centre) {
  const GridStep g = grid_step(s, iteration);
  return iteration == 0 ? i * g.yaw_step : centre + (i - 2) * g.yaw_step;
}
inline float grid_pitch(const CameraSearch& s, int iteration, int j, float centre) {
  const GridStep g = grid_step(s, iteration);
  const float lo = s.pitch_min * static_cast<float>(M_PI / 180.0), hi = s.pitch_max * static_cast<float>(M_PI / 180.0);
  const float p = iteration == 0 ? lo + j * g.pitch_step : centre + (j - 2) * g.pitch_step;
  return std::fmin(std::fmax(p, lo), hi);
}

// Yaw in degrees in [0, 360).
float yaw_degrees(float yaw_radians);

}  // namespace s2m::engine
