#include "core/pose.h"

#include <array>
#include <cmath>

namespace s2m::core {

void forward_kinematics(std::span<const glm::vec3, kJoints> rest_offsets, std::span<const glm::quat, kJoints> local,
                        const glm::vec3& root, std::span<glm::vec3, kJoints> positions,
                        glm::quat* world) {
  std::array<glm::quat, kJoints> w;
  for (int j = 0; j < kJoints; ++j) {
    const int p = kParent[j];
    if (p < 0) {
      w[j] = local[j];
      positions[j] = root;
    } else {
      w[j] = w[p] * local[j];
      positions[j] = positions[p] + w[j] * rest_offsets[j];
    }
  }
  if (world != nullptr) {
    for (int j = 0; j < kJoints; ++j) world[j] = w[j];
  }
}

glm::quat average_rotation(std::span<const glm::quat> rotations) {
  if (rotations.empty()) return glm::quat(1, 0, 0, 0);
  // M = sum q q^T over (w, x, y, z); symmetric 4x4.
  double m[4][4] = {};
  for (const glm::quat& q : rotations) {
    const double v[4] = {q.w, q.x, q.y, q.z};
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m[r][c] += v[r] * v[c];
  }
  // Power iteration from the sign-aligned sum, which is already close to the answer;
  // M is positive semi-definite, so iteration converges to the dominant eigenvector.
  double v[4] = {0, 0, 0, 0};
  const glm::quat& ref = rotations.front();
  for (const glm::quat& q : rotations) {
    const double s = glm::dot(q, ref) < 0 ? -1.0 : 1.0;
    v[0] += s * q.w;
    v[1] += s * q.x;
    v[2] += s * q.y;
    v[3] += s * q.z;
  }
  for (int it = 0; it < 64; ++it) {
    double n[4] = {};
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) n[r] += m[r][c] * v[c];
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2] + n[3] * n[3]);
    if (len < 1e-300) break;
    for (int r = 0; r < 4; ++r) v[r] = n[r] / len;
  }
  glm::quat out(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]),
                static_cast<float>(v[3]));
  if (out.w < 0) out = -out;
  return glm::normalize(out);
}

}  // namespace s2m::core
