// Shared by the pose-matching shaders: the query block, the buffers, the push constants
// and the order of candidates. engine/match/vulkan/gpu_layout.h holds the C++ twin of every
// struct here, each with a static_assert on its size; change both together.
//
// One descriptor set serves every pass:
//   0 query        uniform, written once per query (vkCmdUpdateBuffer)
//   1 bones        [(bone * 3 + axis) * snapshot_count + snapshot], metres: the 3D bone
//                  vectors of engine/match/pose_math.h's kBones bones, uploaded once
//   2 keys         (score, snapshot) candidates: [0, N) written by pose_match, then the
//                  per-clip bests and two ping-pong regions for the top-k passes
//   3 cams         [snapshot]: the best camera of each snapshot
//   4 clip_range   [candidate clip]: (first snapshot, count), uploaded once
//   5 results      [rank]: the k answers, host-visible

const int kBones = 18;
const int kMaxSearchIterations = 16;
const int kCostAngle = 0;
const int kCostPoints = 1;
const uint kNoSnapshot = 0xFFFFFFFFu;

layout(std140, set = 0, binding = 0) uniform QueryBlock {
  vec4 bone[4 * kBones];  // [labelling * kBones + bone] = (dir.x, dir.y, weight, 0)
  vec4 angle_scale;       // [labelling]: 1 / (weight_sum * pi)
  vec4 yaw0[5];           // iteration 0: (yaw, cos, sin, 0)
  vec4 pitch0[5];         // iteration 0: (pitch, cos, sin, 0)
  vec4 dyaw[kMaxSearchIterations * 5];    // [it * 5 + i]: (offset, cos, sin, 0)
  vec4 dpitch[kMaxSearchIterations * 5];  // [it * 5 + j]: (offset, cos, sin, 0)
  vec4 pitch_range;       // (lo, hi, 0, 0)
  vec4 pitch_trig;        // (cos lo, sin lo, cos hi, sin hi)
  ivec4 params;           // (cost, iterations, snapshot count, 0); pose_match is specialised on the cost
} q;

layout(std430, set = 0, binding = 1) readonly buffer BoneBuffer { float bones[]; };

struct Key {
  float score;
  uint index;  // snapshot, or kNoSnapshot
};
layout(std430, set = 0, binding = 2) buffer KeyBuffer { Key keys[]; };

struct Camera {
  float yaw;    // radians
  float pitch;  // radians
  uint labelling;   // left/right labelling
};
layout(std430, set = 0, binding = 3) buffer CameraBuffer { Camera cams[]; };

layout(std430, set = 0, binding = 4) readonly buffer ClipBuffer { uvec2 clip_range[]; };

struct Result {
  int snapshot;  // -1 past the last candidate
  float score;
  float yaw;
  float pitch;
  uint labelling;
  uint pad0, pad1, pad2;
};
layout(std430, set = 0, binding = 5) writeonly buffer ResultBuffer { Result results[]; };

layout(push_constant) uniform Pass {
  uint in_offset;
  uint in_count;
  uint out_offset;
  uint keep;
  uint chunk;
  uint final_k;
  uint is_final;
  uint pad;
} pc;

// The order of select_top_k (engine/match/matcher.cc): higher score first, ties to the lower
// snapshot index. The padding key (-inf, kNoSnapshot) comes after every real one.
bool better(float score_a, uint index_a, float score_b, uint index_b) {
  return score_a > score_b || (score_a == score_b && index_a < index_b);
}

float negative_infinity() { return uintBitsToFloat(0xFF800000u); }
