#pragma once
// Which point of a source skeleton each standard joint is.
//
// For an ASF skeleton a point is a bone's end ("lfemur" = the knee); for a BVH
// skeleton it is a joint's origin ("LeftKnee" = the knee) or an end site
// ("Head_End"). A joint with no counterpart can sit part way along a source
// segment: {"between": ["Neck", "Head"], "at": 0.33}.
//
// Names are compared case-insensitively and after dropping a namespace prefix
// ("mixamorig:Hips" matches "Hips").

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/skeleton.h"
#include "indexer/raw_clip.h"

namespace s2m::indexer {

struct MapPoint {
  std::string from;    // source point name
  std::string toward;  // empty, or a descendant point: the joint lies on from -> toward
  float at = 0.0f;     // fraction of the way from `from` to `toward`
};

struct NameMap {
  std::string name;
  bool cmu_units = false;  // a CMU conversion: BVH lengths are in CMU's 0.45-inch unit
  // Names the skeleton must also have for the map to be taken (a release's own joints,
  // such as cgspeed's LHipJoint and LowerBack), so that a rig that merely shares some
  // names with a release gets a map built from its own names instead.
  std::vector<std::string> signature;
  std::array<MapPoint, core::kJoints> joints;
};

// The maps that ship with the program: "cmu-asf", "cmu-bvh-cgspeed", "cmu-bvh-3dsmax", "mixamo",
// "sketch2mocap" (the BVH that `blend` writes).
const std::vector<NameMap>& builtin_name_maps();

// Reads a user map, JSON: {"name": "...", "joints": {"pelvis": "Hips", "lower_neck":
// {"between": ["Neck", "Head"], "at": 0.33}, ...}} with all 21 standard joints.
NameMap read_name_map(const std::filesystem::path& path);
// The same from the text; `file` names it in messages, `default_name` is the map's name
// when the JSON gives none (read_name_map: the file's stem).
NameMap parse_name_map(std::string_view text, const std::string& file, const std::string& default_name);

// Source joint indices a map resolves to on one skeleton.
struct ResolvedPoint {
  int from = -1;
  int toward = -1;  // -1 when the joint is a source point itself
  float at = 0.0f;
};
using ResolvedMap = std::array<ResolvedPoint, core::kJoints>;

// Resolves `map` on `skeleton`, or returns nullopt and lists the missing names.
std::optional<ResolvedMap> resolve(const NameMap& map, const RawSkeleton& skeleton, std::vector<std::string>* missing);

// A point the file lacks that a map needs (a head without an end site or leaf bone, a
// hand without fingers): an end point added below `parent`, continuing the bone from
// `along` (an ancestor of `parent`) to `parent` by `length` in the rest pose, in the
// skeleton's units. It moves with `parent`'s own rotation, as an end site does.
struct AddedPoint {
  std::string name;  // "Head (top added)"
  int parent = -1;
  int along = -1;
  float length = 0.0f;
};

// The map a skeleton is converted with, and how it was found.
struct ChosenMap {
  NameMap map;           // a copy of the user's or builtin map, or the one built for this skeleton
  ResolvedMap resolved;  // may refer to added points: skeleton.joints.size() + k is added[k]
  std::string how;       // "map FILE (--map)", "builtin map mixamo", "built from ... " (what decided each part)
  bool built = false;    // made by map_by_names or build_name_map
  std::vector<AddedPoint> added;
  // Per standard joint, why it is where it is (`index --explain`): "name", "geometry", ...
  std::array<std::string, core::kJoints> why;
};

// Builds a map from what the joints' names say, for skeletons whose points are joint
// origins (BVH, FBX, glTF): the hands, forearms and upper arms, the feet, shins and thighs
// of each side, and the head, named in any of the common conventions (Mixamo, Unity,
// Unreal, Biovision, MotionBuilder, Poser and Second Life, CMU's ASF names, ...). The
// pelvis is where the legs meet, the chest where the arms meet, the collar the neck's base;
// the rest pose is used only for what names leave open (coincident points, the head's
// top, the hand's end), never for "up", so a rest pose that is not a standing figure
// does not matter. Returns nullopt and sets `why_not` when the names do not tell.
std::optional<ChosenMap> map_by_names(const RawSkeleton& skeleton, std::string* why_not);

// `user` when given (it must fit: --map wins), else the first builtin map that resolves on
// `skeleton`, else one built from its names (map_by_names), else from its hierarchy's
// geometry (build_name_map). Throws
// InputError naming `file`, the closest map's missing names and why no map could be built.
ChosenMap choose_name_map(const RawSkeleton& skeleton, const NameMap* user, const std::string& file);

// Builds a map for a humanoid skeleton without a builtin map. The hierarchy of the rest
// pose (every channel zero, y up) finds the hips (a joint with two chains going down and
// one going up), the chest (the first joint up the spine with chains going left and
// right) and the neck (the chest's chain going up). On each leg and arm chain the joints
// are placed by name when the names tell (upleg/upperleg/thigh, leg/lowerleg/calf/knee,
// foot/ankle; arm/upperarm/shoulder, forearm/lowerarm/elbow, hand/wrist), else by bone
// lengths (the two longest consecutive bones are the thigh and shin, the upper arm and
// forearm). Sides come from side markers in the names (Left/Right, _L/_R, l_/r_, .L/.R,
// a leading l/r glued to a part: "lfemur"), else from the rest pose (+x is the left).
// Returns nullopt and sets `why_not` when the skeleton is not recognisably a humanoid.
std::optional<ChosenMap> build_name_map(const RawSkeleton& skeleton, std::string* why_not);

// The side a joint's name marks: -1 none, 0 left, 1 right; `part` gets the name without
// the side marker, the namespace and separators, lower case ("mixamorig:LeftUpLeg" ->
// 0, "upleg"; "Shoulder_L" -> 0, "shoulder"; "thigh.R" -> 1, "thigh").
int name_side(const std::string& name, std::string* part);

}  // namespace s2m::indexer
