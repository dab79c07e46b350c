#pragma once
// The SPIR-V of shaders/*.comp, compiled by the build and embedded in the binary
// (engine/match/vulkan/vulkan.cmake, embed_spirv.cmake): shaders/<name>.comp becomes k<Name>Spirv
// in the generated vulkan_shaders.cc. Kept apart from the matcher so that editing a
// shader recompiles only that small file.

#include <cstddef>
#include <cstdint>

namespace s2m::engine::vulkan::spirv {

struct Code {
  const uint32_t* words;
  size_t bytes;
};

extern const Code kPoseMatchSpirv;   // pose_match.comp: scoring, one invocation per snapshot
extern const Code kClipBestSpirv;    // clip_best.comp: the best snapshot of each clip
extern const Code kTopkSpirv;        // topk.comp: one pass of the top-k reduction
extern const Code kCurveMatchSpirv;  // curve_match.comp: trajectory matching, one workgroup per window

}  // namespace s2m::engine::vulkan::spirv
