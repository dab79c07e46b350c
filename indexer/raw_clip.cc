#include "indexer/raw_clip.h"

#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

namespace s2m::indexer {

int RawSkeleton::find(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

namespace {

// m * R_axis(angle), touching only the two columns the rotation mixes.
inline void rotate_columns(glm::mat3& m, int axis, float angle) {
  const float c = std::cos(angle), s = std::sin(angle);
  const int a = (axis + 1) % 3, b = (axis + 2) % 3;  // x: (y, z), y: (z, x), z: (x, y)
  const glm::vec3 ca = m[a], cb = m[b];
  m[a] = c * ca + s * cb;
  m[b] = c * cb - s * ca;
}

bool is_identity(const glm::mat3& m) { return m == glm::mat3(1.0f); }

}  // namespace

std::vector<float> rest_values(const RawClip& clip) {
  const RawSkeleton& sk = clip.skeleton;
  std::vector<float> v(static_cast<size_t>(sk.channel_count), 0.0f);
  const bool has_frame = clip.frame_count > 0 && clip.values.size() >= v.size();
  for (const RawJoint& j : sk.joints) {
    if (!j.translation_replaces_offset) continue;
    for (int a = 0; a < 3; ++a) {
      if (j.translation_slot[a] < 0) continue;
      const size_t c = static_cast<size_t>(j.first_channel + j.translation_slot[a]);
      v[c] = has_frame ? clip.values[c] : j.offset[a];
    }
  }
  return v;
}

std::vector<glm::vec3> rest_positions(const RawSkeleton& skeleton) {
  std::vector<float> values(static_cast<size_t>(skeleton.channel_count), 0.0f);
  for (const RawJoint& j : skeleton.joints)
    if (j.translation_replaces_offset)
      for (int a = 0; a < 3; ++a)
        if (j.translation_slot[a] >= 0)
          values[static_cast<size_t>(j.first_channel + j.translation_slot[a])] = j.offset[a];
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  RawPoser(skeleton).pose(values.data(), pos, car);
  return pos;
}

RawPoser::RawPoser(const RawSkeleton& skeleton, const std::vector<int>& wanted)
    : skeleton_(&skeleton),
      to_rad_(skeleton.degrees ? static_cast<float>(M_PI / 180.0) : 1.0f),
      scale_(static_cast<float>(skeleton.metres_per_unit)) {
  const size_t n = skeleton.joints.size();
  std::vector<char> need(n, wanted.empty() ? 1 : 0);
  for (int w : wanted)
    for (int j = w; j >= 0 && !need[static_cast<size_t>(j)]; j = skeleton.joints[static_cast<size_t>(j)].parent)
      need[static_cast<size_t>(j)] = 1;
  for (size_t i = 0; i < n; ++i) {
    if (!need[i]) continue;
    const RawJoint& j = skeleton.joints[i];
    const bool pre = !is_identity(j.pre), post = !is_identity(j.post);
    joints_.push_back({static_cast<int>(i), j.parent, pre, post, !j.rotations.empty() || pre || post});
  }
}

void RawPoser::pose(const float* values, std::vector<glm::vec3>& positions, std::vector<glm::mat3>& carriers) const {
  const RawSkeleton& sk = *skeleton_;
  const size_t n = sk.joints.size();
  positions.resize(n);
  carriers.resize(n);
  // World rotations of the joints themselves (carriers hold what moves each point).
  thread_local std::vector<glm::mat3> world;
  world.resize(n);
  for (const Joint& pj : joints_) {
    const size_t i = static_cast<size_t>(pj.index);
    const RawJoint& j = sk.joints[i];
    const float* v = values + j.first_channel;
    glm::mat3 local(1.0f);
    // BVH joints and ASF bones without dof skip the frame change.
    if (pj.frame_change) {
      for (const RawRotation& r : j.rotations) rotate_columns(local, r.axis, v[r.slot] * to_rad_);
      if (pj.pre) local = j.pre * local;
      if (pj.post) local = local * j.post;
    }
    glm::vec3 offset = j.translation_replaces_offset ? glm::vec3(0.0f) : j.offset;
    if (j.length_slot >= 0) {
      const float len = glm::length(offset);
      if (len > 0) offset *= (len + v[j.length_slot]) / len;
    }
    for (int a = 0; a < 3; ++a)
      if (j.translation_slot[a] >= 0) offset[a] += v[j.translation_slot[a]];
    if (pj.parent < 0) {
      world[i] = local;
      carriers[i] = local;  // the root's point is not moved by it, but its frame is
      positions[i] = offset * scale_;
    } else {
      const size_t p = static_cast<size_t>(pj.parent);
      world[i] = pj.frame_change ? world[p] * local : world[p];
      carriers[i] = j.carried_by_own_rotation ? world[i] : world[p];
      positions[i] = positions[p] + carriers[i] * (offset * scale_);
    }
  }
}

void raw_forward_kinematics(const RawClip& clip, int frame, std::vector<glm::vec3>& positions,
                            std::vector<glm::mat3>& carriers) {
  RawPoser(clip.skeleton)
      .pose(clip.values.data() + static_cast<size_t>(frame) * clip.skeleton.channel_count, positions, carriers);
}

}  // namespace s2m::indexer
