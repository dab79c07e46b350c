#version 450
// Trajectory matching (section 3.4.2.1, Algorithm 4), engine/match/curve.h line for line: one
// workgroup per candidate window (grid-stride over windows), its 64 invocations sharing
// the window's candidates, one per sub-window (every length, every start that holds the
// window's anchor, in the order of sub_window_at()). Each candidate is projected by the
// window's camera, resampled evenly along its length, smoothed, aligned to its principal axes, coded as 2-bit steps packed in two
// 32-bit words, split into sections of equal code and compared with the drawn curve: an
// XOR and a popcount of the words (CompareBits), then the section curvatures where the
// codes agree (CompareCurvature). A tree reduction in shared memory keeps the best,
// ties to the lower candidate index as the CPU's "strictly greater replaces" scan does,
// and writes hits[w]. No trigonometry: Vulkan promises its own only to 2^-11.
//
// Bindings (C++ twins in engine/match/vulkan/curve_layout.h):
//   0 query    uniform, written once per query (vkCmdUpdateBuffer)
//   1 tracks   [(joint * total + sample) * 3 + axis], metres: every joint of every clip
//              at 30 samples per second, uploaded once
//   2 windows  [window], written by the host per query
//   3 hits     [window], read by the host

layout(local_size_x = 64) in;

const int kSteps = 32;
const int kPoints = 33;
const uint kGroup = 64u;
const uint kNoCandidate = 0xFFFFFFFFu;

layout(std140, set = 0, binding = 0) uniform CurveQuery {
  uvec4 code;          // (word 0, word 1, 0, 0)
  vec4 curvature[8];   // [step / 4][step % 4]
  vec4 axis;           // (xi_x.x, xi_x.y, 0, 0)
  vec4 limits;         // (flat, curvature scale, min path, 0)
  ivec4 counts;        // (windows, lengths, min agreeing steps, smoothing passes)
  ivec4 lengths[4];    // [i / 4][i % 4], samples, longest first
} q;

layout(std430, set = 0, binding = 1) readonly buffer TrackBuffer { float tracks[]; };

struct Window {
  uint first;  // first sample of the window in the track buffer
  uint count;  // samples
  int anchor;  // sample every sub-window must hold, -1: none
  uint pad;
  vec4 ex, ey;  // camera axes
};
layout(std430, set = 0, binding = 2) readonly buffer WindowBuffer { Window windows[]; };

struct Hit {
  float score;
  int start;
  int length;
  uint pad;
};
layout(std430, set = 0, binding = 3) writeonly buffer HitBuffer { Hit hits[]; };

shared float s_score[kGroup];
shared uint s_index[kGroup];

uint g_base;
vec3 g_ex, g_ey;

// Sample k of the window, projected: the CPU backend's projection, term by term.
vec2 point(uint k) {
  const uint i = (g_base + k) * 3u;
  const float x = tracks[i], y = tracks[i + 1u], z = tracks[i + 2u];
  return vec2(g_ex.x * x + g_ex.y * y + g_ex.z * z, g_ey.x * x + g_ey.y * y + g_ey.z * z);
}

float curve_len(vec2 d) { return sqrt(d.x * d.x + d.y * d.y); }

int length_at(int i) { return q.lengths[i / 4][i % 4]; }

// sub_window_starts() of engine/match/curve.cc: how many sub-windows of `length` samples a
// window of n samples holds (those holding `anchor` when it is >= 0), the first from `first`.
int starts(int length, int n, int anchor, out int first) {
  first = anchor < 0 ? 0 : max(0, anchor - length + 1);
  const int last = anchor < 0 ? n - length : min(anchor, n - length);
  return max(0, last - first + 1);
}

// curve_atan2 of engine/match/curve.h.
float curve_atan2(float y, float x) {
  const float ay = abs(y), ax = abs(x);
  const bool steep = ay > ax;
  const float lo = steep ? ax : ay, hi = steep ? ay : ax;
  const float a = lo / (hi < 1e-30 ? 1e-30 : hi);
  const float s = a * a;
  float r = 0.0028662257;
  r = r * s - 0.0161657367;
  r = r * s + 0.0429096138;
  r = r * s - 0.0752896400;
  r = r * s + 0.1065626393;
  r = r * s - 0.1420889944;
  r = r * s + 0.1999355085;
  r = r * s - 0.3333314528;
  r = a + a * s * r;
  r = steep ? 1.57079632679490 - r : r;
  r = x < 0.0 ? 3.14159265358979 - r : r;
  return y < 0.0 ? -r : r;
}

// best_sub_window's body for the sub-window of n samples from `start`:
// encode_curve_points() then compare_curves().
float score_candidate(uint start, int n) {
  float total = 0.0;
  for (int k = 0; k + 1 < n; ++k) total += curve_len(point(start + uint(k + 1)) - point(start + uint(k)));
  if (!(total >= q.limits.z)) return 0.0;  // the joint barely moved
  // 1. Even arc-length resampling.
  vec2 rq[kPoints];
  int k = 0;
  vec2 a = point(start), b = point(start + 1u);
  float seg = curve_len(b - a), acc = 0.0;
  rq[0] = a;
  for (int i = 1; i < kSteps; ++i) {
    const float want = total * float(i) / float(kSteps);
    while (acc + seg < want && k + 2 < n) {
      acc += seg;
      ++k;
      a = b;
      b = point(start + uint(k + 1));
      seg = curve_len(b - a);
    }
    float t = seg > 0.0 ? (want - acc) / seg : 0.0;
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    rq[i] = a + (b - a) * t;
  }
  rq[kSteps] = point(start + uint(n - 1));
  // Smoothing, the ends kept.
  for (int pass = 0; pass < q.counts.w; ++pass) {
    vec2 prev = rq[0];
    for (int i = 1; i < kSteps; ++i) {
      const vec2 here = rq[i];
      rq[i] = 0.25 * prev + 0.5 * here + 0.25 * rq[i + 1];
      prev = here;
    }
  }
  // 2. Principal axes, closed form; the sign that does not oppose the drawn curve's axis.
  vec2 m = vec2(0.0);
  for (int i = 0; i < kPoints; ++i) m += rq[i];
  m /= float(kPoints);
  float cxx = 0.0, cxy = 0.0, cyy = 0.0;
  for (int i = 0; i < kPoints; ++i) {
    const vec2 d = rq[i] - m;
    cxx += d.x * d.x;
    cxy += d.x * d.y;
    cyy += d.y * d.y;
  }
  const float h = 0.5 * (cxx - cyy);
  const float lambda = 0.5 * (cxx + cyy) + sqrt(h * h + cxy * cxy);
  const vec2 v1 = vec2(cxy, lambda - cxx), v2 = vec2(lambda - cyy, cxy);
  const float n1 = v1.x * v1.x + v1.y * v1.y, n2 = v2.x * v2.x + v2.y * v2.y;
  const vec2 v = n1 >= n2 ? v1 : v2;
  const float nv = n1 >= n2 ? n1 : n2;
  vec2 ax = (nv > 1e-30 * (cxx + cyy) * (cxx + cyy) && nv > 0.0) ? v / sqrt(nv) : vec2(1.0, 0.0);
  const vec2 ref = q.axis.xy;
  if (ax.x * ref.x + ax.y * ref.y < 0.0) ax = -ax;
  const vec2 ay = vec2(-ax.y, ax.x);
  // 3. Two-bit codes, flat steps keeping the previous sign.
  int bx[kSteps], by[kSteps];
  int last_x = -1, last_y = -1;
  for (int i = 0; i < kSteps; ++i) {
    const vec2 d = rq[i + 1] - rq[i];
    const float u = d.x * ax.x + d.y * ax.y, w = d.x * ay.x + d.y * ay.y;
    const float lim = q.limits.x * curve_len(d);
    int x = u > lim ? 1 : (u < -lim ? 0 : -1);
    int y = w > lim ? 1 : (w < -lim ? 0 : -1);
    if (x < 0) x = last_x; else last_x = x;
    if (y < 0) y = last_y; else last_y = y;
    bx[i] = x;
    by[i] = y;
  }
  int fx = 1, fy = 1;
  for (int i = kSteps - 1; i >= 0; --i) {
    if (bx[i] >= 0) fx = bx[i];
    if (by[i] >= 0) fy = by[i];
  }
  uint code[2] = uint[2](0u, 0u);
  for (int i = 0; i < kSteps; ++i) {
    const uint c = uint(bx[i] < 0 ? fx : bx[i]) | (uint(by[i] < 0 ? fy : by[i]) << 1);
    code[i / 16] |= c << uint(2 * (i % 16));
  }
  // CompareBits: enough steps with the same code, or nothing.
  const uint x0 = code[0] ^ q.code.x, x1 = code[1] ^ q.code.y;
  const int differ = bitCount((x0 | (x0 >> 1)) & 0x55555555u) + bitCount((x1 | (x1 >> 1)) & 0x55555555u);
  if (kSteps - differ < q.counts.z) return 0.0;
  // 4. Section curvatures (Equation 3.3): the turns inside each section, but next to its ends ...
  float turn[kPoints];
  turn[0] = 0.0;
  turn[kSteps] = 0.0;
  for (int p = 1; p < kSteps; ++p) {
    const vec2 d0 = rq[p] - rq[p - 1], d1 = rq[p + 1] - rq[p];
    turn[p] = curve_atan2(d0.x * d1.y - d0.y * d1.x, d0.x * d1.x + d0.y * d1.y) * float(kSteps);
  }
  float cur[kSteps];
  int run_start = 0;
  float sum = 0.0;
  for (int i = 0; i < kSteps; ++i) {
    if (i >= run_start + 3) sum += turn[i - 1];  // points run_start + 2 .. i - 1
    const uint ci = (code[i / 16] >> uint(2 * (i % 16))) & 3u;
    const bool last = i == kSteps - 1 || ((code[(i + 1) / 16] >> uint(2 * ((i + 1) % 16))) & 3u) != ci;
    if (!last) continue;
    const float mean = sum / float(i - run_start + 1);
    for (int s = run_start; s <= i; ++s) cur[s] = mean;
    run_start = i + 1;
    sum = 0.0;
  }
  // ... compared where the codes agree (CompareCurvature).
  float score = 0.0;
  for (int i = 0; i < kSteps; ++i) {
    const uint x = i < 16 ? x0 : x1;
    if (((x >> uint(2 * (i % 16))) & 3u) != 0u) continue;
    const float d = (q.curvature[i / 4][i % 4] - cur[i]) / q.limits.y;
    score += 1.0 / (1.0 + d * d);
  }
  return score / float(kSteps);
}

bool better(float score_a, uint index_a, float score_b, uint index_b) {
  return score_a > score_b || (score_a == score_b && index_a < index_b);
}

void main() {
  const uint lid = gl_LocalInvocationID.x;
  const int lengths = q.counts.y;
  // Workgroup-uniform loop, so the barriers inside are reached by the whole workgroup.
  for (uint w = gl_WorkGroupID.x; w < uint(q.counts.x); w += gl_NumWorkGroups.x) {
    const Window win = windows[w];
    g_base = win.first;
    g_ex = win.ex.xyz;
    g_ey = win.ey.xyz;
    const int n = int(win.count);
    int candidates = 0, first = 0;
    for (int li = 0; li < lengths; ++li) candidates += starts(length_at(li), n, win.anchor, first);
    float best = -1.0;
    uint best_index = kNoCandidate;
    for (uint c = lid; c < uint(candidates); c += kGroup) {
      int index = int(c), length = 0, start = 0;
      for (int li = 0; li < lengths; ++li) {
        const int count = starts(length_at(li), n, win.anchor, first);
        if (index < count) {
          length = length_at(li);
          start = first + index;
          break;
        }
        index -= count;
      }
      const float score = score_candidate(uint(start), length);
      if (score > best) {  // increasing c: ties keep the lower index
        best = score;
        best_index = c;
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
    if (lid == 0u) {
      Hit hit = Hit(0.0, 0, 0, 0u);
      if (s_index[0] != kNoCandidate) {
        int index = int(s_index[0]);
        for (int li = 0; li < lengths; ++li) {
          const int count = starts(length_at(li), n, win.anchor, first);
          if (index < count) {
            hit = Hit(s_score[0], first + index, length_at(li), 0u);
            break;
          }
          index -= count;
        }
      }
      hits[w] = hit;
    }
    barrier();  // the next window's writes to shared memory wait for this one's reads
  }
}
