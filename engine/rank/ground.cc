#include "engine/rank/ground.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

#include "engine/match/pose_math.h"

namespace s2m::engine {

namespace {

constexpr double kFloorPercentile = 0.05;

// The compared points (the pelvis and the joint ending each compared bone) the sketch drew.
std::vector<int> drawn_points(const Sketch2D& sketch) {
  std::vector<int> joints = {core::kPelvis};
  for (int b = 0; b < kBones; ++b)
    if (sketch.present[kBoneJoint[b]]) joints.push_back(kBoneJoint[b]);
  return joints;
}

bool has_feet(const Sketch2D& sketch) { return sketch.present[core::kLeftFoot] || sketch.present[core::kRightFoot]; }

template <typename Point>
double rms_size(const std::vector<int>& joints, Point point) {
  glm::dvec2 c(0.0);
  for (int j : joints) c += glm::dvec2(point(j));
  c /= static_cast<double>(joints.size());
  double sum = 0;
  for (int j : joints) {
    const glm::dvec2 d = glm::dvec2(point(j)) - c;
    sum += glm::dot(d, d);
  }
  return std::sqrt(sum / static_cast<double>(joints.size()));
}

float root_height(const core::Database& db, int32_t clip, int32_t frame) {
  const core::ClipInfo& c = db.motion.clips[static_cast<size_t>(clip)];
  return db.motion.root_positions[static_cast<size_t>(c.first_frame + frame)].y;
}

}  // namespace

float clip_ground_level(const core::Database& db, int32_t clip) {
  const core::ClipInfo& c = db.motion.clips[static_cast<size_t>(clip)];
  std::vector<float> ankle;
  for (int32_t s = c.first_snapshot; s < c.first_snapshot + c.snapshot_count; ++s) {
    const size_t i = static_cast<size_t>(s);
    const float lower = std::min(db.snapshots.joint(i, core::kLeftFoot).y, db.snapshots.joint(i, core::kRightFoot).y);
    ankle.push_back(root_height(db, clip, db.snapshots.frame[i]) + lower);
  }
  if (ankle.empty()) return std::numeric_limits<float>::quiet_NaN();
  const auto k = static_cast<std::ptrdiff_t>(kFloorPercentile * static_cast<double>(ankle.size() - 1));
  std::nth_element(ankle.begin(), ankle.begin() + k, ankle.end());
  return ankle[static_cast<size_t>(k)] - kAnkleHeight;
}

float frame_pelvis_height(const core::Database& db, int32_t clip, int32_t frame) {
  return root_height(db, clip, frame) - clip_ground_level(db, clip);
}

std::vector<float> pelvis_heights(const core::Database& db) {
  std::vector<float> h(db.snapshots.size(), std::numeric_limits<float>::quiet_NaN());
  for (size_t c = 0; c < db.motion.clips.size(); ++c) {
    const core::ClipInfo& clip = db.motion.clips[c];
    const float ground = clip_ground_level(db, static_cast<int32_t>(c));
    for (int32_t s = clip.first_snapshot; s < clip.first_snapshot + clip.snapshot_count; ++s)
      h[static_cast<size_t>(s)] =
          root_height(db, static_cast<int32_t>(c), db.snapshots.frame[static_cast<size_t>(s)]) - ground;
  }
  return h;
}

double drawn_ground_height(const Sketch2D& sketch, const GroundLine& g) {
  // parse_query refuses a line closer to vertical than horizontal, so b.x != a.x.
  const auto above = [&](int j) {
    const glm::vec2 p = sketch.joints[j];
    const double t = (static_cast<double>(p.x) - g.a.x) / (static_cast<double>(g.b.x) - g.a.x);
    return p.y - (g.a.y + t * (static_cast<double>(g.b.y) - g.a.y));
  };
  const double size = rms_size(drawn_points(sketch), [&](int j) { return sketch.joints[j]; });
  if (!(size > 0)) return 0.0;
  if (has_feet(sketch)) {
    double lowest = INFINITY;
    for (int f : {core::kLeftFoot, core::kRightFoot})
      if (sketch.present[f]) lowest = std::min(lowest, above(f));
    return lowest / size;
  }
  return above(core::kPelvis) / size;
}

namespace {

double predicted(const core::SnapshotDb& db, const std::vector<int>& joints, bool feet, float height, int32_t s,
                 float yaw, float pitch, int labelling) {
  if (!std::isfinite(height)) return std::numeric_limits<double>::quiet_NaN();
  const Camera cam = camera_axes(yaw, pitch);
  const size_t i = static_cast<size_t>(s);
  const double size = rms_size(joints, [&](int j) {
    const glm::vec3 x = db.joint(i, relabel(j, labelling));
    return glm::vec2(glm::dot(cam.ex, x), glm::dot(cam.ey, x));
  });
  // The ground under the support foot (pelvis at the origin) projects onto the line.
  const glm::vec3 lf = db.joint(i, core::kLeftFoot), rf = db.joint(i, core::kRightFoot);
  const glm::vec3 foot = lf.y <= rf.y ? lf : rf;
  const double line = glm::dot(cam.ey, glm::vec3(foot.x, -height, foot.z));
  if (!(size > 0)) return 0.0;
  if (!feet) return -line / size;
  return (std::min(glm::dot(cam.ey, lf), glm::dot(cam.ey, rf)) - line) / size;
}

}  // namespace

double predicted_ground_height(const core::SnapshotDb& db, const std::vector<float>& heights, const Sketch2D& sketch,
                               int32_t s, float yaw, float pitch, int labelling) {
  return predicted(db, drawn_points(sketch), has_feet(sketch), heights[static_cast<size_t>(s)], s, yaw, pitch,
                   labelling);
}

void apply_ground(ScoredSnapshots& scored, const core::SnapshotDb& db, const std::vector<float>& heights,
                  const Sketch2D& sketch, const GroundLine& ground, double weight) {
  const double drawn = drawn_ground_height(sketch, ground);
  const std::vector<int> joints = drawn_points(sketch);
  const bool feet = has_feet(sketch);
  for (size_t i = 0; i < scored.size(); ++i) {
    const double p = predicted(db, joints, feet, heights[i], static_cast<int32_t>(i), scored.yaw[i], scored.pitch[i],
                               scored.labelling[i]);
    if (!std::isfinite(p)) continue;
    // Clamped: a line drawn absurdly far away costs as much as one ten figure sizes off,
    // and every score stays finite.
    const double miss = std::clamp(std::abs(drawn - p) - kGroundTolerance, 0.0, 10.0);
    scored.score[i] -= static_cast<float>(weight * miss * miss);
  }
}

}  // namespace s2m::engine
