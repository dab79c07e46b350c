// The one place that knows every backend.

#include <cstdlib>
#include <stdexcept>
#include <string>

#include "engine/match/cpu/cpu_matcher.h"
#include "engine/match/curve_matcher.h"
#include "engine/match/matcher.h"
#include "engine/match/reference_matcher.h"
#include "engine/match/vulkan/gpu_layout.h"
#include "engine/match/vulkan/vulkan_curve_matcher.h"
#include "engine/match/vulkan/vulkan_matcher.h"

namespace s2m::engine {

static_assert(kVulkanMaxResults == vulkan::kMaxResults, "matcher.h states the Vulkan backend's result limit");

// `auto` uses Vulkan on a GPU only: on the processor (lavapipe) the same shaders ran 50
// times slower than the CPU backend for poses and 1.3 times for curves (docs/matching.md).
static std::string on_the_processor(const VulkanDevice& device) {
  return "the Vulkan device " + device.name +
         " runs on the processor, where the CPU backend is faster: using the CPU backend (--backend vulkan to use it)";
}

std::unique_ptr<Matcher> make_matcher(const core::SnapshotDb& db, const core::MotionDb& motion, Backend backend,
                                      std::string* note, int max_results) {
  const size_t clips = motion.clips.size();
  if (max_results > kVulkanMaxResults) {
    if (backend == Backend::kVulkan)
      throw std::runtime_error("the Vulkan backend returns at most " + std::to_string(kVulkanMaxResults) +
                               " results (asked for " + std::to_string(max_results) + "): use --backend cpu");
    if (backend == Backend::kAuto) {
      if (note)
        *note = "the Vulkan backend returns at most " + std::to_string(kVulkanMaxResults) + " results (asked for " +
                std::to_string(max_results) + "), using the CPU backend";
      return make_cpu_matcher(db, clips);
    }
  }
  switch (backend) {
    case Backend::kReference: return make_reference_matcher(db, clips);
    case Backend::kCpu: return make_cpu_matcher(db, clips);
    case Backend::kVulkan: return make_vulkan_matcher(db, clips);
    case Backend::kAuto:
      try {
        const VulkanDevice device = vulkan_device();
        if (device.cpu) {
          if (note) *note = on_the_processor(device);
          return make_cpu_matcher(db, clips);
        }
        return make_vulkan_matcher(db, clips);
      } catch (const std::exception& e) {
        if (note) *note = std::string("no usable Vulkan device (") + e.what() + "), using the CPU backend";
        return make_cpu_matcher(db, clips);
      }
  }
  return make_cpu_matcher(db, clips);
}

std::unique_ptr<CurveMatcher> make_curve_matcher(const JointTracks& tracks, Backend backend, std::string* note) {
  switch (backend) {
    case Backend::kReference:
    case Backend::kCpu: return make_cpu_curve_matcher(tracks);
    case Backend::kVulkan: return make_vulkan_curve_matcher(tracks);
    case Backend::kAuto:
      try {
        const VulkanDevice device = vulkan_device();
        if (device.cpu) {
          if (note) *note = on_the_processor(device);
          return make_cpu_curve_matcher(tracks);
        }
        return make_vulkan_curve_matcher(tracks);
      } catch (const std::exception& e) {
        if (note) *note = std::string("no usable Vulkan device for curves (") + e.what() + "), using the CPU backend";
        return make_cpu_curve_matcher(tracks);
      }
  }
  return make_cpu_curve_matcher(tracks);
}

}  // namespace s2m::engine
