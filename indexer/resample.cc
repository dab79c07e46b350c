#include "indexer/resample.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/error.h"

namespace s2m::indexer {

namespace {

using core::kJoints;

std::vector<int> candidate_frames(const StandardClip& clip, double rate) {
  std::vector<int> frames;
  const int n = clip.info.frame_count;
  // Source frames per candidate; below one frame every frame is a candidate, and the
  // loop steps by whole frames (a BVH's "Frame Time: 500000" made it turn 90 million
  // times for 6 frames: found by fuzzing, tests/fuzz_regressions/bvh).
  const double step = std::max(1.0, clip.info.fps / rate);
  for (int k = 0;; ++k) {
    const int f = static_cast<int>(std::lround(k * step));
    if (f >= n) break;
    if (frames.empty() || f != frames.back()) frames.push_back(f);
  }
  if (frames.empty() || frames.back() != n - 1) frames.push_back(n - 1);
  return frames;
}

// Unit directions of the weighted bones with the heading removed, [candidate][bone].
std::vector<core::JointPositions> bone_directions(const StandardClip& clip, const std::vector<int>& frames) {
  std::vector<core::JointPositions> dirs(frames.size());
  for (size_t k = 0; k < frames.size(); ++k) {
    const core::JointPositions p = clip.pose(frames[k]);
    const glm::vec3 hip = p[core::kRightHip] - p[core::kLeftHip];
    const float yaw = std::atan2(hip.z, hip.x);  // turn the hip line onto +x
    const float c = std::cos(yaw), s = std::sin(yaw);
    for (int j = 0; j < kJoints; ++j) {
      const int parent = core::kParent[j];
      if (parent < 0 || core::kMatchWeight[j] <= 0) {
        dirs[k][j] = glm::vec3(0.0f);
        continue;
      }
      const glm::vec3 b = p[j] - p[parent];
      const glm::vec3 r(c * b.x + s * b.z, b.y, -s * b.x + c * b.z);
      const float len = glm::length(r);
      dirs[k][j] = len > 0 ? r / len : glm::vec3(0.0f);
    }
  }
  return dirs;
}

float angle_between(const glm::vec3& a, const glm::vec3& b) {
  return std::acos(std::clamp(glm::dot(a, b), -1.0f, 1.0f));
}

}  // namespace

std::vector<int> resample(const StandardClip& clip, const core::ResampleParams& params) {
  const std::vector<int> frames = candidate_frames(clip, params.snapshot_rate);
  if (params.method == core::ResampleMethod::kTime) return frames;

  const auto dirs = bone_directions(clip, frames);
  const float threshold = static_cast<float>(params.angle_threshold * M_PI / 180.0);
  const float a_min = threshold / 6.0f;
  const double min_motion = 1e-4;  // squared direction change below which a bone counts as still
  std::vector<int> kept = {frames.front()};
  size_t last = 0;
  for (size_t k = 1; k < frames.size(); ++k) {
    if (k + 1 == frames.size()) {
      kept.push_back(frames[k]);
      break;
    }
    float a = 0.0f;
    bool reversal = false;
    for (int j = 0; j < kJoints; ++j) {
      if (core::kMatchWeight[j] <= 0) continue;
      a = std::max(a, angle_between(dirs[k][j], dirs[last][j]));
      if (core::kMatchWeight[j] >= 0.08f) {
        const glm::vec3 v0 = dirs[k][j] - dirs[k - 1][j];
        const glm::vec3 v1 = dirs[k + 1][j] - dirs[k][j];
        // Equation 3.1: sgn(a, b) = 0 when a . b < 0, the bone turns back.
        if (glm::dot(v0, v0) > min_motion && glm::dot(v1, v1) > min_motion && glm::dot(v0, v1) < 0) reversal = true;
      }
    }
    const double waited = (frames[k] - frames[last]) / clip.info.fps;
    if (a >= threshold || (reversal && a >= a_min) || (waited >= params.time_threshold && a >= a_min)) {
      kept.push_back(frames[k]);
      last = k;
    }
  }
  return kept;
}

std::vector<int16_t> stored_positions(const StandardClip& clip, const std::vector<int>& kept) {
  std::vector<int16_t> out(kept.size() * core::kStoredPerSnapshot);
  for (size_t k = 0; k < kept.size(); ++k) {
    const core::JointPositions p = clip.pose(kept[k]);
    const int far = core::quantise_pose(p, out.data() + k * core::kStoredPerSnapshot);
    if (far >= 0) {
      const glm::vec3 d = p[far] - p[core::kPelvis];
      char metres[96];
      std::snprintf(metres, sizeof metres, "(%.2f, %.2f, %.2f) m from the pelvis, farther than the %.1f m", d.x, d.y,
                    d.z, core::kPositionReach);
      throw core::InputError(clip.info.source, "frame " + std::to_string(kept[k] + 1) + ": joint " +
                                                   std::string(core::kJointName[far]) + " lies " + metres +
                                                   " a snapshot can hold on each axis (is the rig in another unit?)");
    }
  }
  return out;
}

}  // namespace s2m::indexer
