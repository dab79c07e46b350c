// The CPU backend of trajectory matching: windows shared out over threads, each scanned
// by best_sub_window() (engine/match/curve.h), the definition the Vulkan shader follows.

#include <algorithm>
#include <stdexcept>
#include <thread>

#include "engine/match/curve_matcher.h"

namespace s2m::engine {

void check_window(const JointTracks& tracks, const TrajectoryWindow& w, size_t index) {
  const std::string where = "trajectory window " + std::to_string(index) + ": ";
  if (w.clip < 0 || static_cast<size_t>(w.clip) >= tracks.count.size())
    throw std::invalid_argument(where + "clip " + std::to_string(w.clip) + " is not in the tracks (" +
                                std::to_string(tracks.count.size()) + " clips)");
  if (w.joint < 0 || w.joint >= core::kJoints)
    throw std::invalid_argument(where + "joint " + std::to_string(w.joint) + " is not a standard joint");
  const int32_t n = tracks.count[static_cast<size_t>(w.clip)];
  if (w.first < 0 || w.count < 0 || w.first + w.count > n)
    throw std::invalid_argument(where + "samples [" + std::to_string(w.first) + ", " +
                                std::to_string(w.first + w.count) + ") lie outside the clip's " + std::to_string(n));
  if (w.anchor >= w.count || w.anchor < -1)
    throw std::invalid_argument(where + "anchor " + std::to_string(w.anchor) + " is not a sample of its " +
                                std::to_string(w.count));
}

namespace {

class CpuCurveMatcher final : public CurveMatcher {
 public:
  CpuCurveMatcher(const JointTracks& tracks, int threads)
      : tracks_(tracks),
        threads_(threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()))) {}

  std::vector<TrajectoryHit> match(const CurveCode& drawn, std::span<const TrajectoryWindow> windows,
                                   std::span<const int32_t> lengths) const override {
    for (size_t i = 0; i < windows.size(); ++i) check_window(tracks_, windows[i], i);
    std::vector<TrajectoryHit> hits(windows.size());
    if (!drawn.valid) return hits;
    const auto one = [&](size_t i) {
      const TrajectoryWindow& w = windows[i];
      const float* base =
          tracks_.positions.data() + (static_cast<size_t>(w.joint) * static_cast<size_t>(tracks_.total) +
                                      static_cast<size_t>(tracks_.first[static_cast<size_t>(w.clip)] + w.first)) *
                                         3;
      const glm::vec3 ex = w.camera.ex, ey = w.camera.ey;
      // The shader's projection, term by term.
      const auto point = [&](int k) {
        const float* p = base + static_cast<size_t>(k) * 3;
        return glm::vec2(ex.x * p[0] + ex.y * p[1] + ex.z * p[2], ey.x * p[0] + ey.y * p[1] + ey.z * p[2]);
      };
      hits[i] = best_sub_window(drawn, point, w.count, w.anchor, lengths);
    };
    // Windows cost about the same: interleaved shares balance.
    const size_t threads = std::min<size_t>(static_cast<size_t>(threads_), std::max<size_t>(windows.size(), 1));
    auto work = [&](size_t t) {
      for (size_t i = t; i < windows.size(); i += threads) one(i);
    };
    std::vector<std::thread> pool;
    for (size_t t = 1; t < threads; ++t) pool.emplace_back(work, t);
    work(0);
    for (std::thread& t : pool) t.join();
    return hits;
  }

  std::string name() const override { return "cpu (" + std::to_string(threads_) + " threads)"; }

 private:
  const JointTracks& tracks_;
  int threads_;
};

}  // namespace

std::unique_ptr<CurveMatcher> make_cpu_curve_matcher(const JointTracks& tracks, int threads) {
  return std::make_unique<CpuCurveMatcher>(tracks, threads);
}

}  // namespace s2m::engine
