#include "engine/match/cpu/cpu_matcher.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include "engine/match/cpu/kernel.h"
#include "engine/match/scored.h"

namespace s2m::engine {

namespace {

using cpu::Block;
using cpu::BlockBound;
using cpu::BlockResult;
using cpu::kLanes;

// How far below the threshold a block's bound must fall before it is skipped: the
// bound is exact for the kernel's moments, and this covers the float rounding of the
// 500 camera evaluations made from them (tests/kernel_test.cc measures the worst case
// on every snapshot of ../shared/mocap against this).
constexpr float kBoundMargin = 1e-4f;
// The whitenings (kernel.h) of every block for one set of weights.
struct WhiteningTable {
  std::array<float, kBones> weight;
  std::unique_ptr<cpu::Whitening[]> data;
};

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
        blocks_(cpu::make_blocks(db, threads_)),
        invert_(cpu::best_invert()) {}

  // The default cost prunes: every block's bound first (a few sums per snapshot, with
  // the whitening of its scatter kept from earlier queries that drew the same joints),
  // then the blocks with the best bounds searched in full to find a k-th best score,
  // then only the blocks whose bound reaches it. A skipped snapshot's score is below a
  // score that k others reach, so the top k is the exhaustive one, bit for bit. Clips
  // left out (options.excluded_clips) neither count towards the k-th best nor are
  // returned, and blocks holding nothing else are not bounded.
  MatchResults match(const Sketch2D& sketch, int k, const MatchOptions& options) const override {
    const std::vector<uint8_t>* excluded = options.excluded_clips;
    check_clip_mask(excluded, clip_count_);
    if (options.cost != Cost::kPoints || k <= 0 || db_.size() == 0)
      return select_top_k(score_all(sketch, options), db_, clip_count_, k, options.per_clip, excluded);
    Query q(*this, prepare_sketch(sketch, options.cost), options, k);
    q.excluded = excluded;
    std::array<std::shared_ptr<const WhiteningTable>, 4> tables;
    std::array<const cpu::Whitening*, 4> whitening;
    for (int c = 0; c < 4; ++c) {
      tables[static_cast<size_t>(c)] = whitening_for(q.prepared.weight[static_cast<size_t>(c)]);
      whitening[static_cast<size_t>(c)] = tables[static_cast<size_t>(c)]->data.get();
    }
    q.run(whitening.data());
    last_searched_ = std::min(db_.size(), q.searched.size() * kLanes);
    return q.top_k();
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
      out.labelling[s] = r.labelling[l];
    }
    return out;
  }

  std::string name() const override {
    return std::string("cpu (") + kernel_name_ + ", " + std::to_string(threads_) + " threads)";
  }

  // Snapshots the last match() searched in full, and all of them.
  size_t last_searched() const { return last_searched_; }

 private:
  static std::vector<cpu::GridTrig> make_grids(const CameraSearch& search) {
    std::vector<cpu::GridTrig> grids;
    for (int it = 0; it < search.iterations; ++it) grids.push_back(cpu::grid_trig(search, it));
    return grids;
  }

  // One match(): the blocks searched so far and their results.
  struct Query {
    Query(const CpuMatcher& m, PreparedSketch p, const MatchOptions& options, int k)
        : m(m),
          prepared(std::move(p)),
          grids(make_grids(options.search)),
          k(k),
          per_clip(options.per_clip),
          nb(m.blocks_.size()),
          results(new BlockResult[nb]),
          block_bound(nb, INFINITY) {}

    // Every block's bound, into block_bound.
    void bound_all(const cpu::Whitening* const* whitening) {
      parallel(static_cast<size_t>(m.threads_), nb, [&](size_t, size_t begin, size_t end) {
        BlockBound bb[64];
        for (size_t b = begin; b < end; b += 64) {
          const size_t n = std::min<size_t>(64, end - b);
          const cpu::Whitening* w[4];
          for (int c = 0; c < 4; ++c) w[c] = whitening[c] + b;
          m.bound_(m.blocks_.data() + b, w, n, prepared, bb);
          for (size_t i = 0; i < n; ++i) {
            const float x = *std::max_element(bb[i].bound, bb[i].bound + kLanes);
            block_bound[b + i] = std::isnan(x) ? INFINITY : x;  // no bound: searched, and the sort stays ordered
            if (excluded && all_excluded(b + i)) block_bound[b + i] = -INFINITY;  // never searched
          }
        }
      });
    }

    bool skip(size_t snapshot) const { return excluded && (*excluded)[static_cast<size_t>(m.db_.clip[snapshot])] != 0; }
    bool all_excluded(size_t block) const {
      const size_t n = m.db_.size();
      for (size_t s = block * kLanes; s < std::min(n, (block + 1) * kLanes); ++s)
        if (!skip(s)) return false;
      return true;
    }

    // The listed blocks searched in full.
    void search(const int32_t* list, size_t count) {
      parallel(static_cast<size_t>(m.threads_), count, [&](size_t, size_t begin, size_t end) {
        for (size_t i = begin; i < end; ++i) {
          const size_t b = static_cast<size_t>(list[i]);
          m.kernel_(m.blocks_.data() + b, 1, prepared, grids, results.get() + b);
        }
      });
      searched.insert(searched.end(), list, list + count);
    }

    // `order` (blocks not yet searched, best bound first) searched in rounds of doubling
    // size; after each round the k-th best score found so far rises, and the search
    // stops at the first block whose bound falls below it (every later block's bound is
    // lower still).
    // Returns whether it stopped before the end of `order`.
    bool rounds(const std::vector<int32_t>& order) {
      size_t pos = 0;
      for (size_t chunk = 8; pos < order.size(); chunk *= 2) {
        const size_t end = std::min(order.size(), pos + chunk);
        // Cut the round where the bounds drop below the threshold already known.
        const auto reaches = [&](int32_t b) {
          return !(block_bound[static_cast<size_t>(b)] < threshold - kBoundMargin);
        };
        const auto first = order.begin() + static_cast<std::ptrdiff_t>(pos);
        const size_t stop =
            pos + static_cast<size_t>(
                      std::partition_point(first, first + static_cast<std::ptrdiff_t>(end - pos), reaches) - first);
        search(order.data() + pos, stop - pos);
        pos = stop;
        if (stop < end) return true;
        threshold = kth_score();
      }
      return false;
    }

    // Sorts `blocks` best bound first (ties: lower block first).
    void sort_by_bound(std::vector<int32_t>& blocks) const {
      std::sort(blocks.begin(), blocks.end(), [&](int32_t a, int32_t b) {
        const float x = block_bound[static_cast<size_t>(a)], y = block_bound[static_cast<size_t>(b)];
        return x > y || (x == y && a < b);
      });
    }

    // Only the blocks of the best bounds are sorted: the first few hundred, then, once
    // they have given a threshold, the others that reach it (a full sort was a tenth of
    // a query at 10^7 snapshots).
    void run(const cpu::Whitening* const* whitening) {
      bound_all(whitening);
      const size_t first = std::min(nb, std::max<size_t>(256, 4 * static_cast<size_t>(k)));
      std::vector<float> bounds(block_bound);
      std::nth_element(bounds.begin(), bounds.begin() + static_cast<std::ptrdiff_t>(first - 1), bounds.end(),
                       std::greater<float>());
      const float cut = bounds[first - 1];
      std::vector<int32_t> top, rest;
      for (size_t b = 0; b < nb; ++b)
        if (block_bound[b] >= cut) top.push_back(static_cast<int32_t>(b));
      sort_by_bound(top);
      if (rounds(top)) return;
      for (size_t b = 0; b < nb; ++b)
        if (block_bound[b] < cut && !(block_bound[b] < threshold - kBoundMargin))
          rest.push_back(static_cast<int32_t>(b));
      sort_by_bound(rest);
      rounds(rest);
    }

    // The k-th best score among the searched blocks' snapshots (per clip: of the clips'
    // best), or -infinity when fewer than k are there. Every searched score is final, so
    // the exhaustive k-th best is at least this.
    float kth_score() const {
      const size_t n = m.db_.size();
      std::vector<float> scores;
      if (per_clip) {
        std::vector<float> best(m.clip_count_, -INFINITY);
        for (int32_t b : searched)
          for (size_t l = 0, s = static_cast<size_t>(b) * kLanes; l < kLanes && s < n; ++l, ++s) {
            if (skip(s)) continue;
            float& c = best[static_cast<size_t>(m.db_.clip[s])];
            c = std::max(c, results[static_cast<size_t>(b)].score[l]);
          }
        for (float c : best)
          if (c > -INFINITY) scores.push_back(c);
      } else {
        for (int32_t b : searched)
          for (size_t l = 0, s = static_cast<size_t>(b) * kLanes; l < kLanes && s < n; ++l, ++s)
            if (!skip(s)) scores.push_back(results[static_cast<size_t>(b)].score[l]);
      }
      if (scores.size() < static_cast<size_t>(k)) return -INFINITY;
      std::nth_element(scores.begin(), scores.begin() + (k - 1), scores.end(), std::greater<float>());
      return scores[static_cast<size_t>(k - 1)];
    }

    // The top k of the searched snapshots, as select_top_k chooses it from every score
    // (the others' scores are below the k-th best, so they could not be chosen).
    MatchResults top_k() {
      std::sort(searched.begin(), searched.end());
      const size_t n = m.db_.size();
      SparseScores s;
      for (int32_t b : searched)
        for (size_t l = 0, i = static_cast<size_t>(b) * kLanes; l < kLanes && i < n; ++l, ++i) {
          if (skip(i)) continue;
          const BlockResult& r = results[static_cast<size_t>(b)];
          s.snapshot.push_back(static_cast<int32_t>(i));
          s.score.push_back(r.score[l]), s.yaw.push_back(r.yaw[l]), s.pitch.push_back(r.pitch[l]);
          s.labelling.push_back(r.labelling[l]);
        }
      return select_top_k(s, m.db_, m.clip_count_, k, per_clip);
    }

    const CpuMatcher& m;
    const PreparedSketch prepared;
    const std::vector<cpu::GridTrig> grids;
    const int k;
    const bool per_clip;
    const size_t nb;
    // Left unwritten but for the blocks searched: at 10^7 snapshots the whole array is
    // 134 MB, which a query should not have to zero.
    std::unique_ptr<BlockResult[]> results;
    std::vector<float> block_bound;
    std::vector<int32_t> searched;  // in the order searched
    float threshold = -INFINITY;
    const std::vector<uint8_t>* excluded = nullptr;  // [clip]: not searched when != 0
  };

  // The whitening of every block for one set of weights: kept for the four sets asked
  // for last (a figure drawn in full needs one; a partial one up to four).
  std::shared_ptr<const WhiteningTable> whitening_for(const std::array<float, kBones>& weight) const {
    std::lock_guard<std::mutex> lock(whitening_mutex_);
    for (size_t i = 0; i < whitening_.size(); ++i) {
      if (whitening_[i]->weight != weight) continue;
      std::rotate(whitening_.begin(), whitening_.begin() + static_cast<std::ptrdiff_t>(i),
                  whitening_.begin() + static_cast<std::ptrdiff_t>(i) + 1);
      return whitening_.front();
    }
    auto t = std::make_shared<WhiteningTable>();
    t->weight = weight;
    t->data.reset(new cpu::Whitening[blocks_.size()]);
    parallel(static_cast<size_t>(threads_), blocks_.size(), [&](size_t, size_t begin, size_t end) {
      invert_(blocks_.data() + begin, end - begin, t->weight.data(), t->data.get() + begin);
    });
    whitening_.insert(whitening_.begin(), t);
    if (whitening_.size() > 4) whitening_.pop_back();
    return t;
  }

  const core::SnapshotDb& db_;
  size_t clip_count_;
  int threads_;
  const char* kernel_name_ = "";
  cpu::ScoreBlocks kernel_;
  cpu::BoundBlocks bound_;
  cpu::Blocks blocks_;
  cpu::InvertBlocks invert_;
  mutable std::mutex whitening_mutex_;
  mutable std::vector<std::shared_ptr<const WhiteningTable>> whitening_;  // most recent first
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
  // The re-layout was a quarter of a one-shot query's CPU time (docs/speed-and-scale.md): most of
  // it the first touch of the mapped positions and of the new blocks, which both cores
  // now share.
  parallel(static_cast<size_t>(std::max(threads, 1)), blocks.size(), [&](size_t, size_t begin, size_t end) {
    for (size_t bi = begin; bi < end; ++bi) {
      Block& blk = blocks.data()[bi];
      const int16_t* stored = db.positions.data();
      for (size_t l = 0; l < kLanes; ++l) {
        // Padding lanes repeat the last snapshot; their results are never read.
        const size_t snap = std::min(bi * kLanes + l, n - 1);
        for (int b = 0; b < kBones; ++b) {
          const int j = kBoneJoint[b];
          blk.x[b][l] = static_cast<int16_t>(core::SnapshotDb::step(stored, snap, j, 0));
          blk.y[b][l] = static_cast<int16_t>(core::SnapshotDb::step(stored, snap, j, 1));
          blk.z[b][l] = static_cast<int16_t>(core::SnapshotDb::step(stored, snap, j, 2));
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
