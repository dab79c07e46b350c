#pragma once
// The Vulkan backend of trajectory matching (engine/match/curve_matcher.h). No Vulkan type
// appears here.

#include <memory>

#include "engine/match/curve_matcher.h"
#include "engine/match/vulkan/vulkan_matcher.h"

namespace s2m::engine {

// Uploads every joint track once, on the process's shared Vulkan device (the one the
// pose matcher uses, when one is open). Throws std::runtime_error naming the reason
// when no Vulkan device can be used.
std::unique_ptr<CurveMatcher> make_vulkan_curve_matcher(const JointTracks& tracks, const VulkanOptions& options = {});

}  // namespace s2m::engine
