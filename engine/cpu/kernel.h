#pragma once
// The CPU backend's inner loop, compiled twice (kernel_avx2.cc with -mavx2 -mfma,
// kernel_generic.cc without) and chosen at run time, so one binary runs everywhere and
// vectorises as wide as the processor allows.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "engine/pose_math.h"

namespace s2m::engine::cpu {

inline constexpr int kLanes = 16;  // snapshots per block

// Bone vectors of kLanes snapshots, [bone][lane], metres.
struct Block {
  float x[kBones][kLanes], y[kBones][kLanes], z[kBones][kLanes];
};

// Blocks whose memory is left unwritten until make_blocks fills it (a Block is plain
// floats), so the threads that fill the blocks are the ones that first touch its pages.
class Blocks {
 public:
  explicit Blocks(size_t n) : data_(new Block[n]), size_(n) {}
  Block* data() { return data_.get(); }
  const Block* data() const { return data_.get(); }
  size_t size() const { return size_; }

 private:
  std::unique_ptr<Block[]> data_;
  size_t size_;
};

// The snapshots of `db` as blocks: bone vectors, padding lanes repeating the last
// snapshot. Filled by `threads` threads in equal shares.
Blocks make_blocks(const core::SnapshotDb& db, int threads = 1);

// One iteration of the camera search, with the trigonometry of its grid precomputed.
struct GridTrig {
  float dyaw[5], cdy[5], sdy[5];        // iterations >= 1: offsets from the centre and their cos/sin
  float dpitch[5], cdp[5], sdp[5];
  float yaw0[5], cy0[5], sy0[5];         // iteration 0: absolute cameras
  float pitch0[5], cp0[5], sp0[5];
  float lo, hi, clo, slo, chi, shi;      // pitch range and the trigonometry of its ends
};
GridTrig grid_trig(const CameraSearch& s, int iteration);

// The best camera of one block: per lane, over the four labellings.
struct BlockResult {
  float score[kLanes], yaw[kLanes], pitch[kLanes];
  uint8_t combo[kLanes];
};

using ScoreBlocks = void (*)(const Block* blocks, size_t count, const PreparedSketch& sketch,
                             const std::vector<GridTrig>& grids, BlockResult* out);

void score_blocks_avx2(const Block*, size_t, const PreparedSketch&, const std::vector<GridTrig>&, BlockResult*);
void score_blocks_generic(const Block*, size_t, const PreparedSketch&, const std::vector<GridTrig>&, BlockResult*);

// An upper bound, per lane, on the default cost's score (kPoints) under every camera
// the search could try, over the four labellings: what match() prunes with. With the
// drawn points F (unit size) and the snapshot's centred points X (scatter M = X X^T,
// A and B the correlations of X with the drawn x and y), any camera's rows ex, ey give
//   N = ex.A + ey.B  and  D = ex^T M ex + ey^T M ey,
// and by Cauchy-Schwarz in the M inner product, with ex horizontal (ex_y = 0),
//   N / sqrt(D) <= sqrt(A_xz^T M_xz^-1 A_xz + B^T M^-1 B).
// It needs only the moments, not the 500 cameras of the search (kernel_impl.inc).
// Lanes whose scatter is too close to singular to invert get +infinity (never pruned).
struct BlockBound {
  float bound[kLanes];
};
using BoundBlocks = void (*)(const Block* blocks, size_t count, const PreparedSketch& sketch, BlockBound* out);

void bound_blocks_avx2(const Block*, size_t, const PreparedSketch&, BlockBound*);
void bound_blocks_generic(const Block*, size_t, const PreparedSketch&, BlockBound*);

// The kernel's atan2 for y >= 0 (|error| < 1e-6 rad), exposed for tests.
float atan2_nonneg(float y, float x);

// The widest kernel this processor runs, and its name ("avx2" or "generic").
ScoreBlocks best_kernel(const char** name = nullptr);
// The bound of the same width as best_kernel().
BoundBlocks best_bound();

}  // namespace s2m::engine::cpu
