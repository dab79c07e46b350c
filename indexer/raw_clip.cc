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

// Rotation about one principal axis by `angle` radians.
glm::mat3 axis_rotation(int axis, float angle) {
  const float c = std::cos(angle), s = std::sin(angle);
  switch (axis) {
    case 0: return glm::mat3(1, 0, 0, 0, c, s, 0, -s, c);   // columns
    case 1: return glm::mat3(c, 0, -s, 0, 1, 0, s, 0, c);
    default: return glm::mat3(c, s, 0, -s, c, 0, 0, 0, 1);
  }
}

}  // namespace

void raw_forward_kinematics(const RawClip& clip, int frame, std::vector<glm::vec3>& positions,
                            std::vector<glm::mat3>& carriers) {
  const RawSkeleton& sk = clip.skeleton;
  const size_t n = sk.joints.size();
  positions.resize(n);
  carriers.resize(n);
  // World rotations of the joints themselves (carriers hold what moves each point).
  thread_local std::vector<glm::mat3> world;
  world.resize(n);
  const float* values = clip.values.data() + static_cast<size_t>(frame) * sk.channel_count;
  const float to_rad = sk.degrees ? static_cast<float>(M_PI / 180.0) : 1.0f;
  const float scale = static_cast<float>(sk.metres_per_unit);
  for (size_t i = 0; i < n; ++i) {
    const RawJoint& j = sk.joints[i];
    const float* v = values + j.first_channel;
    glm::mat3 m(1.0f);
    for (const RawRotation& r : j.rotations) m = m * axis_rotation(r.axis, v[r.slot] * to_rad);
    const glm::mat3 local = j.pre * m * j.post;
    glm::vec3 offset = j.offset;
    if (j.length_slot >= 0) {
      const float len = glm::length(offset);
      if (len > 0) offset *= (len + v[j.length_slot]) / len;
    }
    for (int a = 0; a < 3; ++a)
      if (j.translation_slot[a] >= 0) offset[a] += v[j.translation_slot[a]];
    if (j.parent < 0) {
      world[i] = local;
      carriers[i] = local;  // the root's point is not moved by it, but its frame is
      positions[i] = offset * scale;
    } else {
      world[i] = world[j.parent] * local;
      carriers[i] = j.carried_by_own_rotation ? world[i] : world[j.parent];
      positions[i] = positions[j.parent] + carriers[i] * (offset * scale);
    }
  }
}

}  // namespace s2m::indexer
