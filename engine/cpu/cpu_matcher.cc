#include "engine/cpu/cpu_matcher.h"

#include <algorithm>
#include <thread>

#include "engine/pose_math.h"
#include "engine/scored.h"

namespace s2m::engine {

namespace {

constexpr int kLanes = 16;  // snapshots per block: two AVX-512 or four SSE registers of floats

// Bone vectors of one block, [bone][lane], metres.
struct Block {
  float x[kBones][kLanes], y[kBones][kLanes], z[kBones][kLanes];
};

// Per-lane camera state: the best score so far and its camera, with the camera's sines
// and cosines so the next grid is built by angle addition instead of trigonometry.
struct Best {
  float score[kLanes], yaw[kLanes], pitch[kLanes];
  float cy[kLanes], sy[kLanes], cp[kLanes], sp[kLanes];
};

// One iteration's grid offsets: cos/sin of (i - 2) * yaw_step and (j - 2) * pitch_step.
struct GridTrig {
  float dyaw[5], cdy[5], sdy[5];
  float dpitch[5], cdp[5], sdp[5];
  float lo, hi, clo, slo, chi, shi;  // pitch range and its trigonometry
  // Iteration 0: absolute yaws and pitches.
  float yaw0[5], cy0[5], sy0[5], pitch0[5], cp0[5], sp0[5];
};

GridTrig grid_trig(const CameraSearch& s, int it) {
  GridTrig g{};
  const GridStep st = grid_step(s, it);
  g.lo = s.pitch_min * static_cast<float>(M_PI / 180.0);
  g.hi = s.pitch_max * static_cast<float>(M_PI / 180.0);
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

// Searches one labelling for a block of snapshots. `eval(cy, sy, cp, sp, out)` scores
// kLanes cameras given per lane.
template <typename Eval>
inline void search_block(const std::vector<GridTrig>& grids, Best& b, const Eval& eval) {
  float cy[kLanes], sy[kLanes], cp[kLanes], sp[kLanes], yaw[kLanes], pitch[kLanes], score[kLanes];
  for (int l = 0; l < kLanes; ++l) b.score[l] = -INFINITY;
  for (size_t it = 0; it < grids.size(); ++it) {
    const GridTrig& g = grids[it];
    Best centre = b;
    for (int i = 0; i < 5; ++i) {
      for (int j = 0; j < 5; ++j) {
        if (it == 0) {
          for (int l = 0; l < kLanes; ++l) {
            yaw[l] = g.yaw0[i], cy[l] = g.cy0[i], sy[l] = g.sy0[i];
            pitch[l] = g.pitch0[j], cp[l] = g.cp0[j], sp[l] = g.sp0[j];
          }
        } else {
          for (int l = 0; l < kLanes; ++l) {
            yaw[l] = centre.yaw[l] + g.dyaw[i];
            cy[l] = centre.cy[l] * g.cdy[i] - centre.sy[l] * g.sdy[i];
            sy[l] = centre.sy[l] * g.cdy[i] + centre.cy[l] * g.sdy[i];
            const float p = centre.pitch[l] + g.dpitch[j];
            const float c = centre.cp[l] * g.cdp[j] - centre.sp[l] * g.sdp[j];
            const float s = centre.sp[l] * g.cdp[j] + centre.cp[l] * g.sdp[j];
            pitch[l] = p < g.lo ? g.lo : (p > g.hi ? g.hi : p);
            cp[l] = p < g.lo ? g.clo : (p > g.hi ? g.chi : c);
            sp[l] = p < g.lo ? g.slo : (p > g.hi ? g.shi : s);
          }
        }
        eval(cy, sy, cp, sp, score);
        for (int l = 0; l < kLanes; ++l) {
          const bool better = score[l] > b.score[l];
          b.score[l] = better ? score[l] : b.score[l];
          b.yaw[l] = better ? yaw[l] : b.yaw[l];
          b.pitch[l] = better ? pitch[l] : b.pitch[l];
          b.cy[l] = better ? cy[l] : b.cy[l];
          b.sy[l] = better ? sy[l] : b.sy[l];
          b.cp[l] = better ? cp[l] : b.cp[l];
          b.sp[l] = better ? sp[l] : b.sp[l];
        }
      }
    }
  }
}

// Scores one block for one labelling with the default cost.
__attribute__((target_clones("avx2", "default"))) void score_vector_block(const Block& blk,
                                                                          const PreparedSketch& p, int combo,
                                                                          const std::vector<GridTrig>& grids,
                                                                          Best& best) {
  float ax[kLanes] = {}, ay[kLanes] = {}, az[kLanes] = {}, bx[kLanes] = {}, by[kLanes] = {}, bz[kLanes] = {};
  float mxx[kLanes] = {}, mxy[kLanes] = {}, mxz[kLanes] = {}, myy[kLanes] = {}, myz[kLanes] = {}, mzz[kLanes] = {};
  for (int b = 0; b < kBones; ++b) {
    const float w = p.weight[combo][b];
    if (w <= 0) continue;
    const float dx = w * p.dir[combo][b].x, dy = w * p.dir[combo][b].y;
    for (int l = 0; l < kLanes; ++l) {
      const float x = blk.x[b][l], y = blk.y[b][l], z = blk.z[b][l];
      ax[l] += dx * x, ay[l] += dx * y, az[l] += dx * z;
      bx[l] += dy * x, by[l] += dy * y, bz[l] += dy * z;
      mxx[l] += w * x * x, mxy[l] += w * x * y, mxz[l] += w * x * z;
      myy[l] += w * y * y, myz[l] += w * y * z, mzz[l] += w * z * z;
    }
  }
  search_block(grids, best, [&](const float* cy, const float* sy, const float* cp, const float* sp, float* out) {
    for (int l = 0; l < kLanes; ++l) {
      // ex = (cy, 0, sy), ey = (sp sy, cp, -sp cy): see camera_axes().
      const float ex0 = cy[l], ex2 = sy[l];
      const float ey0 = sp[l] * sy[l], ey1 = cp[l], ey2 = -sp[l] * cy[l];
      const float n = ex0 * ax[l] + ex2 * az[l] + ey0 * bx[l] + ey1 * by[l] + ey2 * bz[l];
      const float d = ex0 * ex0 * mxx[l] + 2 * ex0 * ex2 * mxz[l] + ex2 * ex2 * mzz[l] + ey0 * ey0 * mxx[l] +
                      ey1 * ey1 * myy[l] + ey2 * ey2 * mzz[l] +
                      2 * (ey0 * ey1 * mxy[l] + ey0 * ey2 * mxz[l] + ey1 * ey2 * myz[l]);
      out[l] = (n > 0 && d > 0) ? n / std::sqrt(d) : 0.0f;
    }
  });
}

// Scores one block for one labelling with the baseline cost (Equation 3.2).
__attribute__((target_clones("avx2", "default"))) void score_angle_block(const Block& blk, const PreparedSketch& p,
                                                                         int combo,
                                                                         const std::vector<GridTrig>& grids,
                                                                         Best& best) {
  const float inv = 1.0f / (p.weight_sum[combo] * static_cast<float>(M_PI));
  search_block(grids, best, [&](const float* cy, const float* sy, const float* cp, const float* sp, float* out) {
    float cost[kLanes] = {};
    for (int b = 0; b < kBones; ++b) {
      const float w = p.weight[combo][b];
      if (w <= 0) continue;
      const float vx = p.dir[combo][b].x, vy = p.dir[combo][b].y;
      for (int l = 0; l < kLanes; ++l) {
        const float x = blk.x[b][l], y = blk.y[b][l], z = blk.z[b][l];
        const float rx = cy[l] * x + sy[l] * z;
        const float ry = sp[l] * sy[l] * x + cp[l] * y - sp[l] * cy[l] * z;
        const float cross = vx * ry - vy * rx, dot = vx * rx + vy * ry;
        const float angle = (cross == 0 && dot == 0) ? static_cast<float>(M_PI / 2)
                                                     : atan2_nonneg(std::abs(cross), dot);
        cost[l] += w * angle;
      }
    }
    for (int l = 0; l < kLanes; ++l) out[l] = 1.0f - cost[l] * inv;
  });
}

class CpuMatcher final : public Matcher {
 public:
  CpuMatcher(const core::SnapshotDb& db, size_t clip_count, int threads)
      : db_(db), clip_count_(clip_count), threads_(threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency())) {
    const size_t n = db.size();
    blocks_.resize((n + kLanes - 1) / kLanes);
    for (size_t s = 0; s < blocks_.size() * kLanes; ++s) {
      Block& blk = blocks_[s / kLanes];
      const int l = static_cast<int>(s % kLanes);
      for (int b = 0; b < kBones; ++b) {
        // Padding lanes repeat the last snapshot; their results are never read.
        const size_t src = std::min(s, n - 1);
        const float* p = db.positions.data() + src * core::kJoints * 3;
        const int j = kBoneJoint[b], q = kBoneParent[b];
        blk.x[b][l] = p[j * 3] - p[q * 3];
        blk.y[b][l] = p[j * 3 + 1] - p[q * 3 + 1];
        blk.z[b][l] = p[j * 3 + 2] - p[q * 3 + 2];
      }
    }
  }

  MatchResults match(const Sketch2D& sketch, int k, const MatchOptions& options) const override {
    const PreparedSketch prepared = prepare_sketch(sketch, options.cost);
    std::vector<GridTrig> grids;
    for (int it = 0; it < options.search.iterations; ++it) grids.push_back(grid_trig(options.search, it));
    ScoredSnapshots out;
    out.resize(blocks_.size() * kLanes);
    auto work = [&](size_t begin, size_t end) {
      Best best, combo_best;
      for (size_t bi = begin; bi < end; ++bi) {
        for (int l = 0; l < kLanes; ++l) best.score[l] = -INFINITY;
        uint8_t combo_of[kLanes] = {};
        for (int combo = 0; combo < 4; ++combo) {
          if (options.cost == Cost::kVector) score_vector_block(blocks_[bi], prepared, combo, grids, combo_best);
          else score_angle_block(blocks_[bi], prepared, combo, grids, combo_best);
          for (int l = 0; l < kLanes; ++l) {
            if (combo_best.score[l] > best.score[l]) {
              best.score[l] = combo_best.score[l];
              best.yaw[l] = combo_best.yaw[l];
              best.pitch[l] = combo_best.pitch[l];
              combo_of[l] = static_cast<uint8_t>(combo);
            }
          }
        }
        for (int l = 0; l < kLanes; ++l) {
          const size_t s = bi * kLanes + static_cast<size_t>(l);
          out.score[s] = best.score[l];
          out.yaw[s] = best.yaw[l];
          out.pitch[s] = best.pitch[l];
          out.combo[s] = combo_of[l];
        }
      }
    };
    const size_t nb = blocks_.size();
    const size_t threads = std::min<size_t>(static_cast<size_t>(threads_), std::max<size_t>(nb, 1));
    std::vector<std::thread> pool;
    for (size_t t = 1; t < threads; ++t) pool.emplace_back(work, nb * t / threads, nb * (t + 1) / threads);
    work(0, nb / threads);
    for (std::thread& t : pool) t.join();
    out.resize(db_.size());
    return select_top_k(out, db_, clip_count_, k, options.per_clip);
  }

  std::string name() const override { return "cpu"; }

 private:
  const core::SnapshotDb& db_;
  size_t clip_count_;
  int threads_;
  std::vector<Block> blocks_;
};

}  // namespace

std::unique_ptr<Matcher> make_cpu_matcher(const core::SnapshotDb& db, size_t clip_count, int threads) {
  return std::make_unique<CpuMatcher>(db, clip_count, threads);
}

}  // namespace s2m::engine
