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
  std::string from;     // source point name
  std::string toward;   // empty, or a descendant point: the joint lies on from -> toward
  float at = 0.0f;      // fraction of the way from `from` to `toward`
};

struct NameMap {
  std::string name;
  bool cmu_units = false;  // a CMU conversion: BVH lengths are in CMU's 0.45-inch unit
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

// The first builtin map that resolves on `skeleton`, or `user` when given. Throws
// InputError naming `file` and the closest map's missing names when none fits.
std::pair<const NameMap*, ResolvedMap> choose_name_map(const RawSkeleton& skeleton, const NameMap* user,
                                                       const std::string& file);

}  // namespace s2m::indexer
