#include "engine/cpu/cpu_matcher.h"

#include <algorithm>
#include <thread>

#include "engine/cpu/kernel.h"
#include "engine/scored.h"

namespace s2m::engine {

namespace {

using cpu::Block;
using cpu::BlockResult;
using cpu::kLanes;

class CpuMatcher final : public Matcher {
 public:
  CpuMatcher(const core::SnapshotDb& db, size_t clip_count, int threads)
      : db_(db),
        clip_count_(clip_count),
        threads_(threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()))),
        kernel_(cpu::best_kernel(&kernel_name_)) {
    const size_t n = db.size();
    blocks_.resize((n + kLanes - 1) / kLanes);
    for (size_t s = 0; s < blocks_.size() * kLanes; ++s) {
      Block& blk = blocks_[s / kLanes];
      const size_t l = s % kLanes;
      // Padding lanes repeat the last snapshot; their results are never read.
      const float* p = db.positions.data() + std::min(s, n - 1) * core::kJoints * 3;
      for (int b = 0; b < kBones; ++b) {
        const int j = kBoneJoint[b], q = kBoneParent[b];
        blk.x[b][l] = p[j * 3] - p[q * 3];
        blk.y[b][l] = p[j * 3 + 1] - p[q * 3 + 1];
        blk.z[b][l] = p[j * 3 + 2] - p[q * 3 + 2];
      }
    }
  }

  MatchResults match(const Sketch2D& sketch, int k, const MatchOptions& options) const override {
    return select_top_k(score_all(sketch, options), db_, clip_count_, k, options.per_clip);
  }

  ScoredSnapshots score_all(const Sketch2D& sketch, const MatchOptions& options) const override {
    const PreparedSketch prepared = prepare_sketch(sketch, options.cost);
    std::vector<cpu::GridTrig> grids;
    for (int it = 0; it < options.search.iterations; ++it) grids.push_back(cpu::grid_trig(options.search, it));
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

 private:
  const core::SnapshotDb& db_;
  size_t clip_count_;
  int threads_;
  const char* kernel_name_ = "";
  cpu::ScoreBlocks kernel_;
  std::vector<Block> blocks_;
};

}  // namespace

std::unique_ptr<Matcher> make_cpu_matcher(const core::SnapshotDb& db, size_t clip_count, int threads) {
  return std::make_unique<CpuMatcher>(db, clip_count, threads);
}

}  // namespace s2m::engine
