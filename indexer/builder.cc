#include "indexer/builder.h"

#include <cmath>
#include <glm/gtc/quaternion.hpp>

#include "core/error.h"
#include "core/pose.h"

namespace s2m::indexer {

namespace {

using core::kJoints;

// World position and carrying rotation of a standard joint from one frame of raw FK.
struct PointPose {
  glm::vec3 position;
  glm::mat3 carrier;
};

PointPose point_pose(const ResolvedPoint& p, const std::vector<glm::vec3>& pos, const std::vector<glm::mat3>& carriers) {
  if (p.toward < 0) return {pos[p.from], carriers[p.from]};
  // A joint part way along a segment moves with the rotation that carries the segment's end.
  return {pos[p.from] + p.at * (pos[p.toward] - pos[p.from]), carriers[p.toward]};
}

}  // namespace

double bvh_metres_per_unit(const RawClip& raw, const NameMap& map, BvhUnits units, double rest_height) {
  (void)raw;
  switch (units) {
    case BvhUnits::kMetres: return 1.0;
    case BvhUnits::kCentimetres: return 0.01;
    case BvhUnits::kMillimetres: return 0.001;
    case BvhUnits::kInches: return 0.0254;
    case BvhUnits::kCmu: return 0.0254 / 0.45;
    case BvhUnits::kAuto: break;
  }
  if (map.cmu_units) return 0.0254 / 0.45;
  if (rest_height < 3.0) return 1.0;
  if (rest_height < 300.0) return 0.01;
  return 0.001;
}

std::array<glm::vec3, kJoints> StandardClip::pose(int frame) const {
  std::array<glm::vec3, kJoints> p;
  core::forward_kinematics(
      rest_offsets, std::span<const glm::quat, kJoints>(rotations.data() + static_cast<size_t>(frame) * kJoints, kJoints),
      root_positions[static_cast<size_t>(frame)], p);
  return p;
}

StandardClip build_standard_clip(const RawClip& raw, const BuildOptions& options) {
  const ChosenMap chosen = choose_name_map(raw.skeleton, options.user_map, raw.source);
  const NameMap* map = &chosen.map;
  const ResolvedMap& resolved = chosen.resolved;
  if (raw.frame_count <= 0) throw core::InputError(raw.source, "the clip has no frames");
  if (static_cast<int64_t>(raw.values.size()) != static_cast<int64_t>(raw.frame_count) * raw.skeleton.channel_count)
    throw core::InputError(raw.source, "frame values do not match the skeleton's channel count");

  // The rest pose: every channel zero (BVH position channels: the first frame's, rest_values).
  RawClip rest;
  rest.skeleton = raw.skeleton;
  rest.frame_count = 1;
  rest.values = rest_values(raw);
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  raw_forward_kinematics(rest, 0, pos, car);

  std::array<PointPose, kJoints> rest_pose;
  for (int j = 0; j < kJoints; ++j) rest_pose[j] = point_pose(resolved[j], pos, car);

  // ASF files state their unit; BVH files do not, so they get a scale here.
  double scale = 1.0;
  const bool is_bvh = !raw.skeleton.joints.empty() && !raw.skeleton.joints[0].carried_by_own_rotation &&
                      !raw.skeleton.units_known;
  if (is_bvh) {
    float lo = rest_pose[0].position.y, hi = lo;
    for (const PointPose& p : rest_pose) {
      lo = std::min(lo, p.position.y);
      hi = std::max(hi, p.position.y);
    }
    scale = bvh_metres_per_unit(raw, *map, options.bvh_units, (hi - lo) / raw.skeleton.metres_per_unit);
  }
  const float s = static_cast<float>(scale);

  StandardClip out;
  out.info.name = raw.name;
  out.info.source = raw.source;
  out.info.fps = raw.fps;
  out.info.frame_count = raw.frame_count;
  out.map_name = map->name;
  out.map_how = chosen.how;
  std::array<glm::mat3, kJoints> rest_inverse;
  for (int j = 0; j < kJoints; ++j) {
    rest_inverse[j] = glm::transpose(rest_pose[j].carrier);
    const int p = core::kParent[j];
    out.rest_offsets[j] = p < 0 ? glm::vec3(0.0f) : s * (rest_pose[j].position - rest_pose[p].position);
    if (p >= 0 && core::kMatchWeight[j] > 0 && glm::length(out.rest_offsets[j]) < 1e-5f)
      throw core::InputError(raw.source, "standard bone " + std::string(core::kJointName[j]) +
                                             " has zero length in the rest pose (name map " + map->name + ": " +
                                             map->joints[j].from + " coincides with " + map->joints[p].from + ")");
  }

  const size_t frames = static_cast<size_t>(raw.frame_count);
  out.rotations.resize(frames * kJoints);
  out.root_positions.resize(frames);
  std::array<glm::quat, kJoints> world;
  std::vector<int> wanted;  // the source joints the standard ones are read from
  for (const ResolvedPoint& p : resolved)
    for (int j : {p.from, p.toward})
      if (j >= 0) wanted.push_back(j);
  const RawPoser poser(raw.skeleton, wanted);
  for (size_t f = 0; f < frames; ++f) {
    poser.pose(raw.values.data() + f * static_cast<size_t>(raw.skeleton.channel_count), pos, car);
    for (int j = 0; j < kJoints; ++j) {
      const PointPose pp = point_pose(resolved[j], pos, car);
      // The bone's rotation away from its rest direction, in world axes.
      world[j] = glm::normalize(glm::quat_cast(pp.carrier * rest_inverse[j]));
      const int p = core::kParent[j];
      glm::quat local = p < 0 ? world[j] : glm::inverse(world[p]) * world[j];
      local = glm::normalize(local);
      if (local.w < 0) local = -local;
      out.rotations[f * kJoints + j] = local;
      if (p < 0) out.root_positions[f] = s * pp.position;
    }
    const glm::vec3& root = out.root_positions[f];
    if (!std::isfinite(root.x) || !std::isfinite(root.y) || !std::isfinite(root.z))
      throw core::InputError(raw.source, "frame " + std::to_string(f + 1) + " gives a root position that is not finite");
  }

  std::vector<glm::quat> samples(frames);
  for (int j = 0; j < kJoints; ++j) {
    for (size_t f = 0; f < frames; ++f) samples[f] = out.rotations[f * kJoints + j];
    out.mean_pose[j] = core::average_rotation(samples);
  }
  return out;
}

}  // namespace s2m::indexer
