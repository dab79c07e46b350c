#pragma once
// Joint-trajectory matching (section 3.4.2.1, Algorithm 4) of one drawn curve against
// many candidate windows at once: one interface, a CPU backend (every core) and a Vulkan
// backend (shaders/curve_match.comp, every candidate of every window in parallel). Both
// scan the sub-windows of engine/match/curve.h in the same order with the same arithmetic;
// the CPU is the reference.

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "engine/match/curve.h"
#include "engine/match/matcher.h"
#include "engine/match/pose_math.h"

namespace s2m::engine {

// One candidate window: samples [first, first + count) of `joint`'s track in `clip`,
// projected by `camera` (screen metres, y up).
struct TrajectoryWindow {
  int32_t clip = 0;     // index into MotionDb::clips and JointTracks
  int32_t joint = 0;    // standard joint whose track is read
  int32_t first = 0;    // first sample, from the clip's start
  int32_t count = 0;    // samples, at most the clip's
  int32_t anchor = -1;  // sample (from `first`) every sub-window must hold; -1: none
  Camera camera{};
};

class CurveMatcher {
 public:
  virtual ~CurveMatcher() = default;
  // hits[i]: the best sub-window of windows[i] (sub-window lengths `lengths`, longest
  // first, as sub_window_lengths() makes them) compared with `drawn`.
  virtual std::vector<TrajectoryHit> match(const CurveCode& drawn, std::span<const TrajectoryWindow> windows,
                                           std::span<const int32_t> lengths) const = 0;
  // "cpu (N threads)" or "vulkan (<device name>)".
  virtual std::string name() const = 0;
};

// A curve matcher over `tracks` (which must outlive it). kReference and kCpu give the
// CPU backend; kAuto tries Vulkan and falls back to the CPU, writing why to `note`;
// kVulkan throws std::runtime_error with the reason when no Vulkan device can be used.
std::unique_ptr<CurveMatcher> make_curve_matcher(const JointTracks& tracks, Backend backend,
                                                 std::string* note = nullptr);

// The CPU backend; `threads` = 0 uses every core.
std::unique_ptr<CurveMatcher> make_cpu_curve_matcher(const JointTracks& tracks, int threads = 0);

// Checks a window against the tracks; throws std::invalid_argument naming it.
void check_window(const JointTracks& tracks, const TrajectoryWindow& w, size_t index);

}  // namespace s2m::engine
