#pragma once
// An animation of the standard skeleton as BVH, for Blender and every other tool.
//
// In core a joint's rotation turns its own bone (ASF style); in BVH a joint's rotation
// turns its children's offsets. So each BVH joint sits at a standard joint's point and
// carries the rotation of the bone that leaves that point:
//   - a standard joint with one child (knee, elbow, spine, ...) is a BVH JOINT named
//     like the standard joint ("left_knee") whose frame is the world rotation of its
//     child's bone ("left_foot": the shin);
//   - a standard joint with several children (pelvis, collar) gets one extra JOINT per
//     child at the same point, zero OFFSET, named "<joint>_to_<child>"
//     ("pelvis_to_left_hip"), each carrying that child's bone; the pelvis itself is the
//     ROOT and carries the root's rotation, the collar's own channels stay zero;
//   - the ends (head, feet, hands) are JOINTs with zero channels and a short End Site
//     (along the bone, forward for the feet) so that every standard joint is a named
//     bone in Blender.
// That makes 21 + 6 = 27 joints. Positions are metres, y up; rotations "Zrotation
// Xrotation Yrotation" (M = Rz Rx Ry) in degrees, chosen frame to frame for continuity.
// The OFFSETs are the bind pose: the animation's rest pose, or its bind_pose (a mean
// pose) when that is not the identity, with the motion expressed relative to it.
// Reading the file back with the indexer's BVH reader and the builtin name map
// "sketch2mocap" gives the same joint positions.

#include <filesystem>
#include <string>
#include <vector>

#include "viewer/blend.h"

namespace s2m::viewer {

struct BvhJoint {
  std::string name;
  int parent = -1;        // index into the joint list, -1 for the ROOT
  int point = -1;         // standard joint at this joint's origin
  int carries = -1;       // standard bone whose rotation this joint's frame follows; -1: its parent's
  bool end_site = false;  // has an End Site (the ends of the skeleton)
};

// The hierarchy above, in file order (parents first).
std::vector<BvhJoint> bvh_hierarchy();

// The whole file.
std::string format_bvh(const Animation& animation);

// Writes to "<path>.tmp-<pid>" and renames into place. Throws InputError when the file
// cannot be written.
void write_bvh(const Animation& animation, const std::filesystem::path& path);

}  // namespace s2m::viewer
