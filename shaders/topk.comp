#version 450
#extension GL_GOOGLE_include_directive : require
// One top-k pass. Each workgroup loads a chunk of pc.chunk keys (a power of two, at most
// 2048 = 16 KiB of shared memory) from keys[pc.in_offset ...], pads it with (-inf,
// kNoSnapshot), bitonic-sorts it best first (the order of select_top_k), and keeps the
// first pc.keep: chunk g writes min(keep, its real keys) to keys[pc.out_offset + g *
// keep ...]. Only the last chunk is short, so the output is contiguous and holds no
// padding. The host repeats passes until one chunk remains; that final pass
// (pc.is_final) writes results[0, pc.final_k) with each snapshot's camera instead.

layout(local_size_x = 128) in;

#include "match_common.glsl"

const uint kGroup = 128u;
const uint kChunk = 2048u;
shared float s_score[kChunk];
shared uint s_index[kChunk];

// Sorts s_score / s_index [0, n) best first; n is a power of two. The classic bitonic
// network: at merge size `size`, blocks whose bit `size` is clear sort best first and the
// others worst first, so the last merge (size = n) leaves one sequence best first.
void bitonic_sort(uint n) {
  for (uint size = 2u; size <= n; size <<= 1u) {
    for (uint stride = size >> 1u; stride > 0u; stride >>= 1u) {
      barrier();  // every compare-exchange of the previous step is done
      for (uint t = gl_LocalInvocationID.x; t < n / 2u; t += kGroup) {
        const uint i = 2u * t - (t & (stride - 1u));  // lower element of pair t
        const uint j = i + stride;
        const bool best_first = (i & size) == 0u;
        const float si = s_score[i], sj = s_score[j];
        const uint ii = s_index[i], ij = s_index[j];
        if (better(sj, ij, si, ii) == best_first) {
          s_score[i] = sj; s_index[i] = ij;
          s_score[j] = si; s_index[j] = ii;
        }
      }
    }
  }
  barrier();  // the sorted chunk, before anyone reads it
}

void main() {
  const uint lid = gl_LocalInvocationID.x;
  const uint chunks = (pc.in_count + pc.chunk - 1u) / pc.chunk;
  // Workgroup-uniform loop, so the barriers are reached by the whole workgroup.
  for (uint g = gl_WorkGroupID.x; g < chunks; g += gl_NumWorkGroups.x) {
    const uint base = g * pc.chunk;
    const uint len = min(pc.chunk, pc.in_count - base);
    for (uint t = lid; t < pc.chunk; t += kGroup) {
      if (t < len) {
        const Key k = keys[pc.in_offset + base + t];
        s_score[t] = k.score;
        s_index[t] = k.index;
      } else {
        s_score[t] = negative_infinity();
        s_index[t] = kNoSnapshot;
      }
    }
    bitonic_sort(pc.chunk);
    if (pc.is_final != 0u) {
      // One chunk holds every candidate; past them (k larger than the candidates) the
      // padding MatchResults::resize would give.
      for (uint t = lid; t < pc.final_k; t += kGroup) {
        if (t < len) {
          const uint s = s_index[t];
          const Camera c = cams[s];
          results[t] = Result(int(s), s_score[t], c.yaw, c.pitch, c.labelling, 0u, 0u, 0u);
        } else {
          results[t] = Result(-1, 0.0, 0.0, 0.0, 0u, 0u, 0u, 0u);
        }
      }
    } else {
      const uint kept = min(pc.keep, len);
      for (uint t = lid; t < kept; t += kGroup) keys[pc.out_offset + g * pc.keep + t] = Key(s_score[t], s_index[t]);
    }
    barrier();  // the next chunk overwrites shared memory only after this one is written out
  }
}
