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
// relative to the pelvis, which sits at 0) come from chaining bone vectors. With the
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

// The joints of a block relative to the pelvis, [bone][lane]: see kBoneParentBone.
struct Points {
  float x[kBones][kLanes], y[kBones][kLanes], z[kBones][kLanes];
};

void chain_points(const Block& blk, Points& p) {
  for (int b = 0; b < kBones; ++b) {
    const int pb = kBoneParentBone[b];
    for (int l = 0; l < kLanes; ++l) {
      p.x[b][l] = (pb < 0 ? 0.0f : p.x[pb][l]) + blk.x[b][l];
      p.y[b][l] = (pb < 0 ? 0.0f : p.y[pb][l]) + blk.y[b][l];
      p.z[b][l] = (pb < 0 ? 0.0f : p.z[pb][l]) + blk.z[b][l];
    }
  }
}

// The moments of the closed form for one labelling (see the top of this file), with the
// scatter already centred.
struct Moments {
  Lanes ax, az, bx, by, bz;
  Lanes mxx, mxy, mxz, myy, myz, mzz;
};

inline void points_moments(const Points& pts, const PreparedSketch& p, int combo, Moments& m) {
  Lanes cx = {}, cy_ = {}, cz = {};
  for (int l = 0; l < kLanes; ++l) {
    m.ax[l] = m.az[l] = m.bx[l] = m.by[l] = m.bz[l] = 0;
    m.mxx[l] = m.mxy[l] = m.mxz[l] = m.myy[l] = m.myz[l] = m.mzz[l] = 0;
  }
  for (int b = 0; b < kBones; ++b) {
    const float w = p.weight[combo][b];
    if (w <= 0) continue;
    const float dx = w * p.dir[combo][b].x, dy = w * p.dir[combo][b].y;
    for (int l = 0; l < kLanes; ++l) {
      const float x = pts.x[b][l], y = pts.y[b][l], z = pts.z[b][l];
      m.ax[l] += dx * x, m.az[l] += dx * z;
      m.bx[l] += dy * x, m.by[l] += dy * y, m.bz[l] += dy * z;
      m.mxx[l] += w * x * x, m.mxy[l] += w * x * y, m.mxz[l] += w * x * z;
      m.myy[l] += w * y * y, m.myz[l] += w * y * z, m.mzz[l] += w * z * z;
      cx[l] += w * x, cy_[l] += w * y, cz[l] += w * z;
    }
  }
  // Subtract W c c^T = (sum w P)(sum w P)^T / W.
  const float inv_w = 1.0f / p.weight_sum[combo];
  for (int l = 0; l < kLanes; ++l) {
    m.mxx[l] -= cx[l] * cx[l] * inv_w, m.mxy[l] -= cx[l] * cy_[l] * inv_w, m.mxz[l] -= cx[l] * cz[l] * inv_w;
    m.myy[l] -= cy_[l] * cy_[l] * inv_w, m.myz[l] -= cy_[l] * cz[l] * inv_w, m.mzz[l] -= cz[l] * cz[l] * inv_w;
  }
}

void points_cost(const Points& pts, const PreparedSketch& p, int combo, const std::vector<GridTrig>& grids,
                 Lanes& best, Lanes& yaw, Lanes& pitch) {
  Moments m;
  points_moments(pts, p, combo, m);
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
void angle_cost(const Block& blk, const PreparedSketch& p, int combo, const std::vector<GridTrig>& grids, Lanes& best,
                Lanes& yaw, Lanes& pitch) {
  const float inv = 1.0f / (p.weight_sum[combo] * static_cast<float>(M_PI));
  // Screen x and the horizontal part of screen y of every bone, refreshed per yaw.
  float rx[kBones][kLanes], h[kBones][kLanes];
  search(grids, best, yaw, pitch, [&](const YawRow& yr, const PitchRow& pr, int i, int j, Lanes& out) {
    if (j == 0) {
      for (int b = 0; b < kBones; ++b) {
        if (p.weight[combo][b] <= 0) continue;
        for (int l = 0; l < kLanes; ++l) {
          const float cy = yr.cy[i][l], sy = yr.sy[i][l];
          rx[b][l] = cy * blk.x[b][l] + sy * blk.z[b][l];
          h[b][l] = sy * blk.x[b][l] - cy * blk.z[b][l];
        }
      }
    }
    Lanes cost = {};
    for (int b = 0; b < kBones; ++b) {
      const float w = p.weight[combo][b];
      if (w <= 0) continue;
      const float vx = p.dir[combo][b].x, vy = p.dir[combo][b].y;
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
  Points points;
  for (size_t k = 0; k < count; ++k) {
    BlockResult& r = out[k];
    for (int l = 0; l < kLanes; ++l) r.score[l] = -INFINITY, r.combo[l] = 0;
    if (sketch.cost == Cost::kPoints) chain_points(blocks[k], points);
    for (int combo = 0; combo < 4; ++combo) {
      if (sketch.cost == Cost::kPoints) points_cost(points, sketch, combo, grids, best, yaw, pitch);
      else angle_cost(blocks[k], sketch, combo, grids, best, yaw, pitch);
      for (int l = 0; l < kLanes; ++l) {
        if (best[l] > r.score[l]) {
          r.score[l] = best[l], r.yaw[l] = yaw[l], r.pitch[l] = pitch[l];
          r.combo[l] = static_cast<uint8_t>(combo);
        }
      }
    }
  }
}

// The parts of points_moments the bound needs, apart: the scatter depends on the
// weights alone, so the four labellings share it whenever they weight alike.
inline void scatter_moments(const Points& pts, const PreparedSketch& p, int combo, Moments& m) {
  Lanes cx = {}, cy_ = {}, cz = {};
  for (int l = 0; l < kLanes; ++l) m.mxx[l] = m.mxy[l] = m.mxz[l] = m.myy[l] = m.myz[l] = m.mzz[l] = 0;
  for (int b = 0; b < kBones; ++b) {
    const float w = p.weight[combo][b];
    if (w <= 0) continue;
    for (int l = 0; l < kLanes; ++l) {
      const float x = pts.x[b][l], y = pts.y[b][l], z = pts.z[b][l];
      m.mxx[l] += w * x * x, m.mxy[l] += w * x * y, m.mxz[l] += w * x * z;
      m.myy[l] += w * y * y, m.myz[l] += w * y * z, m.mzz[l] += w * z * z;
      cx[l] += w * x, cy_[l] += w * y, cz[l] += w * z;
    }
  }
  const float inv_w = 1.0f / p.weight_sum[combo];
  for (int l = 0; l < kLanes; ++l) {
    m.mxx[l] -= cx[l] * cx[l] * inv_w, m.mxy[l] -= cx[l] * cy_[l] * inv_w, m.mxz[l] -= cx[l] * cz[l] * inv_w;
    m.myy[l] -= cy_[l] * cy_[l] * inv_w, m.myz[l] -= cy_[l] * cz[l] * inv_w, m.mzz[l] -= cz[l] * cz[l] * inv_w;
  }
}

inline void correlation_moments(const Points& pts, const PreparedSketch& p, int combo, Moments& m) {
  for (int l = 0; l < kLanes; ++l) m.ax[l] = m.az[l] = m.bx[l] = m.by[l] = m.bz[l] = 0;
  for (int b = 0; b < kBones; ++b) {
    const float w = p.weight[combo][b];
    if (w <= 0) continue;
    const float dx = w * p.dir[combo][b].x, dy = w * p.dir[combo][b].y;
    for (int l = 0; l < kLanes; ++l) {
      const float x = pts.x[b][l], y = pts.y[b][l], z = pts.z[b][l];
      m.ax[l] += dx * x, m.az[l] += dx * z;
      m.bx[l] += dy * x, m.by[l] += dy * y, m.bz[l] += dy * z;
    }
  }
}

// The inverses the bound takes: of the x-z block of M (ex = (cy, 0, sy) is horizontal)
// and of M itself (ey is free), per lane, in double; +infinity where M is not safely
// positive definite.
struct Inverses {
  double xz00[kLanes], xz02[kLanes], xz22[kLanes];
  double i00[kLanes], i01[kLanes], i02[kLanes], i11[kLanes], i12[kLanes], i22[kLanes];
  float fallback[kLanes];  // 0, or +infinity where no bound is known
};

inline void invert_scatter(const Moments& m, Inverses& v) {
  for (int l = 0; l < kLanes; ++l) {
    const double mxx = m.mxx[l], mxy = m.mxy[l], mxz = m.mxz[l], myy = m.myy[l], myz = m.myz[l], mzz = m.mzz[l];
    const double dxz = mxx * mzz - mxz * mxz;
    const double c00 = myy * mzz - myz * myz, c01 = mxz * myz - mxy * mzz, c02 = mxy * myz - myy * mxz;
    const double c12 = mxy * mxz - mxx * myz, c22 = mxx * myy - mxy * mxy;
    const double det = mxx * c00 + mxy * c01 + mxz * c02;
    // Positive definite (leading minors in the order x, z, y), and far enough from
    // singular that the inverse means something.
    const double tr = mxx + myy + mzz;
    const bool ok = mxx > 0 && dxz > 1e-9 * tr * tr && det > 1e-9 * tr * tr * tr;
    const double r = ok ? 1.0 / dxz : 0.0, s = ok ? 1.0 / det : 0.0;
    v.xz00[l] = mzz * r, v.xz02[l] = -mxz * r, v.xz22[l] = mxx * r;
    v.i00[l] = c00 * s, v.i01[l] = c01 * s, v.i02[l] = c02 * s;
    v.i11[l] = dxz * s, v.i12[l] = c12 * s, v.i22[l] = c22 * s;
    v.fallback[l] = ok ? 0.0f : INFINITY;
  }
}

// The bound of kernel.h's BlockBound, in double from the kernel's float moments, so
// that it bounds what the search computes from them.
void S2M_BOUND_NAME(const Block* blocks, size_t count, const PreparedSketch& sketch, BlockBound* out) {
  bool same_weights = true;
  for (int combo = 1; combo < 4; ++combo)
    for (int b = 0; b < kBones; ++b) same_weights = same_weights && sketch.weight[combo][b] == sketch.weight[0][b];
  Points points;
  Moments m;
  Inverses inv;
  for (size_t k = 0; k < count; ++k) {
    float* bound = out[k].bound;
    for (int l = 0; l < kLanes; ++l) bound[l] = -INFINITY;
    chain_points(blocks[k], points);
    for (int combo = 0; combo < 4; ++combo) {
      if (combo == 0 || !same_weights) {
        scatter_moments(points, sketch, combo, m);
        invert_scatter(m, inv);
      }
      correlation_moments(points, sketch, combo, m);
      for (int l = 0; l < kLanes; ++l) {
        const double ax = m.ax[l], az = m.az[l], bx = m.bx[l], by = m.by[l], bz = m.bz[l];
        const double alpha = inv.xz00[l] * ax * ax + 2 * inv.xz02[l] * ax * az + inv.xz22[l] * az * az;
        const double beta = inv.i00[l] * bx * bx + inv.i11[l] * by * by + inv.i22[l] * bz * bz +
                            2 * (inv.i01[l] * bx * by + inv.i02[l] * bx * bz + inv.i12[l] * by * bz);
        const double q = alpha + beta;
        float b = static_cast<float>(std::sqrt(q > 0 ? q : 0.0));
        b = b > inv.fallback[l] ? b : inv.fallback[l];
        bound[l] = b > bound[l] ? b : bound[l];
      }
    }
  }
}

}  // namespace s2m::engine::cpu
