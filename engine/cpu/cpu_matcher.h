#pragma once
// The CPU backend: every core, snapshots in blocks of kLanes laid out so the compiler
// vectorises across snapshots. For the default cost the camera search needs no
// per-bone work at all: with A = sum w dx R, B = sum w dy R and M = sum w R R^T over
// the 3D bone vectors R of a snapshot, a camera (ex, ey) scores
// (ex.A + ey.B) / sqrt(ex^T M ex + ey^T M ey), which is the reference's cosine, so each
// of the 100 cameras of a labelling costs about 30 flops instead of 18 projections.

#include <cmath>
#include <memory>

#include "engine/matcher.h"

namespace s2m::engine {

std::unique_ptr<Matcher> make_cpu_matcher(const core::SnapshotDb& db, size_t clip_count, int threads = 0);

// A fast atan2 for y >= 0 (|error| < 1e-6 rad): the kAngle cost's one transcendental,
// inline so that it vectorises.
inline float atan2_nonneg(float y, float x) {
  // Abramowitz and Stegun 4.4.49 on [0, 1] (|error| <= 2e-8), then the octant.
  const float ax = std::abs(x);
  const bool steep = y > ax;
  const float a = steep ? ax / y : (ax > 0 ? y / ax : 0.0f);
  const float s = a * a;
  float r = 0.0028662257f;
  r = r * s - 0.0161657367f;
  r = r * s + 0.0429096138f;
  r = r * s - 0.0752896400f;
  r = r * s + 0.1065626393f;
  r = r * s - 0.1420889944f;
  r = r * s + 0.1999355085f;
  r = r * s - 0.3333314528f;
  r = a + a * s * r;
  r = steep ? static_cast<float>(M_PI / 2) - r : r;
  return x < 0 ? static_cast<float>(M_PI) - r : r;
}


}  // namespace s2m::engine
