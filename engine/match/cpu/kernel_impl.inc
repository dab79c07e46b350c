// The body of the CPU kernel; included by kernel_avx2.cc and kernel_generic.cc with
// S2M_KERNEL_NAME set. Loops run over the kLanes snapshots of a block, which is what
// the compiler vectorises.
//
// Camera search, the same as the reference (Algorithm 3 on a 5 x 5 yaw/pitch grid per
// iteration), organised for speed: yaw outer, pitch inner, so the yaw-dependent terms
// are computed once per yaw; grid angles come from angle addition, not trigonometry;
// the best camera is kept as a grid index and turned back into angles once per
// iteration.
//
// Default cost (kPoints) in closed form. The points P_b (the joint ending bone b,
// relative to the pelvis, which sits at 0) are what a block holds. With the
// drawn points f_b already centred and scaled (PreparedSketch), weights w_b, W = 1 +
// sum w_b points in all (the pelvis counts), and c = sum w_b P_b / W their centroid,
//   A = sum w_b f_bx P_b,  B = sum w_b f_by P_b      (centring cancels: sum w f = 0)
//   M = sum w_b P_b P_b^T - W c c^T                   (the centred points' scatter)
// and a camera ex = (cy, 0, sy), ey = sp (sy, 0, -cy) + cp (0, 1, 0) gives
//   N = ex.A + ey.B = (cy Ax + sy Az) + sp (sy Bx - cy Bz) + cp By
//   D = ex^T M ex + ey^T M ey = E + sp^2 (T - E) + 2 sp cp (sy Mxy - cy Myz) + cp^2 Myy
// with E = ex^T M ex and T = Mxx + Mzz; the score N / sqrt(D) equals the reference's
// cosine between the drawn and the projected centred points.

namespace s2m::engine::cpu {

namespace {

using Lanes = float[kLanes];

// Per-lane trigonometry of the five pitches of an iteration.
struct PitchRow {
  Lanes pitch[5], cp[5], sp[5];
};

// Per-lane yaws of an iteration.
struct YawRow {
  Lanes yaw[5], cy[5], sy[5];
};

inline void build_rows(const GridTrig& g, bool first, const Lanes& cyaw, const Lanes& ccy, const Lanes& csy,
                       const Lanes& cpitch, const Lanes& ccp, const Lanes& csp, YawRow& yr, PitchRow& pr) {
  for (int i = 0; i < 5; ++i) {
    if (first) {
      for (int l = 0; l < kLanes; ++l) {
        yr.yaw[i][l] = g.yaw0[i], yr.cy[i][l] = g.cy0[i], yr.sy[i][l] = g.sy0[i];
        pr.pitch[i][l] = g.pitch0[i], pr.cp[i][l] = g.cp0[i], pr.sp[i][l] = g.sp0[i];
      }
      continue;
    }
    for (int l = 0; l < kLanes; ++l) {
      yr.yaw[i][l] = cyaw[l] + g.dyaw[i];
      yr.cy[i][l] = ccy[l] * g.cdy[i] - csy[l] * g.sdy[i];
      yr.sy[i][l] = csy[l] * g.cdy[i] + ccy[l] * g.sdy[i];
      const float p = cpitch[l] + g.dpitch[i];
      const float c = ccp[l] * g.cdp[i] - csp[l] * g.sdp[i];
      const float s = csp[l] * g.cdp[i] + ccp[l] * g.sdp[i];
      pr.pitch[i][l] = p < g.lo ? g.lo : (p > g.hi ? g.hi : p);
      pr.cp[i][l] = p < g.lo ? g.clo : (p > g.hi ? g.chi : c);
      pr.sp[i][l] = p < g.lo ? g.slo : (p > g.hi ? g.shi : s);
    }
  }
}

// Runs the whole search for one labelling; `eval(yr, pr, i, j, out)` scores camera (i, j).
template <typename Eval>
inline void search(const std::vector<GridTrig>& grids, Lanes& best, Lanes& best_yaw, Lanes& best_pitch,
                   const Eval& eval) {
  Lanes cyaw, ccy, csy, cpitch, ccp, csp, score;
  int index[kLanes];
  YawRow yr;
  PitchRow pr;
  for (int l = 0; l < kLanes; ++l) best[l] = -INFINITY;
  for (size_t it = 0; it < grids.size(); ++it) {
    build_rows(grids[it], it == 0, cyaw, ccy, csy, cpitch, ccp, csp, yr, pr);
    for (int l = 0; l < kLanes; ++l) index[l] = -1;
    for (int i = 0; i < 5; ++i) {
      for (int j = 0; j < 5; ++j) {
        eval(yr, pr, i, j, score);
        const int ij = i * 5 + j;
        for (int l = 0; l < kLanes; ++l) {
          const bool better = score[l] > best[l];  // strictly: ties keep the earlier camera
          best[l] = better ? score[l] : best[l];
          index[l] = better ? ij : index[l];
        }
      }
    }
    // The new centre: this iteration's best camera, or the old centre if none beat it.
    for (int l = 0; l < kLanes; ++l) {
      if (index[l] < 0) continue;
      const int i = index[l] / 5, j = index[l] % 5;
      cyaw[l] = yr.yaw[i][l], ccy[l] = yr.cy[i][l], csy[l] = yr.sy[i][l];
      cpitch[l] = pr.pitch[j][l], ccp[l] = pr.cp[j][l], csp[l] = pr.sp[j][l];
    }
  }
  for (int l = 0; l < kLanes; ++l) best_yaw[l] = cyaw[l], best_pitch[l] = cpitch[l];
}

// Bone vectors of a block in metres (each joint minus its parent joint), for the angle
// cost.
struct Bones {
  float x[kBones][kLanes], y[kBones][kLanes], z[kBones][kLanes];
};

void bones_of(const Block& pts, Bones& bones) {
  for (int b = 0; b < kBones; ++b) {
    const int pb = kBoneParentBone[b];
    for (int l = 0; l < kLanes; ++l) {
      bones.x[b][l] = static_cast<float>(pts.x[b][l] - (pb < 0 ? 0 : pts.x[pb][l])) * core::kPositionStep;
      bones.y[b][l] = static_cast<float>(pts.y[b][l] - (pb < 0 ? 0 : pts.y[pb][l])) * core::kPositionStep;
      bones.z[b][l] = static_cast<float>(pts.z[b][l] - (pb < 0 ? 0 : pts.z[pb][l])) * core::kPositionStep;
    }
  }
}

// The moments of the closed form for one labelling (see the top of this file), with the
// scatter already centred.
struct Moments {
  Lanes ax, az, bx, by, bz;
  Lanes mxx, mxy, mxz, myy, myz, mzz;
};

inline void points_moments(const Block& pts, const PreparedSketch& p, int labelling, Moments& m) {
  Lanes cx = {}, cy_ = {}, cz = {};
  for (int l = 0; l < kLanes; ++l) {
    m.ax[l] = m.az[l] = m.bx[l] = m.by[l] = m.bz[l] = 0;
    m.mxx[l] = m.mxy[l] = m.mxz[l] = m.myy[l] = m.myz[l] = m.mzz[l] = 0;
  }
  for (int b = 0; b < kBones; ++b) {
    const float w = p.weight[labelling][b];
    if (w <= 0) continue;
    const float dx = w * p.dir[labelling][b].x, dy = w * p.dir[labelling][b].y;
    for (int l = 0; l < kLanes; ++l) {
      const float x = pts.x[b][l] * core::kPositionStep, y = pts.y[b][l] * core::kPositionStep,
                  z = pts.z[b][l] * core::kPositionStep;
      m.ax[l] += dx * x, m.az[l] += dx * z;
      m.bx[l] += dy * x, m.by[l] += dy * y, m.bz[l] += dy * z;
      m.mxx[l] += w * x * x, m.mxy[l] += w * x * y, m.mxz[l] += w * x * z;
      m.myy[l] += w * y * y, m.myz[l] += w * y * z, m.mzz[l] += w * z * z;
      cx[l] += w * x, cy_[l] += w * y, cz[l] += w * z;
    }
  }
  // Subtract W c c^T = (sum w P)(sum w P)^T / W.
  const float inv_w = 1.0f / p.weight_sum[labelling];
  for (int l = 0; l < kLanes; ++l) {
    m.mxx[l] -= cx[l] * cx[l] * inv_w, m.mxy[l] -= cx[l] * cy_[l] * inv_w, m.mxz[l] -= cx[l] * cz[l] * inv_w;
    m.myy[l] -= cy_[l] * cy_[l] * inv_w, m.myz[l] -= cy_[l] * cz[l] * inv_w, m.mzz[l] -= cz[l] * cz[l] * inv_w;
  }
}

void points_cost(const Block& pts, const PreparedSketch& p, int labelling, const std::vector<GridTrig>& grids,
                 Lanes& best, Lanes& yaw, Lanes& pitch) {
  Moments m;
  points_moments(pts, p, labelling, m);
  const Lanes &ax = m.ax, &az = m.az, &bx = m.bx, &by = m.by, &bz = m.bz;
  const Lanes &mxx = m.mxx, &mxy = m.mxy, &mxz = m.mxz, &myy = m.myy, &myz = m.myz, &mzz = m.mzz;
  // Yaw terms, refreshed at the first pitch of each yaw.
  Lanes na, nb, e, q;
  search(grids, best, yaw, pitch, [&](const YawRow& yr, const PitchRow& pr, int i, int j, Lanes& out) {
    if (j == 0) {
      for (int l = 0; l < kLanes; ++l) {
        const float cy = yr.cy[i][l], sy = yr.sy[i][l];
        na[l] = cy * ax[l] + sy * az[l];
        nb[l] = sy * bx[l] - cy * bz[l];
        e[l] = cy * cy * mxx[l] + 2 * cy * sy * mxz[l] + sy * sy * mzz[l];
        q[l] = sy * mxy[l] - cy * myz[l];
      }
    }
    for (int l = 0; l < kLanes; ++l) {
      const float cp = pr.cp[j][l], sp = pr.sp[j][l];
      const float n = na[l] + sp * nb[l] + cp * by[l];
      const float d = e[l] + sp * sp * (mxx[l] + mzz[l] - e[l]) + 2 * sp * cp * q[l] + cp * cp * myy[l];
      // Branch-free so it vectorises; d is 0 only when every bone projects to nothing,
      // and then n is 0 too.
      const float score = n / std::sqrt(d < 1e-30f ? 1e-30f : d);
      out[l] = n > 0 ? score : 0.0f;
    }
  });
}

// A fast atan2 for y >= 0 (Abramowitz and Stegun 4.4.49, |error| <= 2e-8 on [0, 1]).
inline float atan2_nonneg_k(float y, float x) {
  const float ax = std::abs(x);
  const bool steep = y > ax;
  // min / max without a branch around the division, so that it vectorises.
  const float lo = ax < y ? ax : y, hi = ax < y ? y : ax;
  const float a = lo / (hi < 1e-30f ? 1e-30f : hi);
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

// Equation 3.2: per camera, every bone is projected and its angle to the drawn bone taken.
void angle_cost(const Bones& blk, const PreparedSketch& p, int labelling, const std::vector<GridTrig>& grids,
                Lanes& best, Lanes& yaw, Lanes& pitch) {
  const float inv = 1.0f / (p.weight_sum[labelling] * static_cast<float>(M_PI));
  // Screen x and the horizontal part of screen y of every bone, refreshed per yaw.
  float rx[kBones][kLanes], h[kBones][kLanes];
  search(grids, best, yaw, pitch, [&](const YawRow& yr, const PitchRow& pr, int i, int j, Lanes& out) {
    if (j == 0) {
      for (int b = 0; b < kBones; ++b) {
        if (p.weight[labelling][b] <= 0) continue;
        for (int l = 0; l < kLanes; ++l) {
          const float cy = yr.cy[i][l], sy = yr.sy[i][l];
          rx[b][l] = cy * blk.x[b][l] + sy * blk.z[b][l];
          h[b][l] = sy * blk.x[b][l] - cy * blk.z[b][l];
        }
      }
    }
    Lanes cost = {};
    for (int b = 0; b < kBones; ++b) {
      const float w = p.weight[labelling][b];
      if (w <= 0) continue;
      const float vx = p.dir[labelling][b].x, vy = p.dir[labelling][b].y;
      for (int l = 0; l < kLanes; ++l) {
        const float ry = pr.sp[j][l] * h[b][l] + pr.cp[j][l] * blk.y[b][l];
        const float cross = vx * ry - vy * rx[b][l], dot = vx * rx[b][l] + vy * ry;
        const float angle =
            (cross == 0 && dot == 0) ? static_cast<float>(M_PI / 2) : atan2_nonneg_k(std::abs(cross), dot);
        cost[l] += w * angle;
      }
    }
    for (int l = 0; l < kLanes; ++l) out[l] = 1.0f - cost[l] * inv;
  });
}

}  // namespace

void S2M_KERNEL_NAME(const Block* blocks, size_t count, const PreparedSketch& sketch,
                     const std::vector<GridTrig>& grids, BlockResult* out) {
  Lanes best, yaw, pitch;
  Bones bones;
  for (size_t k = 0; k < count; ++k) {
    BlockResult& r = out[k];
    for (int l = 0; l < kLanes; ++l) r.score[l] = -INFINITY, r.labelling[l] = 0;
    if (sketch.cost != Cost::kPoints) bones_of(blocks[k], bones);
    for (int labelling = 0; labelling < 4; ++labelling) {
      if (sketch.cost == Cost::kPoints)
        points_cost(blocks[k], sketch, labelling, grids, best, yaw, pitch);
      else
        angle_cost(bones, sketch, labelling, grids, best, yaw, pitch);
      for (int l = 0; l < kLanes; ++l) {
        if (best[l] > r.score[l]) {
          r.score[l] = best[l], r.yaw[l] = yaw[l], r.pitch[l] = pitch[l];
          r.labelling[l] = static_cast<uint8_t>(labelling);
        }
      }
    }
  }
}

// kernel.h's Whitening: the centred scatter of each snapshot's weighted points, in double
// from the block's steps (exact), its Cholesky factor L and the inverses, stored in float.
void S2M_INVERT_NAME(const Block* blocks, size_t count, const float* weight, Whitening* out) {
  // A Cholesky pivot below this share of the scatter's trace leaves the snapshot
  // unbounded: the float inverse would amplify rounding by up to the square root of the
  // inverse share (100 here), and a pose this flat (a residual depth of a few millimetres
  // over the whole figure) is not a real one.
  constexpr double kPivot = 1e-4;
  constexpr double step = core::kPositionStep;
  double w_all = 1;  // the pelvis
  for (int b = 0; b < kBones; ++b) w_all += weight[b];
  for (size_t k = 0; k < count; ++k) {
    const Block& pts = blocks[k];
    Whitening& o = out[k];
    // Lanes innermost, so that the compiler vectorises the double arithmetic.
    double cx[kLanes] = {}, cy[kLanes] = {}, cz[kLanes] = {};
    double sxx[kLanes] = {}, sxy[kLanes] = {}, sxz[kLanes] = {}, syy[kLanes] = {}, syz[kLanes] = {}, szz[kLanes] = {};
    for (int b = 0; b < kBones; ++b) {
      const double w = weight[b];
      if (w <= 0) continue;
      for (int l = 0; l < kLanes; ++l) {
        const double x = pts.x[b][l] * step, y = pts.y[b][l] * step, z = pts.z[b][l] * step;
        cx[l] += w * x, cy[l] += w * y, cz[l] += w * z;
        sxx[l] += w * x * x, sxy[l] += w * x * y, sxz[l] += w * x * z;
        syy[l] += w * y * y, syz[l] += w * y * z, szz[l] += w * z * z;
      }
    }
    for (int l = 0; l < kLanes; ++l) {
      const double mxx = sxx[l] - cx[l] * cx[l] / w_all, mxy = sxy[l] - cx[l] * cy[l] / w_all;
      const double mxz = sxz[l] - cx[l] * cz[l] / w_all, myy = syy[l] - cy[l] * cy[l] / w_all;
      const double myz = syz[l] - cy[l] * cz[l] / w_all, mzz = szz[l] - cz[l] * cz[l] / w_all;
      const double tr = mxx + myy + mzz;
      const double l00 = std::sqrt(mxx > 0 ? mxx : 0.0), l10 = mxy / l00, l20 = mxz / l00;
      const double p11 = myy - l10 * l10, l11 = std::sqrt(p11 > 0 ? p11 : 0.0);
      const double l21 = (myz - l20 * l10) / l11, p22 = mzz - l20 * l20 - l21 * l21;
      const double l22 = std::sqrt(p22 > 0 ? p22 : 0.0);
      const double q11 = mzz - l20 * l20, a11 = std::sqrt(q11 > 0 ? q11 : 0.0);  // the x-z block's second pivot
      const bool ok = tr > 0 && mxx > kPivot * tr && p11 > kPivot * tr && p22 > kPivot * tr && q11 > kPivot * tr;
      const double i00 = 1 / l00, i11 = 1 / l11, i22 = 1 / l22, j11 = 1 / a11;
      o.k00[l] = ok ? static_cast<float>(i00) : 0.0f;
      o.k10[l] = ok ? static_cast<float>(-l10 * i00 * i11) : 0.0f;
      o.k11[l] = ok ? static_cast<float>(i11) : 0.0f;
      o.k20[l] = ok ? static_cast<float>((l10 * l21 - l20 * l11) * i00 * i11 * i22) : 0.0f;
      o.k21[l] = ok ? static_cast<float>(-l21 * i11 * i22) : 0.0f;
      o.k22[l] = ok ? static_cast<float>(i22) : 0.0f;
      o.m10[l] = ok ? static_cast<float>(-l20 * i00 * j11) : 0.0f;
      o.m11[l] = ok ? static_cast<float>(j11) : 0.0f;
      o.fallback[l] = ok ? 0.0f : INFINITY;
    }
  }
}

namespace {

// The drawn points' part of the bound, eight lanes at a time in GCC's vector types (two
// SSE registers in the generic build, one AVX register in the other): left to itself the
// compiler vectorised this half by half and spilled the sums.
typedef float V8 __attribute__((vector_size(32)));
constexpr int kStrip = 8;
constexpr size_t kPrefetch = 2;  // blocks ahead

typedef int16_t S8 __attribute__((vector_size(16)));

inline V8 load8(const float* p) {
  V8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
// Eight stored steps as floats (not yet times the step).
inline V8 load8(const int16_t* p) {
  S8 v;
  std::memcpy(&v, p, sizeof v);
  return __builtin_convertvector(v, V8);
}

// The correlations A (x, z) and B (x, y, z) of some bones with the drawn x and y.
struct Correlations {
  V8 ax, az, bx, by, bz;
};

// The bones each labelling bit swaps (kBoneJoint), and the others.
constexpr int count_bones(int bit) {
  int n = 0;
  for (int b = 0; b < kBones; ++b) n += swap_bit(kBoneJoint[b]) == bit;
  return n;
}
template <int Bit>
constexpr std::array<int, count_bones(Bit)> bones_swapped_by() {
  std::array<int, count_bones(Bit)> out{};
  for (int b = 0, n = 0; b < kBones; ++b)
    if (swap_bit(kBoneJoint[b]) == Bit) out[static_cast<size_t>(n++)] = b;
  return out;
}
constexpr auto kTorso = bones_swapped_by<0>();
constexpr auto kArms = bones_swapped_by<1>();
constexpr auto kLegs = bones_swapped_by<2>();

// Unrolled over a list known at compile time.
template <const auto& Bones>
inline Correlations correlate(const Block& pts, int h, const float (*coef)[2]) {
  Correlations c{};
#pragma GCC unroll 8
  for (const int b : Bones) {
    const float fx = coef[b][0], fy = coef[b][1];
    const V8 x = load8(&pts.x[b][h]), y = load8(&pts.y[b][h]), z = load8(&pts.z[b][h]);
    c.ax += fx * x, c.az += fx * z;
    c.bx += fy * x, c.by += fy * y, c.bz += fy * z;
  }
  return c;
}

}  // namespace

// The bound of kernel.h's BlockBound. A labelling only swaps the arms (bit 0) or the
// legs (bit 1), so the correlations are summed per part: the torso once, each limb pair
// as drawn and swapped, and the four labellings add them up.
void S2M_BOUND_NAME(const Block* blocks, const Whitening* const* whitening, size_t count, const PreparedSketch& p,
                    BlockBound* out) {
  // coef[c][b]: the weighted drawn point of bone b under labelling c, times the step
  // (exactly: a power of two), so that it multiplies stored steps.
  float coef[4][kBones][2];
  for (int c = 0; c < 4; ++c)
    for (int b = 0; b < kBones; ++b) {
      coef[c][b][0] = p.weight[c][b] * p.dir[c][b].x * core::kPositionStep;
      coef[c][b][1] = p.weight[c][b] * p.dir[c][b].y * core::kPositionStep;
    }
  for (size_t k = 0; k < count; ++k) {
    const Block& pts = blocks[k];
    // Each block is read once, bone by bone, an order the hardware prefetcher does not
    // follow: ask for the lines of a later block ahead.
    if (k + kPrefetch < count) {
      const char* b = reinterpret_cast<const char*>(blocks + k + kPrefetch);
      for (size_t o = 0; o < sizeof(Block); o += 64) __builtin_prefetch(b + o);
      for (int c = 0; c < 4; ++c) {
        if (c > 0 && whitening[c] == whitening[c - 1]) continue;
        const char* w = reinterpret_cast<const char*>(whitening[c] + k + kPrefetch);
        for (size_t o = 0; o < sizeof(Whitening); o += 64) __builtin_prefetch(w + o);
      }
    }
    for (int h = 0; h < kLanes; h += kStrip) {
      const Correlations t = correlate<kTorso>(pts, h, coef[0]);
      const Correlations arm[2] = {correlate<kArms>(pts, h, coef[0]), correlate<kArms>(pts, h, coef[1])};
      const Correlations leg[2] = {correlate<kLegs>(pts, h, coef[0]), correlate<kLegs>(pts, h, coef[2])};
      V8 best = load8(whitening[0][k].fallback + h);  // +infinity where no bound is known
      for (int c = 0; c < 4; ++c) {
        const Correlations &a = arm[c & 1], &g = leg[c >> 1];
        const Whitening& w = whitening[c][k];
        const V8 ax = t.ax + a.ax + g.ax, az = t.az + a.az + g.az;
        const V8 bx = t.bx + a.bx + g.bx, by = t.by + a.by + g.by, bz = t.bz + a.bz + g.bz;
        const V8 k00 = load8(w.k00 + h);
        const V8 v0 = k00 * ax, v1 = load8(w.m10 + h) * ax + load8(w.m11 + h) * az;
        const V8 u0 = k00 * bx, u1 = load8(w.k10 + h) * bx + load8(w.k11 + h) * by;
        const V8 u2 = load8(w.k20 + h) * bx + load8(w.k21 + h) * by + load8(w.k22 + h) * bz;
        const V8 q = v0 * v0 + v1 * v1 + u0 * u0 + u1 * u1 + u2 * u2;
        const V8 f = load8(w.fallback + h);
        best = best > q ? best : q;
        best = best > f ? best : f;
      }
      float bq[kStrip];
      std::memcpy(bq, &best, sizeof bq);
      for (int l = 0; l < kStrip; ++l) out[k].bound[h + l] = std::sqrt(bq[l]);
    }
  }
}

}  // namespace s2m::engine::cpu
