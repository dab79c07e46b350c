#include "viewer/blend.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "core/pose.h"

namespace s2m::viewer {

using core::kJoints;

namespace {

constexpr double kTimeEps = 1e-9;

struct Pose {
  std::array<glm::quat, kJoints> local;
  glm::vec3 root;
};

glm::quat yaw_rotation(float yaw) { return glm::angleAxis(yaw, glm::vec3(0, 1, 0)); }

// Shortest rotation taking unit vector u onto unit vector v.
glm::quat rotation_between(const glm::vec3& u, const glm::vec3& v) {
  const float d = glm::dot(u, v);
  if (d < -0.999999f) {
    // Opposite: half a turn about any axis perpendicular to u.
    glm::vec3 axis = glm::cross(glm::vec3(1, 0, 0), u);
    if (glm::dot(axis, axis) < 1e-6f) axis = glm::cross(glm::vec3(0, 1, 0), u);
    return glm::angleAxis(static_cast<float>(M_PI), glm::normalize(axis));
  }
  const glm::vec3 c = glm::cross(u, v);
  return glm::normalize(glm::quat(1 + d, c.x, c.y, c.z));
}

// How one clip's motion is carried onto the output skeleton.
struct Retarget {
  bool identity = true;
  std::array<glm::quat, kJoints> q;  // Q[j]: W_out[j] = W_src[j] * Q[j]
  float root_scale = 1;
};

float leg_length(const glm::vec3* rest) {
  return glm::length(rest[core::kLeftKnee]) + glm::length(rest[core::kLeftFoot]) + glm::length(rest[core::kRightKnee]) +
         glm::length(rest[core::kRightFoot]);
}

Retarget make_retarget(const core::MotionDb& db, int clip, int skeleton_clip) {
  Retarget r;
  r.q.fill(glm::quat(1, 0, 0, 0));
  const glm::vec3* src = db.rest_offsets.data() + static_cast<size_t>(clip) * kJoints;
  const glm::vec3* out = db.rest_offsets.data() + static_cast<size_t>(skeleton_clip) * kJoints;
  if (clip == skeleton_clip || std::equal(src, src + kJoints, out)) return r;
  r.identity = false;
  for (int j = 1; j < kJoints; ++j) {
    const float ls = glm::length(src[j]), lo = glm::length(out[j]);
    if (ls > 1e-6f && lo > 1e-6f) r.q[j] = rotation_between(out[j] / lo, src[j] / ls);
  }
  const float ls = leg_length(src), lo = leg_length(out);
  if (ls > 1e-6f && lo > 1e-6f) r.root_scale = lo / ls;
  return r;
}

// One range of the timeline: source sampling, retargeting and root alignment.
class RangeSampler {
 public:
  RangeSampler(const core::MotionDb& db, const ResolvedRange& range, Retarget retarget)
      : db_(db), range_(range), info_(db.clips[static_cast<size_t>(range.clip)]), retarget_(std::move(retarget)) {}

  const ResolvedRange& range() const { return range_; }

  // The range's pose at output time t (clamped to the range), before alignment.
  Pose unaligned(double t) const {
    const double tau = range_.start + std::clamp(t - range_.at, 0.0, range_.duration());
    const double last = info_.frame_count - 1;
    double f = std::clamp(tau * info_.fps, 0.0, last);
    // Frame times at the source rate land on frames: no interpolation, exact copies.
    if (std::abs(f - std::round(f)) < 1e-6) f = std::round(f);
    const int64_t f0 = static_cast<int64_t>(std::floor(f));
    const int64_t f1 = std::min<int64_t>(f0 + 1, static_cast<int64_t>(last));
    const float a = static_cast<float>(f - static_cast<double>(f0));
    const glm::quat* q0 = db_.rotations.data() + static_cast<size_t>(info_.first_frame + f0) * kJoints;
    const glm::quat* q1 = db_.rotations.data() + static_cast<size_t>(info_.first_frame + f1) * kJoints;
    const glm::vec3& r0 = db_.root_positions[static_cast<size_t>(info_.first_frame + f0)];
    const glm::vec3& r1 = db_.root_positions[static_cast<size_t>(info_.first_frame + f1)];
    Pose p;
    if (a == 0.0f) {
      std::copy(q0, q0 + kJoints, p.local.begin());
      p.root = r0;
    } else {
      for (int j = 0; j < kJoints; ++j) p.local[j] = slerp_shortest(q0[j], q1[j], a);
      p.root = r0 + a * (r1 - r0);
    }
    if (!retarget_.identity) {
      std::array<glm::quat, kJoints> src = p.local;
      for (int j = 1; j < kJoints; ++j)
        p.local[j] = glm::normalize(glm::inverse(retarget_.q[core::kParent[j]]) * src[j] * retarget_.q[j]);
      p.root *= retarget_.root_scale;
    }
    return p;
  }

  Pose aligned(double t) const {
    Pose p = unaligned(t);
    apply_alignment(p);
    return p;
  }

  void apply_alignment(Pose& p) const {
    if (yaw_ == 0.0f && offset_ == glm::vec3(0.0f)) return;
    const glm::quat r = yaw_rotation(yaw_);
    p.root = r * p.root + offset_;
    p.local[core::kPelvis] = glm::normalize(r * p.local[core::kPelvis]);
  }

  void set_alignment(float yaw, const glm::vec3& offset) {
    yaw_ = yaw;
    offset_ = glm::vec3(offset.x, 0.0f, offset.z);
  }
  float yaw() const { return yaw_; }

  // Horizontal root velocity (m/s, output axes, aligned) over the range's first or last
  // tenth of a second.
  glm::vec3 start_velocity() const { return velocity(range_.at, std::min(0.1, range_.duration())); }
  glm::vec3 end_velocity() const { return velocity(range_.out_end(), -std::min(0.1, range_.duration())); }

 private:
  glm::vec3 velocity(double t, double dt) const {
    if (std::abs(dt) < 1e-6) return glm::vec3(0.0f);
    glm::vec3 v = (aligned(t + dt).root - aligned(t).root) / static_cast<float>(dt);
    v.y = 0;
    return v;
  }

  const core::MotionDb& db_;
  ResolvedRange range_;
  const core::ClipInfo& info_;
  Retarget retarget_;
  float yaw_ = 0;
  glm::vec3 offset_{0.0f};
};

float wrap_angle(float a) {
  a = std::remainder(a, static_cast<float>(2 * M_PI));
  return a;
}

// Cubic Hermite curve from p0 (velocity v0) to p1 (velocity v1) over `duration` seconds.
glm::vec3 hermite(const glm::vec3& p0, const glm::vec3& v0, const glm::vec3& p1, const glm::vec3& v1, float s,
                  float duration) {
  const float s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * duration * v0 + (-2 * s3 + 3 * s2) * p1 +
         (s3 - s2) * duration * v1;
}

}  // namespace

glm::quat slerp_shortest(const glm::quat& a, glm::quat b, float t) {
  float d = glm::dot(a, b);
  if (d < 0) {
    b = -b;
    d = -d;
  }
  if (d > 0.9995f) return glm::normalize(a + t * (b - a));  // nearly equal: lerp is exact enough and stable
  const float theta = std::acos(d);
  const float s = std::sin(theta);
  return glm::normalize((std::sin((1 - t) * theta) / s) * a + (std::sin(t * theta) / s) * b);
}

double smoothstep(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * (3 - 2 * s);
}

float heading(const glm::quat& q) { return 2.0f * std::atan2(q.y, q.w); }

float rotation_angle(const glm::quat& a, const glm::quat& b) {
  // 2 atan2(|v|, |w|) of the relative rotation, in double: acos of a dot product near 1
  // would resolve no better than 7e-4 radians in float.
  const glm::dquat d = glm::inverse(glm::normalize(glm::dquat(a))) * glm::normalize(glm::dquat(b));
  return static_cast<float>(2.0 * std::atan2(std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z), std::abs(d.w)));
}

core::JointPositions Animation::positions(int frame) const {
  core::JointPositions p;
  core::forward_kinematics(rest_offsets, pose(frame), root_positions[static_cast<size_t>(frame)], p);
  return p;
}

Animation blend(const core::MotionDb& db, std::span<const ResolvedRange> ranges, const BlendOptions& options) {
  assert(!ranges.empty() && options.fps > 0);
  const int skeleton = options.skeleton_clip >= 0 ? options.skeleton_clip : ranges.front().clip;
  assert(skeleton < static_cast<int>(db.clips.size()));

  Animation out;
  out.fps = options.fps;
  out.skeleton_clip = db.clips[static_cast<size_t>(skeleton)].name;
  std::copy_n(db.rest_offsets.begin() + static_cast<ptrdiff_t>(skeleton) * kJoints, kJoints, out.rest_offsets.begin());
  if (options.bind_pose == BindPose::kMean) {
    std::copy_n(db.mean_pose.begin() + static_cast<ptrdiff_t>(skeleton) * kJoints, kJoints, out.bind_pose.begin());
    out.bind_pose[core::kPelvis] = glm::quat(1, 0, 0, 0);
  }

  std::vector<RangeSampler> samplers;
  samplers.reserve(ranges.size());
  for (const ResolvedRange& r : ranges) {
    assert(r.clip >= 0 && r.clip < static_cast<int>(db.clips.size()));
    samplers.emplace_back(db, r, make_retarget(db, r.clip, skeleton));
    out.ranges.push_back({r.label, r.at, r.out_end()});
  }

  // Seams and root alignment, range by range: each is aligned to the one before it as
  // that one already stands.
  std::vector<std::array<glm::vec3, 2>> gap_velocity(samplers.size());  // [seam]: leaving, arriving
  for (size_t i = 1; i < samplers.size(); ++i) {
    const RangeSampler& prev = samplers[i - 1];
    RangeSampler& cur = samplers[i];
    const double t0 = cur.range().at, t1 = prev.range().out_end();
    Seam seam;
    seam.from = static_cast<int>(i - 1);
    seam.to = static_cast<int>(i);
    if (t0 < t1 - kTimeEps) {
      seam.kind = SeamKind::kTransition;
      seam.start = t0;
      seam.end = t1;
      const double tm = 0.5 * (t0 + t1);
      const Pose p = prev.aligned(tm), c = cur.unaligned(tm);
      const float yaw = wrap_angle(heading(p.local[core::kPelvis]) - heading(c.local[core::kPelvis]));
      cur.set_alignment(yaw, p.root - yaw_rotation(yaw) * c.root);
    } else {
      const double gap = std::max(0.0, t0 - t1);
      seam.kind = gap > kTimeEps ? SeamKind::kInterpolation : SeamKind::kCut;
      seam.start = t1;
      seam.end = t1 + gap;
      const Pose p = prev.aligned(t1), c = cur.unaligned(t0);
      const float yaw = wrap_angle(heading(p.local[core::kPelvis]) - heading(c.local[core::kPelvis]));
      const glm::vec3 v0 = prev.end_velocity();
      cur.set_alignment(yaw, glm::vec3(0.0f));
      const glm::vec3 v1 = cur.start_velocity();  // now in output axes
      const glm::vec3 arrive = p.root + static_cast<float>(gap) * 0.5f * (v0 + v1);
      cur.set_alignment(yaw, arrive - yaw_rotation(yaw) * c.root);
      gap_velocity[i - 1] = {v0, v1};
    }
    out.seams.push_back(seam);
  }

  // The output frame nearest the timeline's end is the last. Times are written to the
  // millisecond (the sketch pad's timeline, a timeline file), so an end on a frame comes
  // as a little less or more than it (a range marked at frames 77 and 111 of 30 fps,
  // 2.567-3.7 s, is 33.99 frames long): flooring it lost that frame (a 3.333 s timeline
  // gave 100 frames, 3.30 s). The frame sampled past a range's end holds its last pose.
  const double end = ranges.back().out_end();
  const int frames = static_cast<int>(std::llround(end * options.fps)) + 1;
  out.rotations.resize(static_cast<size_t>(frames) * kJoints);
  out.root_positions.resize(static_cast<size_t>(frames));

  const size_t n = samplers.size();
  size_t i = 0;  // the last range that has started by time t
  for (int k = 0; k < frames; ++k) {
    const double t = k / options.fps;
    while (i + 1 < n && samplers[i + 1].range().at <= t + kTimeEps) ++i;
    const ResolvedRange& r = samplers[i].range();
    Pose pose;
    if (i > 0 && out.seams[i - 1].kind == SeamKind::kTransition && t < out.seams[i - 1].end - kTimeEps) {
      const Seam& s = out.seams[i - 1];
      const float w = static_cast<float>(smoothstep((t - s.start) / (s.end - s.start)));
      const Pose a = samplers[i - 1].aligned(t), b = samplers[i].aligned(t);
      for (int j = 0; j < kJoints; ++j) pose.local[j] = slerp_shortest(a.local[j], b.local[j], w);
      pose.root = a.root + w * (b.root - a.root);
    } else if (t <= r.out_end() + kTimeEps || i + 1 == n) {
      pose = samplers[i].aligned(t);  // clamped to the range: holds the first / last pose outside it
    } else {
      // In the gap between range i and i + 1.
      const Seam& s = out.seams[i];
      const float u = static_cast<float>((t - s.start) / (s.end - s.start));
      const float w = static_cast<float>(smoothstep(u));
      const Pose a = samplers[i].aligned(s.start), b = samplers[i + 1].aligned(s.end);
      for (int j = 0; j < kJoints; ++j) pose.local[j] = slerp_shortest(a.local[j], b.local[j], w);
      const glm::vec3 path =
          hermite(a.root, gap_velocity[i][0], b.root, gap_velocity[i][1], u, static_cast<float>(s.end - s.start));
      pose.root = glm::vec3(path.x, a.root.y + w * (b.root.y - a.root.y), path.z);
    }
    std::copy(pose.local.begin(), pose.local.end(), out.rotations.begin() + static_cast<ptrdiff_t>(k) * kJoints);
    out.root_positions[static_cast<size_t>(k)] = pose.root;
  }
  return out;
}

Animation blend_timeline(const core::MotionDb& db, const Timeline& timeline, std::vector<ResolvedRange>* resolved) {
  const std::vector<ResolvedRange> ranges =
      resolve_timeline(timeline, db, timeline.fps.value_or(30.0), timeline.transition.value_or(0.0));
  BlendOptions opt;
  opt.fps = timeline.fps.value_or(30.0);
  if (timeline.skeleton) opt.skeleton_clip = core::find_clip(db, *timeline.skeleton, "skeleton");
  opt.bind_pose = timeline.bind_pose == "mean" ? BindPose::kMean : BindPose::kRest;
  if (resolved) *resolved = ranges;
  return blend(db, ranges, opt);
}

}  // namespace s2m::viewer
