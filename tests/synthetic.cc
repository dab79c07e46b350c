#include "tests/synthetic.h"

#include <glm/gtc/quaternion.hpp>
#include <random>
#include <stdexcept>

#include "core/pose.h"

namespace s2m::testing {

core::Database make_synthetic_database(uint32_t seed, int clips, int snapshots_per_clip) {
  using namespace core;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  std::array<glm::vec3, kJoints> rest{};
  rest[kLeftHip] = {0.09f, -0.05f, 0}, rest[kRightHip] = {-0.09f, -0.05f, 0};
  rest[kLowerSpine] = {0, 0.12f, 0}, rest[kUpperSpine] = {0, 0.12f, 0}, rest[kCollar] = {0, 0.2f, 0};
  rest[kLeftKnee] = {0, -0.42f, 0}, rest[kRightKnee] = {0, -0.42f, 0};
  rest[kLeftFoot] = {0, -0.4f, 0}, rest[kRightFoot] = {0, -0.4f, 0};
  rest[kLowerNeck] = {0, 0.06f, 0}, rest[kUpperNeck] = {0, 0.06f, 0}, rest[kHead] = {0, 0.1f, 0};
  rest[kLeftShoulder] = {0.17f, 0, 0}, rest[kRightShoulder] = {-0.17f, 0, 0};
  rest[kLeftElbow] = {0.28f, 0, 0}, rest[kRightElbow] = {-0.28f, 0, 0};
  rest[kLeftHandDummy] = {0.18f, 0, 0}, rest[kRightHandDummy] = {-0.18f, 0, 0};
  rest[kLeftHand] = {0.08f, 0, 0}, rest[kRightHand] = {-0.08f, 0, 0};
  // Largest turn per joint, radians: limbs move a lot, the spine and neck a little.
  std::array<float, kJoints> limit;
  limit.fill(0.3f);
  for (int j : {kLeftHip, kRightHip, kLeftKnee, kRightKnee, kLeftShoulder, kRightShoulder, kLeftElbow, kRightElbow,
                kLeftHandDummy, kRightHandDummy})
    limit[j] = 1.4f;
  limit[kPelvis] = 3.2f;

  Database db;
  db.generator = "synthetic seed " + std::to_string(seed);
  db.params.method = ResampleMethod::kTime;
  for (int c = 0; c < clips; ++c) {
    ClipInfo ci;
    ci.name = "synthetic_" + std::to_string(c);
    ci.source = "synthetic";
    ci.fps = 30;
    ci.frame_count = snapshots_per_clip;
    ci.first_frame = db.motion.total_frames();
    ci.first_snapshot = static_cast<int32_t>(db.snapshots.size());
    ci.snapshot_count = snapshots_per_clip;
    db.motion.clips.push_back(ci);
    db.motion.rest_offsets.insert(db.motion.rest_offsets.end(), rest.begin(), rest.end());
    // Each joint swings between two random rotations over the clip.
    std::array<glm::quat, kJoints> from, to;
    for (int j = 0; j < kJoints; ++j) {
      for (glm::quat* q : {&from[j], &to[j]}) {
        const glm::vec3 axis = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(0, 0, 1e-3f));
        *q = glm::angleAxis(limit[j] * u(rng), axis);
      }
    }
    for (int f = 0; f < snapshots_per_clip; ++f) {
      const float t = snapshots_per_clip > 1 ? static_cast<float>(f) / (snapshots_per_clip - 1) : 0.0f;
      std::array<glm::quat, kJoints> local;
      for (int j = 0; j < kJoints; ++j) local[j] = glm::normalize(glm::slerp(from[j], to[j], t));
      const glm::vec3 root(0.1f * f, 0.95f, 0.0f);
      std::array<glm::vec3, kJoints> pos;
      forward_kinematics(rest, local, root, pos);
      db.motion.rotations.insert(db.motion.rotations.end(), local.begin(), local.end());
      db.motion.root_positions.push_back(root);
      if (!db.snapshots.add(c, f, snapshot_time(f, ci.fps), pos)) throw std::logic_error("synthetic pose out of reach");
    }
    std::vector<glm::quat> samples;
    for (int j = 0; j < kJoints; ++j) {
      samples.clear();
      for (int f = 0; f < snapshots_per_clip; ++f)
        samples.push_back(db.motion.rotations[(ci.first_frame + f) * kJoints + j]);
      db.motion.mean_pose.push_back(average_rotation(samples));
    }
  }
  return db;
}

}  // namespace s2m::testing
