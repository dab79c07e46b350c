#include "engine/rank/hubness.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <stdexcept>

#include <glm/geometric.hpp>

#include "core/camera.h"

namespace s2m::engine {

std::vector<float> typical_similarity(const core::Database& db, const Matcher& matcher, const MatchOptions& options,
                                      const HubnessOptions& hub, const std::vector<uint8_t>* excluded_clip) {
  const core::SnapshotDb& snaps = db.snapshots;
  const size_t n = snaps.size();
  if (hub.references < 1 || hub.neighbours < 1) throw std::invalid_argument("hubness: references and K must be >= 1");
  std::vector<int32_t> pool;
  for (size_t s = 0; s < n; ++s)
    if (!excluded_clip || (*excluded_clip)[static_cast<size_t>(snaps.clip[s])] == 0)
      pool.push_back(static_cast<int32_t>(s));
  std::vector<float> typical(n, 0.0f);
  if (pool.empty()) return typical;
  // best[s]: the K best scores of snapshot s so far, a min-heap.
  const size_t k = static_cast<size_t>(hub.neighbours);
  std::vector<std::vector<float>> best(n);
  std::mt19937_64 rng(hub.seed * 0x9E3779B97F4A7C15ull + 0x5851F42D4C957F2Dull);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int r = 0; r < hub.references; ++r) {
    const int32_t ref = pool[static_cast<size_t>(rng() % pool.size())];
    // A reference drawing of snapshot `ref`: every joint but the hand dummies, seen from
    // a random camera (yaw 0-360, pitch 0-45 degrees, as eval draws its queries).
    const core::CameraAxes cam =
        core::camera_axes(static_cast<float>(u(rng) * 2 * M_PI), static_cast<float>(u(rng) * M_PI / 4));
    Sketch2D sketch;
    for (int j = 0; j < core::kJoints; ++j) {
      const glm::vec3 p = snaps.joint(static_cast<size_t>(ref), j);
      sketch.joints[j] = glm::vec2(glm::dot(cam.ex, p), glm::dot(cam.ey, p));
      sketch.present[j] = j != core::kLeftHandDummy && j != core::kRightHandDummy;
    }
    const ScoredSnapshots scored = matcher.score_all(sketch, options);
    const int32_t own = snaps.clip[static_cast<size_t>(ref)];
    for (size_t s = 0; s < n; ++s) {
      if (snaps.clip[s] == own) continue;
      std::vector<float>& h = best[s];
      const float v = scored.score[s];
      if (h.size() < k) {
        h.push_back(v);
        std::push_heap(h.begin(), h.end(), std::greater<>());
      } else if (v > h.front()) {
        std::pop_heap(h.begin(), h.end(), std::greater<>());
        h.back() = v;
        std::push_heap(h.begin(), h.end(), std::greater<>());
      }
    }
  }
  for (size_t s = 0; s < n; ++s) {
    if (best[s].empty()) continue;
    double sum = 0;
    for (float v : best[s]) sum += v;
    typical[s] = static_cast<float>(sum / static_cast<double>(best[s].size()));
  }
  return typical;
}

void suppress_hubs(ScoredSnapshots& scored, const std::vector<float>& typical, float weight) {
  if (typical.size() != scored.size()) throw std::invalid_argument("suppress_hubs: one typical score per snapshot");
  for (size_t s = 0; s < scored.size(); ++s) scored.score[s] -= weight * typical[s];
}

}  // namespace s2m::engine
