#pragma once
// Merging ranges of clips into one animation: section 3.5 of Yoo 2012 ("Animation
// Merging", Figure 3.10), with the root connected across ranges and one output skeleton.
//
// Each range is sampled at the output rate from the motion database (per-joint slerp
// between the two nearest source frames, the root lerped). Then, range by range in
// timeline order:
//   - Retargeting: the output uses one set of rest offsets (the skeleton clip's). A
//     range from a clip with other rest offsets is turned so every bone points where
//     the source bone points: W_out[j] = W_src[j] * Q[j], Q[j] the shortest rotation
//     taking the output's rest bone direction onto the source's, i.e. local_out[j] =
//     Q[parent]^-1 * local_src[j] * Q[j]; the root's path is scaled by the ratio of leg
//     lengths. A clip with the skeleton clip's rest offsets is copied untouched.
//   - Root alignment: each range after the first is turned about the vertical axis and
//     moved horizontally (never vertically) so that its root's heading and position
//     meet the motion before it: at the middle of an overlap, or, across a gap, where
//     the previous range ends plus the distance the two ranges' root velocities cover
//     over the gap. The first range stays where it is in its clip (so the query's
//     camera still sees it as matched).
//   - Overlap -> transition: over [start of the later range, end of the earlier one]
//     the two poses are blended with the smoothstep weight w = 3s^2 - 2s^3 (s from 0 to
//     1 across the overlap): every joint's local rotation (and the root's world
//     rotation) by slerp along the shortest path (one quaternion is negated when their
//     dot product is negative), the root position by lerp.
//   - Gap -> interpolation: from the last pose of the earlier range to the first pose
//     of the later one, rotations by shortest-path slerp with the smoothstep weight,
//     the root's horizontal path by a cubic Hermite curve that leaves and arrives with
//     the two ranges' root velocities, its height by the smoothstep weight.
//   - Ranges that touch exactly (transition 0) meet in a cut: the root is continuous,
//     the pose is not.
// A smoothstep transition over D seconds at F frames per second turns a joint by at
// most 1.5 / (D F) of the angle between the two blended poses per output frame, on top
// of the motion of the poses themselves.

#include <array>
#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <span>
#include <string>
#include <vector>

#include "core/database.h"
#include "core/skeleton.h"
#include "viewer/timeline.h"

namespace s2m::viewer {

enum class BindPose {
  kRest,  // the skeleton clip's rest pose (the capture's T-pose, usually)
  kMean,  // the skeleton clip's mean pose (Pena 2011), root upright and facing +z
};

struct BlendOptions {
  double fps = 30;         // output frames per second
  int skeleton_clip = -1;  // clip whose rest offsets the output uses; -1: the first range's
  BindPose bind_pose = BindPose::kRest;
};

enum class SeamKind { kTransition, kInterpolation, kCut };

struct Seam {
  SeamKind kind;
  int from = 0, to = 0;       // indices of the two ranges (timeline order)
  double start = 0, end = 0;  // output seconds; start == end for a cut
};

// One animation of the standard skeleton, ready to export or render.
struct Animation {
  double fps = 30;
  std::string skeleton_clip;  // whose bone lengths these are
  // Metres, bone vectors from the parent joint, as core::MotionDb::rest_offsets.
  core::JointPositions rest_offsets{};
  // Local rotations of the bind pose that an export writes as its rest pose; all
  // identity for the rest pose itself. It does not change `rotations`.
  std::array<glm::quat, core::kJoints> bind_pose;
  // [frame * kJoints + joint]: local rotations as in core::MotionDb::rotations.
  std::vector<glm::quat> rotations;
  // [frame], metres, world, y up: the pelvis.
  std::vector<glm::vec3> root_positions;
  std::vector<Seam> seams;
  // Where each range plays on the output timeline, for labels.
  struct Span {
    std::string label;
    double start = 0, end = 0;  // output seconds
  };
  std::vector<Span> ranges;

  Animation() { bind_pose.fill(glm::quat(1, 0, 0, 0)); }
  int frame_count() const { return static_cast<int>(root_positions.size()); }
  double duration() const { return frame_count() > 1 ? (frame_count() - 1) / fps : 0.0; }
  std::span<const glm::quat, core::kJoints> pose(int frame) const {
    return std::span<const glm::quat, core::kJoints>(rotations.data() + static_cast<size_t>(frame) * core::kJoints,
                                                     core::kJoints);
  }
  // World joint positions (core::forward_kinematics of the frame).
  core::JointPositions positions(int frame) const;
};

// Merges the ranges (timeline order, as resolve_timeline returns them) into frames at
// options.fps from 0 to the end of the last range: round(end * fps) + 1 frames, the last
// the output frame nearest the end (within half a frame of it; past it, the last range's
// last pose held). Before the first range starts, its first pose is held. Asserts that
// the ranges are valid for `db`.
Animation blend(const core::MotionDb& db, std::span<const ResolvedRange> ranges, const BlendOptions& options);

// A whole timeline blended: resolved (resolve_timeline), its skeleton clip looked up
// and its bind pose chosen. Its fps and transition must be set (app/timeline_io.h
// settle_timeline). The resolved ranges go to `resolved` when given.
Animation blend_timeline(const core::MotionDb& db, const Timeline& timeline,
                         std::vector<ResolvedRange>* resolved = nullptr);

// The pieces of the merge, for tests.
// Slerp from a to b along the shorter arc: b is negated first when dot(a, b) < 0.
glm::quat slerp_shortest(const glm::quat& a, glm::quat b, float t);
// 3s^2 - 2s^3 for s clamped to [0, 1].
double smoothstep(double s);
// Heading of a root rotation: the angle (radians, about +y) of its twist about the
// vertical axis, 2 atan2(q.y, q.w).
float heading(const glm::quat& root_rotation);
// Angle in radians between two rotations, blind to the quaternions' signs.
float rotation_angle(const glm::quat& a, const glm::quat& b);

}  // namespace s2m::viewer
