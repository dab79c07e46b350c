#version 450
#extension GL_GOOGLE_include_directive : require
// Scoring: one invocation per snapshot, the camera search of the CPU kernel
// (engine/match/cpu/kernel_impl.inc) line for line. Each of the four left/right labellings is
// searched on its own: a 5 x 5 grid per iteration, yaw outer and pitch inner, later
// grids centred on the best camera so far with the spacings divided by
// CameraSearch::shrink, built by angle addition from the host's sines and cosines (the
// shader calls no trigonometry: Vulkan promises sin and cos only to 2^-11), pitches
// clamped to the range. "Strictly greater replaces" everywhere, so ties keep the
// earlier camera and the lower labelling. Writes keys[s] = (score, s) and cams[s].

layout(local_size_x = 64) in;

#include "match_common.glsl"

// The cost, fixed when the pipeline is built (one pipeline per cost), so the compiler
// drops the other cost's code instead of branching on it at every camera.
layout(constant_id = 0) const int kCost = kCostPoints;

const float kPi = 3.14159265358979;
const float kHalfPi = 1.57079632679490;

// This snapshot's bone vectors, metres, world axes.
float g_x[kBones], g_y[kBones], g_z[kBones];

// kPoints in closed form (kernel_impl.inc): over the snapshot's joints P_b relative to
// the pelvis (g_x.. after chain_points()), with drawn centred points f_b and weights
// w_b, W = 1 + sum w_b points (the pelvis counts) and c = sum w_b P_b / W,
//   A = sum w_b f_bx P_b, B = sum w_b f_by P_b, M = sum w_b P_b P_b^T - W c c^T,
// and the camera ex = (cy, 0, sy), ey = sp (sy, 0, -cy) + cp (0, 1, 0) scores
// N / sqrt(D) with
//   N = (cy Ax + sy Az) + sp (sy Bx - cy Bz) + cp By
//   D = E + sp^2 (Mxx + Mzz - E) + 2 sp cp (sy Mxy - cy Myz) + cp^2 Myy,  E = ex^T M ex.
float ax, az, bx, by, bz, mxx, mxy, mxz, myy, myz, mzz;
// ... and its yaw terms, refreshed once per yaw: cy Ax + sy Az, sy Bx - cy Bz, E and
// sy Mxy - cy Myz.
float yaw_na, yaw_nb, yaw_e, yaw_q;
// kAngle's yaw terms per bone: screen x, and the horizontal part of screen y.
float g_rx[kBones], g_h[kBones];

// Bone vectors to joints relative to the pelvis: the chain of engine/match/pose_math.h's
// kBoneParentBone (each bone's parent bone comes before it).
const int kBoneParentBone[kBones] = int[kBones](-1, -1, -1, 2, 3, 0, 1, 5, 6, 4, 9, 10, 4, 4, 12, 13, 14, 15);
void chain_points() {
  for (int b = 0; b < kBones; ++b) {
    const int pb = kBoneParentBone[b];
    if (pb < 0) continue;
    g_x[b] += g_x[pb];
    g_y[b] += g_y[pb];
    g_z[b] += g_z[pb];
  }
}

void points_sums(int labelling) {
  ax = 0.0; az = 0.0; bx = 0.0; by = 0.0; bz = 0.0;
  mxx = 0.0; mxy = 0.0; mxz = 0.0; myy = 0.0; myz = 0.0; mzz = 0.0;
  float cx = 0.0, cy = 0.0, cz = 0.0, count = 1.0;
  for (int b = 0; b < kBones; ++b) {
    const vec4 d = q.bone[labelling * kBones + b];
    const float w = d.z;
    if (w <= 0.0) continue;
    const float dx = w * d.x, dy = w * d.y;
    const float x = g_x[b], y = g_y[b], z = g_z[b];
    ax += dx * x; az += dx * z;
    bx += dy * x; by += dy * y; bz += dy * z;
    mxx += w * x * x; mxy += w * x * y; mxz += w * x * z;
    myy += w * y * y; myz += w * y * z; mzz += w * z * z;
    cx += w * x; cy += w * y; cz += w * z;
    count += w;
  }
  // Subtract W c c^T = (sum w P)(sum w P)^T / W.
  const float inv_w = 1.0 / count;
  mxx -= cx * cx * inv_w; mxy -= cx * cy * inv_w; mxz -= cx * cz * inv_w;
  myy -= cy * cy * inv_w; myz -= cy * cz * inv_w; mzz -= cz * cz * inv_w;
}

void yaw_terms(int labelling, float cy, float sy) {
  if (kCost == kCostPoints) {
    yaw_na = cy * ax + sy * az;
    yaw_nb = sy * bx - cy * bz;
    yaw_e = cy * cy * mxx + 2.0 * cy * sy * mxz + sy * sy * mzz;
    yaw_q = sy * mxy - cy * myz;
  } else {
    for (int b = 0; b < kBones; ++b) {
      if (q.bone[labelling * kBones + b].z <= 0.0) continue;
      g_rx[b] = cy * g_x[b] + sy * g_z[b];
      g_h[b] = sy * g_x[b] - cy * g_z[b];
    }
  }
}

float score_points(float cp, float sp) {
  const float n = yaw_na + sp * yaw_nb + cp * by;
  const float d = yaw_e + sp * sp * (mxx + mzz - yaw_e) + 2.0 * sp * cp * yaw_q + cp * cp * myy;
  // d is 0 only when every bone projects to nothing, and then n is 0 too.
  const float score = n / sqrt(d < 1e-30 ? 1e-30 : d);
  return n > 0.0 ? score : 0.0;
}

// The CPU kernel's atan2 for y >= 0: Abramowitz and Stegun 4.4.49 on [0, 1], then the
// octant.
float atan2_nonneg(float y, float x) {
  const float abs_x = abs(x);
  const bool steep = y > abs_x;
  const float lo = abs_x < y ? abs_x : y, hi = abs_x < y ? y : abs_x;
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
  r = steep ? kHalfPi - r : r;
  return x < 0.0 ? kPi - r : r;
}

// Equation 3.2: 1 - weighted mean angle / pi; a bone seen end-on is perpendicular.
float score_angle(int labelling, float cp, float sp) {
  float cost = 0.0;
  for (int b = 0; b < kBones; ++b) {
    const vec4 d = q.bone[labelling * kBones + b];
    const float w = d.z;
    if (w <= 0.0) continue;
    const float rx = g_rx[b];
    const float ry = sp * g_h[b] + cp * g_y[b];
    const float cross = d.x * ry - d.y * rx, dot = d.x * rx + d.y * ry;
    const float angle = (cross == 0.0 && dot == 0.0) ? kHalfPi : atan2_nonneg(abs(cross), dot);
    cost += w * angle;
  }
  return 1.0 - cost * q.angle_scale[labelling];
}

float score_camera(int labelling, float cp, float sp) {
  return kCost == kCostPoints ? score_points(cp, sp) : score_angle(labelling, cp, sp);
}

// The best camera of one labelling, with its sines and cosines for the next grid.
struct Best {
  float score, yaw, pitch, cy, sy, cp, sp;
};

Best search(int labelling) {
  Best b = Best(negative_infinity(), 0.0, 0.0, 1.0, 0.0, 1.0, 0.0);
  if (q.params.y <= 0) return b;
  // Iteration 0: the fixed grid.
  for (int i = 0; i < 5; ++i) {
    const vec4 y0 = q.yaw0[i];
    yaw_terms(labelling, y0.y, y0.z);
    for (int j = 0; j < 5; ++j) {
      const vec4 p0 = q.pitch0[j];
      const float score = score_camera(labelling, p0.y, p0.z);
      if (score > b.score) b = Best(score, y0.x, p0.x, y0.y, y0.z, p0.y, p0.z);
    }
  }
  // Later iterations: around the best so far.
  const float lo = q.pitch_range.x, hi = q.pitch_range.y;
  for (int it = 1; it < q.params.y; ++it) {
    const Best centre = b;
    for (int i = 0; i < 5; ++i) {
      const vec4 dy = q.dyaw[it * 5 + i];
      const float yaw = centre.yaw + dy.x;
      const float cy = centre.cy * dy.y - centre.sy * dy.z;
      const float sy = centre.sy * dy.y + centre.cy * dy.z;
      yaw_terms(labelling, cy, sy);
      for (int j = 0; j < 5; ++j) {
        const vec4 dp = q.dpitch[it * 5 + j];
        const float p = centre.pitch + dp.x;
        const float c = centre.cp * dp.y - centre.sp * dp.z;
        const float s = centre.sp * dp.y + centre.cp * dp.z;
        const float pitch = p < lo ? lo : (p > hi ? hi : p);
        const float cp = p < lo ? q.pitch_trig.x : (p > hi ? q.pitch_trig.z : c);
        const float sp = p < lo ? q.pitch_trig.y : (p > hi ? q.pitch_trig.w : s);
        const float score = score_camera(labelling, cp, sp);
        if (score > b.score) b = Best(score, yaw, pitch, cy, sy, cp, sp);
      }
    }
  }
  return b;
}

void main() {
  const uint n = uint(q.params.z);
  // Grid-stride, so a database larger than one dispatch's workgroup limit still fits.
  for (uint s = gl_GlobalInvocationID.x; s < n; s += gl_NumWorkGroups.x * gl_WorkGroupSize.x) {
    for (int b = 0; b < kBones; ++b) {
      g_x[b] = bones[(uint(b) * 3u + 0u) * n + s];
      g_y[b] = bones[(uint(b) * 3u + 1u) * n + s];
      g_z[b] = bones[(uint(b) * 3u + 2u) * n + s];
    }
    if (kCost == kCostPoints) chain_points();
    float best = negative_infinity(), best_yaw = 0.0, best_pitch = 0.0;
    uint best_combo = 0u;
    for (int labelling = 0; labelling < 4; ++labelling) {
      if (kCost == kCostPoints) points_sums(labelling);
      const Best c = search(labelling);
      if (c.score > best) {
        best = c.score;
        best_yaw = c.yaw;
        best_pitch = c.pitch;
        best_combo = uint(labelling);
      }
    }
    keys[s] = Key(best, s);
    cams[s] = Camera(best_yaw, best_pitch, best_combo);
  }
}
