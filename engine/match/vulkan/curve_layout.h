#pragma once
// The C++ twins of the structs in shaders/curve_match.comp: plain bytes laid out as
// GLSL std140 (the query block, every member a vec4 or an array of them) and std430
// (the storage buffers), each with a static_assert on its size.

#include <cstdint>

#include "engine/match/curve.h"

namespace s2m::engine::vulkan {

// The per-query uniform block: the drawn curve's code and section curvatures, the
// constants of engine/match/curve.h (passed, not repeated, so the two cannot drift) and the
// sub-window lengths.
struct GpuCurveQuery {
  uint32_t code[4];       // (word 0, word 1, 0, 0): CurveCode::code
  float curvature[8][4];  // [step / 4][step % 4]: CurveCode::curvature
  float axis[4];          // (xi_x.x, xi_x.y, 0, 0): the sign reference of every candidate's axes
  float limits[4];        // (kFlat, kCurvatureScale, kMinPath, 0)
  int32_t counts[4];      // (windows, sub-window lengths, kMinAgreeSteps, kSmoothPasses)
  int32_t lengths[4][4];  // [i / 4][i % 4]: sub-window lengths, samples, longest first
};
static_assert(kCodeWords == 2 && kCurveSteps == 32 && kMaxSubWindowLengths == 16,
              "GpuCurveQuery and shaders/curve_match.comp are laid out for 32 steps and 16 lengths");
static_assert(sizeof(GpuCurveQuery) == (1 + 8 + 1 + 1 + 1 + 4) * 16, "GpuCurveQuery must match CurveQuery");

// windows[w], std430 (48 bytes): the window's samples start at element `first` of the
// track buffer, [(joint * total + clip's first sample + window's first) ...], counted in
// samples (three floats each).
struct GpuCurveWindow {
  uint32_t first;
  uint32_t count;
  int32_t anchor;  // TrajectoryWindow::anchor
  uint32_t pad;
  float ex[4];  // camera screen x axis (pose_math.h Camera), w unused
  float ey[4];  // camera screen y axis
};
static_assert(sizeof(GpuCurveWindow) == 48, "GpuCurveWindow must match Window in shaders/curve_match.comp");

// hits[w], std430: the best sub-window, as TrajectoryHit.
struct GpuCurveHit {
  float score;
  int32_t start;
  int32_t length;
  uint32_t pad;
};
static_assert(sizeof(GpuCurveHit) == 16, "GpuCurveHit must match Hit in shaders/curve_match.comp");

inline constexpr uint32_t kCurveGroup = 64;  // curve_match.comp's local_size_x

}  // namespace s2m::engine::vulkan
