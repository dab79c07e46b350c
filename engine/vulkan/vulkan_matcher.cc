#include "engine/vulkan/vulkan_matcher.h"

#include <stdexcept>

namespace s2m::engine {

std::unique_ptr<Matcher> make_vulkan_matcher(const core::SnapshotDb&, size_t, const VulkanOptions&) {
  throw std::runtime_error("the Vulkan backend is not built yet");
}
size_t vulkan_validation_message_count() { return 0; }

}  // namespace s2m::engine
