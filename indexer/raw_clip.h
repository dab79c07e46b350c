#pragma once
// The lenient "raw" clip that every reader produces: the source skeleton as it was
// written (names, hierarchy, offsets, channels) and its per-frame channel values.
// Nothing here is converted yet; `raw_forward_kinematics` and the builder do that.
//
// One joint model covers ASF/AMC and BVH:
//   local rotation  L_i = pre_i * M_i * post_i, with M_i composed from the joint's
//                   rotation channels (see `rotations`)
//   world rotation  R_i = R_parent * L_i
//   position        p_i = p_parent + C_i * (offset_i + T_i), or C_i * T_i when the
//                   translation replaces the offset (BVH position channels)
// where T_i is the joint's translation channels and C_i, the rotation that carries
// the joint's point, is R_i itself for an ASF bone (its point is the bone's end,
// moved by its own rotation) and R_parent for a BVH joint (its point is the joint's
// origin, moved by the parent's rotation). For the root, p = offset + T and
// C = the root's own rotation (it does not move the root's point).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

namespace s2m::indexer {

struct RawRotation {
  int axis;  // 0 = x, 1 = y, 2 = z
  int slot;  // index of the value among the joint's channels
};

struct RawJoint {
  std::string name;                      // bone (ASF) or joint (BVH) name; BVH end sites are "<parent>_End"
  int parent = -1;                       // index into RawSkeleton::joints, always smaller than this joint's
  glm::vec3 offset{0.0f};                // source units: ASF direction * length, BVH OFFSET
  glm::mat3 pre{1.0f};                   // ASF: the bone's `axis` rotation C; BVH: identity
  glm::mat3 post{1.0f};                  // ASF: C^-1; BVH: identity
  bool carried_by_own_rotation = false;  // true for ASF bones, false for BVH joints
  int first_channel = 0;                 // index of this joint's first value in a frame
  int channel_count = 0;                 // values this joint takes per frame
  // Rotation channels in matrix-product order, left to right: M = Ra(v_a) * Rb(v_b) * ...
  // (BVH "Zrotation Yrotation Xrotation" and ASF "dof rx ry rz" both give Rz * Ry * Rx.)
  std::vector<RawRotation> rotations;
  std::array<int, 3> translation_slot{-1, -1, -1};  // slot of tx, ty, tz among the channels, or -1
  int length_slot = -1;                             // ASF `l`: added to the bone length along `offset`
  // BVH: the position channels are the translation from the parent in place of the
  // OFFSET (as Blender reads them; an axis without a channel is 0), not added to it.
  bool translation_replaces_offset = false;
};

struct RawSkeleton {
  std::vector<RawJoint> joints;  // joints[0] is the root
  int channel_count = 0;         // values per frame, all joints together
  double metres_per_unit = 1.0;  // ASF: 0.0254 / :units length (CMU: 0.0254 / 0.45)
  bool degrees = true;           // angles of `axis`, channels and limits
  bool units_known = false;      // metres_per_unit is the file's own (FBX, glTF): the builder guesses no BVH unit

  // Index of the joint with this name, or -1.
  int find(const std::string& name) const;
};

struct RawClip {
  std::string name;             // file stem, e.g. "131_01"
  std::string source;           // motion file path (AMC or BVH)
  std::string skeleton_source;  // ASF path for AMC clips, the BVH itself otherwise
  double fps = 120.0;
  RawSkeleton skeleton;
  int frame_count = 0;
  // [frame * skeleton.channel_count + channel], in the file's units (angles already
  // in degrees or radians as skeleton.degrees says).
  std::vector<float> values;
  std::vector<std::string> notes;  // what the reader let pass and a user should know (StandardClip::notes)
};

// The channel values of the rest pose: every channel 0, but position channels that
// replace an OFFSET take the first frame's values (the bone lengths the motion has;
// exports with 6 channels on every joint often write OFFSETs that are not), or the
// OFFSET when there is no frame.
std::vector<float> rest_values(const RawClip& clip);

// World positions (metres) of every joint in the rest pose of a skeleton without frames:
// every channel zero, position channels that replace an OFFSET taking it.
std::vector<glm::vec3> rest_positions(const RawSkeleton& skeleton);

// World positions (metres, y up) and the carrying rotations C_i of every raw joint for
// one frame; `positions` and `carriers` are resized to the joint count.
void raw_forward_kinematics(const RawClip& clip, int frame, std::vector<glm::vec3>& positions,
                            std::vector<glm::mat3>& carriers);

// raw_forward_kinematics for many frames of one skeleton: what does not change from
// frame to frame (which joints have a frame change, their scaled offsets) is worked out
// once, and only the joints asked for and their ancestors are posed (a CMU skeleton's
// toes, hands, fingers and thumbs are 10 of its 31 bones, and no standard joint uses
// them). The other joints' entries are left as they were.
class RawPoser {
 public:
  // `wanted`: indices of the joints whose positions and carriers are needed; empty: all.
  explicit RawPoser(const RawSkeleton& skeleton, const std::vector<int>& wanted = {});
  // The frame whose channel values start at `values` (skeleton.channel_count of them).
  void pose(const float* values, std::vector<glm::vec3>& positions, std::vector<glm::mat3>& carriers) const;

 private:
  struct Joint {
    int index;          // into the skeleton's joints, parents before children
    int parent;         // -1 for the root
    bool pre, post;     // pre / post is not the identity
    bool frame_change;  // rotations, pre or post: the local rotation is not the identity
  };
  const RawSkeleton* skeleton_;
  std::vector<Joint> joints_;
  float to_rad_, scale_;
};

}  // namespace s2m::indexer
