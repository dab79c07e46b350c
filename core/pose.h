#pragma once
// Poses of the standard skeleton: forward kinematics and quaternion averaging.

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <span>

#include "core/skeleton.h"

namespace s2m::core {

// World joint positions of one frame of the standard skeleton.
//   rest_offsets[j]: bone vector of joint j in the rest pose (from its parent), metres, y up.
//   local[j]: rotation of joint j's bone relative to its parent's bone (rest = identity);
//             local[kPelvis] is the root's world rotation.
//   root: world position of the pelvis, metres.
//   world (optional, kJoints entries): receives each bone's world rotation.
// World rotation W[j] = W[parent] * local[j]; position p[j] = p[parent] + W[j] * rest_offsets[j].
void forward_kinematics(std::span<const glm::vec3, kJoints> rest_offsets, std::span<const glm::quat, kJoints> local,
                        const glm::vec3& root, std::span<glm::vec3, kJoints> positions,
                        glm::quat* world = nullptr);

// Average rotation of a set of unit quaternions: the eigenvector of the largest
// eigenvalue of sum(q q^T) (Markley et al. 2007), which is blind to the q / -q sign.
// Returns identity for an empty set.
glm::quat average_rotation(std::span<const glm::quat> rotations);

}  // namespace s2m::core
