#pragma once
// Turns a raw clip into a clip of the standard skeleton: rest offsets, per-frame
// local rotations and root positions, in metres with y up.

#include <array>
#include <glm/gtc/quaternion.hpp>
#include <string>
#include <vector>

#include "core/database.h"
#include "indexer/name_map.h"
#include "indexer/raw_clip.h"

namespace s2m::indexer {

enum class BvhUnits { kAuto, kMetres, kDecimetres, kCentimetres, kMillimetres, kInches, kCmu };

struct BuildOptions {
  const NameMap* user_map = nullptr;  // overrides the builtin maps when set
  BvhUnits bvh_units = BvhUnits::kAuto;
};

struct StandardClip {
  core::ClipInfo info;  // name, source, fps, frame_count (ranges are set when added to a database)
  std::string map_name;
  std::string map_how;                    // ChosenMap::how: which map was chosen or built, and from what
  core::JointPositions rest_offsets{};    // metres, bone vectors in the rest pose
  std::vector<glm::quat> rotations;       // [frame * kJoints + joint], as in core::MotionDb
  std::vector<glm::vec3> root_positions;  // [frame], metres
  std::array<glm::quat, core::kJoints> mean_pose{};
  // What a user should know about how the file was read: a unit assumed, points added, a
  // rest pose taken from the first frame, bones repaired ("index" prints them).
  std::vector<std::string> notes;
  // Per standard joint, the source point it was read from and why (`index --explain`).
  std::array<std::string, core::kJoints> explain;

  // World joint positions of one frame (metres): forward kinematics of the standard
  // skeleton, i.e. exactly what the motion database replays.
  core::JointPositions pose(int frame) const;
};

// Metres per BVH unit: CMU's unit for CMU conversions, else guessed from the rest
// pose's height (under 3 -> metres, under 300 -> centimetres, else millimetres)
// unless `units` says otherwise.
double bvh_metres_per_unit(const RawClip& raw, const NameMap& map, BvhUnits units, double rest_height);

// Throws InputError naming raw.source when no name map fits, a weighted standard bone
// has zero length that cannot be repaired, or the motion has non-finite values.
// `bvh_units` (--units) gives the unit of every format's numbers, overriding what a file
// states and the guess.
StandardClip build_standard_clip(const RawClip& raw, const BuildOptions& options);

}  // namespace s2m::indexer
