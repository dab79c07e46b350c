// The one place that knows every backend.

#include <cstdlib>
#include <stdexcept>

#include "engine/cpu/cpu_matcher.h"
#include "engine/curve_matcher.h"
#include "engine/matcher.h"
#include "engine/reference_matcher.h"
#include "engine/vulkan/vulkan_curve_matcher.h"
#include "engine/vulkan/vulkan_matcher.h"

namespace s2m::engine {

std::unique_ptr<Matcher> make_matcher(const core::SnapshotDb& db, const core::MotionDb& motion, Backend backend,
                                      std::string* note) {
  const size_t clips = motion.clips.size();
  switch (backend) {
    case Backend::kReference: return make_reference_matcher(db, clips);
    case Backend::kCpu: return make_cpu_matcher(db, clips);
    case Backend::kVulkan: return make_vulkan_matcher(db, clips);
    case Backend::kAuto:
      try {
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
        return make_vulkan_curve_matcher(tracks);
      } catch (const std::exception& e) {
        if (note) *note = std::string("no usable Vulkan device for curves (") + e.what() + "), using the CPU backend";
        return make_cpu_curve_matcher(tracks);
      }
  }
  return make_cpu_curve_matcher(tracks);
}

}  // namespace s2m::engine
