#pragma once
// Readers of motion-capture files into raw clips. Each throws core::InputError naming
// the file, the line and what was expected when the input is malformed.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "indexer/raw_clip.h"

namespace s2m::indexer {

// ASF (Acclaim skeleton). `file` names the source in error messages.
RawSkeleton parse_asf(std::string_view text, const std::string& file);
RawSkeleton read_asf(const std::filesystem::path& path);

// AMC (Acclaim motion) against a skeleton. AMC files carry no frame rate: `fps` gives it
// (CMU captured at 120).
RawClip parse_amc(std::string_view text, const std::string& file, const RawSkeleton& skeleton,
                  const std::string& skeleton_source, double fps);
RawClip read_amc(const std::filesystem::path& path, const RawSkeleton& skeleton, const std::string& skeleton_source,
                 double fps);

// BVH (Biovision hierarchy): skeleton and motion in one file. Units stay the file's;
// metres_per_unit is left at 1 and set by the builder.
RawClip parse_bvh(std::string_view text, const std::string& file);
RawClip read_bvh(const std::filesystem::path& path);

// FBX, glTF (.gltf, .glb) and Collada (.dae) through assimp: each animation (take)
// becomes a clip named after the file ("<stem>_<take>" when there are several), on the
// skeleton the animations move, in metres with y up (the file's unit and axes applied).
// Throws InputError when the file has no animation (saying when it has meshes) or its
// animations move no node.
std::vector<RawClip> read_assimp(const std::filesystem::path& path);
bool is_assimp_extension(const std::string& ext);  // ".fbx", ".gltf", ".glb", ".dae", any case

}  // namespace s2m::indexer
