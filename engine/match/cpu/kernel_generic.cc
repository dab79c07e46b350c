// The kernel for any x86-64 (SSE2) or other processor, and the run-time choice.
#include <cmath>
#include <cstring>

#include "engine/match/cpu/kernel.h"

#define S2M_KERNEL_NAME score_blocks_generic
#define S2M_BOUND_NAME bound_blocks_generic
#define S2M_INVERT_NAME invert_blocks_generic
#include "engine/match/cpu/kernel_impl.inc"

namespace s2m::engine::cpu {

GridTrig grid_trig(const CameraSearch& s, int it) {
  GridTrig g{};
  const GridStep st = grid_step(s, it);
  g.lo = s.pitch_min;
  g.hi = s.pitch_max;
  g.clo = std::cos(g.lo), g.slo = std::sin(g.lo), g.chi = std::cos(g.hi), g.shi = std::sin(g.hi);
  for (int i = 0; i < 5; ++i) {
    g.dyaw[i] = (i - 2) * st.yaw_step;
    g.cdy[i] = std::cos(g.dyaw[i]);
    g.sdy[i] = std::sin(g.dyaw[i]);
    g.dpitch[i] = (i - 2) * st.pitch_step;
    g.cdp[i] = std::cos(g.dpitch[i]);
    g.sdp[i] = std::sin(g.dpitch[i]);
    g.yaw0[i] = grid_yaw(s, 0, i, 0);
    g.cy0[i] = std::cos(g.yaw0[i]);
    g.sy0[i] = std::sin(g.yaw0[i]);
    g.pitch0[i] = grid_pitch(s, 0, i, 0);
    g.cp0[i] = std::cos(g.pitch0[i]);
    g.sp0[i] = std::sin(g.pitch0[i]);
  }
  return g;
}

float atan2_nonneg(float y, float x) { return atan2_nonneg_k(y, x); }

ScoreBlocks best_kernel(const char** name) {
#if defined(__x86_64__) || defined(__i386__)
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    if (name) *name = "avx2";
    return score_blocks_avx2;
  }
#endif
  if (name) *name = "generic";
  return score_blocks_generic;
}

BoundBlocks best_bound() {
#if defined(__x86_64__) || defined(__i386__)
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return bound_blocks_avx2;
#endif
  return bound_blocks_generic;
}

InvertBlocks best_invert() {
#if defined(__x86_64__) || defined(__i386__)
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return invert_blocks_avx2;
#endif
  return invert_blocks_generic;
}

}  // namespace s2m::engine::cpu
