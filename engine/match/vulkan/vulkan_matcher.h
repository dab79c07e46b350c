#pragma once
// The Vulkan compute backend. No Vulkan type appears here: callers see a Matcher.

#include <memory>
#include <string>

#include "engine/match/matcher.h"

namespace s2m::engine {

struct VulkanOptions {
  bool validation = false;  // enable VK_LAYER_KHRONOS_validation; its messages become errors
};

// Uploads the snapshot arrays once, on the process's shared Vulkan device (opened by
// the first Vulkan backend created, kept while any holds it: vulkan/context.h). Throws
// std::runtime_error naming the reason when no Vulkan device can be used (no loader, no
// device, no compute queue, a failed call with its name and result).
std::unique_ptr<Matcher> make_vulkan_matcher(const core::SnapshotDb& db, size_t clip_count,
                                             const VulkanOptions& options = {});

// The device the Vulkan backends use (the shared one, opened if it is not), without
// uploading anything; throws as make_vulkan_matcher does when there is none. `hold`
// keeps it open for a backend made next.
struct VulkanDevice {
  std::string name;
  bool cpu = false;  // a Vulkan implementation on the processor (Mesa's lavapipe)
  std::shared_ptr<const void> hold;
};
VulkanDevice vulkan_device(const VulkanOptions& options = {});

// Validation messages reported so far by matchers created with validation on (tests
// require none).
size_t vulkan_validation_message_count();

}  // namespace s2m::engine
