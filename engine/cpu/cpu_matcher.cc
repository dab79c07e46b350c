#include "engine/cpu/cpu_matcher.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "engine/cpu/kernel.h"
#include "engine/scored.h"

namespace s2m::engine {

namespace {

using cpu::Block;
using cpu::BlockResult;
using cpu::BlockBound;
using cpu::kLanes;

// How far below the threshold a block's bound must fall before it is skipped: the
// bound is exact for the kernel's moments, and this covers the float rounding of the
// 500 camera evaluations made from them (tests/kernel_test.cc measures the worst case
// on every snapshot of ../shared/mocap against this).
constexpr float kBoundMargin = 1e-4f;

// Runs fn(t, begin, end) over [0, n) in `threads` equal contiguous shares.
template <typename Fn>
void parallel(size_t threads, size_t n, const Fn& fn) {
  threads = std::min(threads, std::max<size_t>(n, 1));
  // A thread is worth starting for at least a few blocks' work (about 15 us each).
  if (n < 16) threads = 1;
  auto work = [&](size_t t) { fn(t, n * t / threads, n * (t + 1) / threads); };
  std::vector<std::thread> pool;
  for (size_t t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& t : pool) t.join();
}

class CpuMatcher final : public Matcher {
 public:
  CpuMatcher(const core::SnapshotDb& db, size_t clip_count, int threads)
      : db_(db),
        clip_count_(clip_count),
        threads_(threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()))),
        kernel_(cpu::best_kernel(&kernel_name_)),
        bound_(cpu::best_bound()),
        blocks_(cpu::make_blocks(db, threads_)) {}

  // The default cost prunes: every block's bound first (a few moments per snapshot),
  // then the blocks with the best bounds searched in full to find a k-th best score,
  // then only the blocks whose bound reaches it. A skipped snapshot's score is below a
  // score that k others reach, so the top k is the exhaustive one, bit for bit.
  MatchResults match(const Sketch2D& sketch, int k, const MatchOptions& options) const override {
    if (options.cost != Cost::kPoints || k <= 0 || db_.size() == 0)
      return select_top_k(score_all(sketch, options), db_, clip_count_, k, options.per_clip);
    const PreparedSketch prepared = prepare_sketch(sketch, options.cost);
    const std::vector<cpu::GridTrig> grids = make_grids(options.search);
    const size_t nb = blocks_.size(), n = db_.size();

    std::vector<float> block_bound(nb);
    parallel(threads_, nb, [&](size_t, size_t begin, size_t end) {
      BlockBound bb[64];
      for (size_t b = begin; b < end; b += 64) {
        const size_t m = std::min<size_t>(64, end - b);
        bound_(blocks_.data() + b, m, prepared, bb);
        for (size_t i = 0; i < m; ++i) {
          const float x = *std::max_element(bb[i].bound, bb[i].bound + kLanes);
          block_bound[b + i] = std::isnan(x) ? INFINITY : x;  // no bound: searched, and the sort stays ordered
        }
      }
    });
    std::vector<int32_t> order(nb);
    for (size_t b = 0; b < nb; ++b) order[b] = static_cast<int32_t>(b);
    const auto higher = [&](int32_t a, int32_t b) {
      return block_bound[static_cast<size_t>(a)] > block_bound[static_cast<size_t>(b)] ||
             (block_bound[static_cast<size_t>(a)] == block_bound[static_cast<size_t>(b)] && a < b);
    };

    std::vector<BlockResult> results(nb);
    std::vector<uint8_t> done(nb, 0);
    const auto search_blocks = [&](const int32_t* list, size_t count) {
      parallel(threads_, count, [&](size_t, size_t begin, size_t end) {
        for (size_t i = begin; i < end; ++i) {
          const size_t b = static_cast<size_t>(list[i]);
          kernel_(blocks_.data() + b, 1, prepared, grids, results.data() + b);
          done[b] = 1;
        }
      });
    };
    // Best bound first, in rounds of doubling size; after each round the k-th best score
    // found so far rises, and the search stops at the first block whose bound falls
    // below it (every later block's bound is lower still).
    std::sort(order.begin(), order.end(), higher);
    float threshold = -INFINITY;
    size_t pos = 0;
    for (size_t chunk = 8; pos < nb; chunk *= 2) {
      const size_t end = std::min(nb, pos + chunk);
      // Cut the round where the bounds drop below the threshold already known.
      const auto reaches = [&](int32_t b) { return !(block_bound[static_cast<size_t>(b)] < threshold - kBoundMargin); };
      const auto first = order.begin() + static_cast<std::ptrdiff_t>(pos);
      const size_t stop =
          pos + static_cast<size_t>(
                    std::partition_point(first, first + static_cast<std::ptrdiff_t>(end - pos), reaches) - first);
      search_blocks(order.data() + pos, stop - pos);
      pos = stop;
      if (stop < end) break;
      threshold = kth_score(results, done, k, options.per_clip);
    }
    last_searched_ = std::min(n, pos * kLanes);

    ScoredSnapshots out;
    out.resize(n);
    for (size_t s = 0; s < n; ++s) {
      const size_t b = s / kLanes, l = s % kLanes;
      const BlockResult& r = results[b];
      out.score[s] = done[b] ? r.score[l] : -INFINITY;
      out.yaw[s] = done[b] ? r.yaw[l] : 0.0f;
      out.pitch[s] = done[b] ? r.pitch[l] : 0.0f;
      out.combo[s] = done[b] ? r.combo[l] : 0;
    }
    return select_top_k(out, db_, clip_count_, k, options.per_clip);
  }

  ScoredSnapshots score_all(const Sketch2D& sketch, const MatchOptions& options) const override {
    const PreparedSketch prepared = prepare_sketch(sketch, options.cost);
    const std::vector<cpu::GridTrig> grids = make_grids(options.search);
    const size_t nb = blocks_.size();
    std::vector<BlockResult> results(nb);
    // Contiguous ranges per thread: blocks cost the same, so equal shares balance.
    const size_t threads = std::min<size_t>(static_cast<size_t>(threads_), std::max<size_t>(nb, 1));
    auto work = [&](size_t t) {
      const size_t begin = nb * t / threads, end = nb * (t + 1) / threads;
      kernel_(blocks_.data() + begin, end - begin, prepared, grids, results.data() + begin);
    };
    std::vector<std::thread> pool;
    for (size_t t = 1; t < threads; ++t) pool.emplace_back(work, t);
    work(0);
    for (std::thread& t : pool) t.join();

    ScoredSnapshots out;
    out.resize(db_.size());
    for (size_t s = 0; s < db_.size(); ++s) {
      const BlockResult& r = results[s / kLanes];
      const size_t l = s % kLanes;
      out.score[s] = r.score[l];
      out.yaw[s] = r.yaw[l];
      out.pitch[s] = r.pitch[l];
      out.combo[s] = r.combo[l];
    }
    return out;
  }

  std::string name() const override { return std::string("cpu (") + kernel_name_ + ", " + std::to_string(threads_) + " threads)"; }

  // Snapshots the last match() searched in full, and all of them.
  size_t last_searched() const { return last_searched_; }

 private:
  static std::vector<cpu::GridTrig> make_grids(const CameraSearch& search) {
    std::vector<cpu::GridTrig> grids;
    for (int it = 0; it < search.iterations; ++it) grids.push_back(cpu::grid_trig(search, it));
    return grids;
  }

  // The k-th best score among the searched blocks' snapshots (per clip: of the clips'
  // best), or -infinity when fewer than k are there. Every searched score is final, so
  // the exhaustive k-th best is at least this.
  float kth_score(const std::vector<BlockResult>& results, const std::vector<uint8_t>& done, int k,
                  bool per_clip) const {
    std::vector<float> scores;
    if (per_clip) {
      std::vector<float> best(clip_count_, -INFINITY);
      for (size_t b = 0; b < results.size(); ++b) {
        if (!done[b]) continue;
        for (size_t l = 0; l < kLanes && b * kLanes + l < db_.size(); ++l) {
          float& c = best[static_cast<size_t>(db_.clip[b * kLanes + l])];
          c = std::max(c, results[b].score[l]);
        }
      }
      for (float c : best)
        if (c > -INFINITY) scores.push_back(c);
    } else {
      for (size_t b = 0; b < results.size(); ++b)
        if (done[b])
          for (size_t l = 0; l < kLanes && b * kLanes + l < db_.size(); ++l) scores.push_back(results[b].score[l]);
    }
    if (scores.size() < static_cast<size_t>(k)) return -INFINITY;
    std::nth_element(scores.begin(), scores.begin() + (k - 1), scores.end(), std::greater<float>());
    return scores[static_cast<size_t>(k - 1)];
  }

  const core::SnapshotDb& db_;
  size_t clip_count_;
  int threads_;
  const char* kernel_name_ = "";
  cpu::ScoreBlocks kernel_;
  cpu::BoundBlocks bound_;
  cpu::Blocks blocks_;
  mutable std::atomic<size_t> last_searched_{0};
};

}  // namespace

size_t cpu_last_searched(const Matcher& m) {
  const auto* cpu = dynamic_cast<const CpuMatcher*>(&m);
  return cpu ? cpu->last_searched() : 0;
}

namespace cpu {

Blocks make_blocks(const core::SnapshotDb& db, int threads) {
  const size_t n = db.size();
  Blocks blocks((n + kLanes - 1) / kLanes);
  // The re-layout was a quarter of a one-shot query's CPU time (README "Scale"): most of
  // it the first touch of the mapped positions and of the new blocks, which both cores
  // now share.
  parallel(static_cast<size_t>(std::max(threads, 1)), blocks.size(), [&](size_t, size_t begin, size_t end) {
    for (size_t bi = begin; bi < end; ++bi) {
      Block& blk = blocks.data()[bi];
      for (size_t l = 0; l < kLanes; ++l) {
        // Padding lanes repeat the last snapshot; their results are never read.
        const core::SnapshotPose pose = db.pose(std::min(bi * kLanes + l, n - 1));
        const float* p = pose.data();
        for (int b = 0; b < kBones; ++b) {
          const int j = kBoneJoint[b], q = kBoneParent[b];
          blk.x[b][l] = p[j * 3] - p[q * 3];
          blk.y[b][l] = p[j * 3 + 1] - p[q * 3 + 1];
          blk.z[b][l] = p[j * 3 + 2] - p[q * 3 + 2];
        }
      }
    }
  });
  return blocks;
}

}  // namespace cpu

std::unique_ptr<Matcher> make_cpu_matcher(const core::SnapshotDb& db, size_t clip_count, int threads) {
  return std::make_unique<CpuMatcher>(db, clip_count, threads);
}

}  // namespace s2m::engine
