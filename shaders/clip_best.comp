#version 450
#extension GL_GOOGLE_include_directive : require
// Per-clip mode: the best snapshot of each clip, ties to the lower snapshot index (the
// first best, as select_top_k keeps it). One workgroup per clip: the snapshots of a clip
// are contiguous, clip_range[c] = (first, count); each invocation scans every 64th in
// increasing order, then a tree reduction in shared memory. Writes
// keys[pc.out_offset + c] for c < pc.in_count (the non-empty clips).

layout(local_size_x = 64) in;

#include "match_common.glsl"

const uint kGroup = 64u;
shared float s_score[kGroup];
shared uint s_index[kGroup];

void main() {
  const uint lid = gl_LocalInvocationID.x;
  // Workgroup-uniform loop (clips beyond the dispatch's workgroup limit), so the
  // barriers inside are reached by the whole workgroup.
  for (uint c = gl_WorkGroupID.x; c < pc.in_count; c += gl_NumWorkGroups.x) {
    const uvec2 range = clip_range[c];
    float best = negative_infinity();
    uint best_index = kNoSnapshot;
    for (uint s = range.x + lid; s < range.x + range.y; s += kGroup) {
      const Key k = keys[s];
      if (better(k.score, k.index, best, best_index)) {
        best = k.score;
        best_index = k.index;
      }
    }
    s_score[lid] = best;
    s_index[lid] = best_index;
    for (uint half_size = kGroup / 2u; half_size > 0u; half_size >>= 1u) {
      barrier();  // the previous level's writes, before reading them
      if (lid < half_size && better(s_score[lid + half_size], s_index[lid + half_size], s_score[lid], s_index[lid])) {
        s_score[lid] = s_score[lid + half_size];
        s_index[lid] = s_index[lid + half_size];
      }
    }
    barrier();
    if (lid == 0u) keys[pc.out_offset + c] = Key(s_score[0], s_index[0]);
    barrier();  // the next clip overwrites shared memory only after invocation 0 read it
  }
}
