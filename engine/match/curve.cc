#include "engine/match/curve.h"

#include <algorithm>
#include <glm/geometric.hpp>

#include "core/pose.h"

namespace s2m::engine {

CurveCode encode_drawn_curve(std::span<const glm::vec2> points) {
  return encode_curve_points([&](int k) { return points[static_cast<size_t>(k)]; }, static_cast<int>(points.size()),
                             glm::vec2(0.0f));
}

std::vector<int32_t> sub_window_lengths(int32_t max_samples) {
  std::vector<int32_t> out;
  if (max_samples < 2) return out;
  out.push_back(max_samples);
  for (int i = 1; static_cast<int>(out.size()) < kMaxSubWindowLengths; ++i) {
    const auto l = static_cast<int32_t>(std::lround(max_samples * std::pow(0.8, i)));
    if (l < kMinSubWindowSamples) break;
    if (l != out.back()) out.push_back(l);
  }
  return out;
}

int32_t sub_window_starts(int32_t length, int32_t samples, int32_t anchor, int32_t& first) {
  first = anchor < 0 ? 0 : std::max(0, anchor - length + 1);
  const int32_t last = anchor < 0 ? samples - length : std::min(anchor, samples - length);
  return std::max(0, last - first + 1);
}

int32_t sub_window_count(std::span<const int32_t> lengths, int32_t samples, int32_t anchor) {
  int32_t n = 0, first = 0;
  for (int32_t l : lengths) n += sub_window_starts(l, samples, anchor, first);
  return n;
}

bool sub_window_at(std::span<const int32_t> lengths, int32_t samples, int32_t anchor, int32_t index, int32_t& length,
                   int32_t& start) {
  for (int32_t l : lengths) {
    int32_t first = 0;
    const int32_t n = sub_window_starts(l, samples, anchor, first);
    if (index < n) {
      length = l;
      start = first + index;
      return true;
    }
    index -= n;
  }
  return false;
}

TrajectoryHit match_polyline(const CurveCode& drawn, std::span<const glm::vec2> samples) {
  const auto n = static_cast<int32_t>(samples.size());
  const std::vector<int32_t> lengths = sub_window_lengths(n);
  return best_sub_window(
      drawn, [&](int k) { return samples[static_cast<size_t>(k)]; }, n, -1, lengths);
}

// ---- Tracks ------------------------------------------------------------------------

int32_t JointTracks::sample_at(int32_t clip, double seconds) const {
  const int32_t n = count[static_cast<size_t>(clip)];
  const auto k = static_cast<int64_t>(std::llround(seconds * kTrackRate));
  return static_cast<int32_t>(std::clamp<int64_t>(k, 0, std::max(n - 1, 0)));
}

JointTracks build_joint_tracks(const core::MotionDb& motion) {
  using core::kJoints;
  JointTracks t;
  for (const core::ClipInfo& c : motion.clips) {
    const double duration = c.duration();
    const int32_t n = c.frame_count > 0 ? static_cast<int32_t>(std::floor(duration * kTrackRate + 1e-9)) + 1 : 0;
    t.first.push_back(t.total);
    t.count.push_back(n);
    t.total += n;
  }
  t.positions.resize(static_cast<size_t>(t.total) * kJoints * 3);
  t.rotations.resize(static_cast<size_t>(t.total) * kJoints);
  core::JointPositions p0, p1;
  std::array<glm::quat, kJoints> w0, w1;
  for (size_t ci = 0; ci < motion.clips.size(); ++ci) {
    const core::ClipInfo& c = motion.clips[ci];
    const std::span<const glm::vec3, kJoints> rest(motion.rest_offsets.data() + ci * kJoints, kJoints);
    const auto fk = [&](int64_t f, core::JointPositions& p, std::array<glm::quat, kJoints>& w) {
      const size_t at = static_cast<size_t>(c.first_frame + f);
      core::forward_kinematics(rest,
                               std::span<const glm::quat, kJoints>(motion.rotations.data() + at * kJoints, kJoints),
                               motion.root_positions[at], p, w.data());
    };
    int64_t have0 = -1, have1 = -1;  // frames held in p0/w0 and p1/w1
    for (int32_t k = 0; k < t.count[ci]; ++k) {
      const double f = k / kTrackRate * c.fps;
      const auto f0 = std::min<int64_t>(static_cast<int64_t>(std::floor(f + 1e-9)), c.frame_count - 1);
      const int64_t f1 = std::min<int64_t>(f0 + 1, c.frame_count - 1);
      const float a = static_cast<float>(std::clamp(f - static_cast<double>(f0), 0.0, 1.0));
      if (have0 != f0) {
        if (have1 == f0)
          p0 = p1, w0 = w1;
        else
          fk(f0, p0, w0);
        have0 = f0;
      }
      if (have1 != f1) {
        fk(f1, p1, w1);
        have1 = f1;
      }
      const int64_t s = t.first[ci] + k;
      for (int j = 0; j < kJoints; ++j) {
        const glm::vec3 p = p0[j] + (p1[j] - p0[j]) * a;
        float* out = t.positions.data() + (static_cast<size_t>(j) * static_cast<size_t>(t.total) + s) * 3;
        out[0] = p.x, out[1] = p.y, out[2] = p.z;
        const glm::quat q1 = glm::dot(w0[j], w1[j]) < 0 ? -w1[j] : w1[j];
        t.rotations[static_cast<size_t>(s) * kJoints + j] = glm::normalize(w0[j] * (1 - a) + q1 * a);
      }
    }
  }
  return t;
}

// ---- Rotation curves ---------------------------------------------------------------

namespace {

// Axis times angle of a unit quaternion, the angle in [0, pi].
glm::vec3 rotation_vector(glm::quat q) {
  if (q.w < 0) q = -q;
  const glm::vec3 v(q.x, q.y, q.z);
  const float s = glm::length(v);
  if (s < 1e-12f) return 2.0f * v;  // small angles: sin(a/2) ~ a/2
  return v * (2.0f * std::atan2(s, q.w) / s);
}

}  // namespace

float compare_rotation(const DrawnRotation& drawn, const glm::vec3& real) {
  const float angle = glm::length(real);
  if (!drawn.valid || angle < kMinTurn) return 0.0f;
  const glm::vec3 axis = real / angle;
  float best = 0;
  for (int s = 0; s < 2; ++s) {
    if (!(drawn.angle[s] > 0)) continue;
    const float a = std::max(0.0f, glm::dot(drawn.axis[s], axis));
    const float ratio = std::min(angle, drawn.angle[s]) / std::max(angle, drawn.angle[s]);
    best = std::max(best, a * ratio);
  }
  return best;
}

TrajectoryHit best_rotation_window(const DrawnRotation& drawn, const JointTracks& tracks, int joint, int64_t first,
                                   int32_t count, int32_t anchor, const Camera& camera,
                                   std::span<const int32_t> lengths) {
  // acc[k]: rotation vector accumulated from sample 0 to k of the window, screen axes.
  const glm::vec3 ez = glm::cross(camera.ex, camera.ey);
  std::vector<glm::vec3> acc(static_cast<size_t>(std::max(count, 1)), glm::vec3(0.0f));
  for (int32_t k = 1; k < count; ++k) {
    const glm::quat a = tracks.rotations[static_cast<size_t>(first + k - 1) * core::kJoints + joint];
    const glm::quat b = tracks.rotations[static_cast<size_t>(first + k) * core::kJoints + joint];
    const glm::vec3 w = rotation_vector(b * glm::inverse(a));  // world frame, from sample k-1 to k
    acc[k] = acc[k - 1] + glm::vec3(glm::dot(camera.ex, w), glm::dot(camera.ey, w), glm::dot(ez, w));
  }
  TrajectoryHit best;
  best.score = -1;
  const int32_t n = sub_window_count(lengths, count, anchor);
  for (int32_t index = 0; index < n; ++index) {
    int32_t length = 0, start = 0;
    sub_window_at(lengths, count, anchor, index, length, start);
    const float score = compare_rotation(drawn, acc[start + length - 1] - acc[start]);
    if (score > best.score) best = {score, start, length};
  }
  if (best.score < 0) best = {};
  return best;
}

}  // namespace s2m::engine
