#pragma once
// The C++ twins of the structs shared with the shaders (shaders/match_common.glsl).
// No Vulkan type here: these are plain bytes, laid out to match GLSL std140 (the query
// block) and std430 (the storage buffers and push constants) exactly, and every one
// carries a static_assert on its size so a change on one side fails the build.

#include <cstdint>

#include "engine/match/pose_math.h"

namespace s2m::engine::vulkan {

// The camera search iterations the query block has room for: with the default shrink of
// 3, iteration 16 would step yaw by 72 / 3^15 degrees, below float resolution near 2 pi.
inline constexpr int kMaxSearchIterations = 16;

// Values of GpuQuery::params[0], and of pose_match.comp's specialisation constant kCost
// (the host picks the pipeline built for the query's cost).
inline constexpr int32_t kGpuCostAngle = 0;
inline constexpr int32_t kGpuCostPoints = 1;

// The per-query uniform block (std140, every member a vec4 or an array of vec4 so the
// C++ layout needs no padding rules). Built from a PreparedSketch and a CameraSearch
// the same way the CPU backend builds its GridTrig tables, so the shader does the CPU's
// arithmetic on the CPU's own sines and cosines.
struct GpuQuery {
  // [labelling * kBones + bone] = (dir.x, dir.y, weight, 0): PreparedSketch::dir / weight.
  float bone[4 * kBones][4];
  // [labelling]: 1 / (weight_sum * pi), the kAngle cost's normalisation, computed on the host.
  float angle_scale[4];
  // Iteration 0, [i] = (yaw, cos, sin, 0) and [j] = (pitch, cos, sin, 0), radians.
  float yaw0[5][4];
  float pitch0[5][4];
  // Iteration it >= 1, [it * 5 + i] = (offset from the centre, cos, sin, 0), radians.
  float dyaw[kMaxSearchIterations * 5][4];
  float dpitch[kMaxSearchIterations * 5][4];
  float pitch_range[4];  // (lo, hi, 0, 0), radians
  float pitch_trig[4];   // (cos lo, sin lo, cos hi, sin hi)
  int32_t params[4];     // (cost, iterations, snapshot count, 0)
};
static_assert(sizeof(GpuQuery) == (4 * kBones + 1 + 5 + 5 + 2 * kMaxSearchIterations * 5 + 3) * 16,
              "GpuQuery must match QueryBlock in shaders/match_common.glsl");

// keys[]: one candidate of the top-k, std430. index is a snapshot, or kNoSnapshot.
struct GpuKey {
  float score;
  uint32_t index;
};
static_assert(sizeof(GpuKey) == 8, "GpuKey must match Key in shaders/match_common.glsl");

// cams[snapshot]: the best camera of a snapshot, std430 (stride 12).
struct GpuCamera {
  float yaw, pitch;  // radians
  uint32_t labelling;
};
static_assert(sizeof(GpuCamera) == 12, "GpuCamera must match Camera in shaders/match_common.glsl");

// clip_range[candidate clip] = (first snapshot, snapshot count), std430 uvec2.
struct GpuClipRange {
  uint32_t first, count;
};
static_assert(sizeof(GpuClipRange) == 8, "GpuClipRange must match uvec2");

// results[rank]: what the host reads back, std430. snapshot = -1 pads past the candidates.
struct GpuResult {
  int32_t snapshot;
  float score;
  float yaw, pitch;  // radians
  uint32_t labelling;
  uint32_t pad[3];
};
static_assert(sizeof(GpuResult) == 32, "GpuResult must match Result in shaders/match_common.glsl");

// Push constants of clip_best.comp and topk.comp (std430, 32 bytes: within the 128
// every device offers).
struct GpuPass {
  uint32_t in_offset;   // first key read, index into keys[]
  uint32_t in_count;    // keys read
  uint32_t out_offset;  // first key written (non-final top-k passes, clip_best)
  uint32_t keep;        // top-k: keys kept per chunk, a power of two >= k
  uint32_t chunk;       // top-k: keys sorted per workgroup, a power of two <= kTopKChunk
  uint32_t final_k;     // top-k final pass: results written
  uint32_t is_final;    // top-k: 1 on the pass that writes results[]
  uint32_t pad;
};
static_assert(sizeof(GpuPass) == 32, "GpuPass must match Pass in shaders/match_common.glsl");

// Keys one top-k workgroup sorts in shared memory: 2048 x 8 bytes = 16 KiB, the least
// maxComputeSharedMemorySize any Vulkan device offers.
inline constexpr uint32_t kTopKChunk = 2048;
// The most results one query returns: half a chunk, so every pass at least halves.
inline constexpr int kMaxResults = 1024;

// Workgroup sizes, as declared in the shaders.
inline constexpr uint32_t kScoreGroup = 64;
inline constexpr uint32_t kClipGroup = 64;
inline constexpr uint32_t kTopKGroup = 128;

}  // namespace s2m::engine::vulkan
