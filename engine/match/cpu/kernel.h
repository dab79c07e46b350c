#pragma once
// The CPU backend's inner loop, compiled twice (kernel_avx2.cc with -mavx2 -mfma,
// kernel_generic.cc without) and chosen at run time, so one binary runs everywhere and
// vectorises as wide as the processor allows.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "engine/match/pose_math.h"

namespace s2m::engine::cpu {

inline constexpr int kLanes = 16;  // snapshots per block

// kLanes snapshots, [bone][lane]: the joint that ends each bone (kBoneJoint), relative
// to the pelvis, in the database's steps of core::kPositionStep metres (108 bytes a
// snapshot, half of float, which the bound's pass over every snapshot is limited by).
// Steps times the step, a power of two, and their differences (bone vectors) are exact
// in float.
struct Block {
  int16_t x[kBones][kLanes], y[kBones][kLanes], z[kBones][kLanes];
};

// Blocks whose memory is left unwritten until make_blocks fills it (a Block is plain
// int16 steps, trivially constructible: new Block[n] writes nothing), so the threads
// that fill the blocks are the ones that first touch its pages.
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

// The snapshots of `db` as blocks, padding lanes repeating the last snapshot. Filled by
// `threads` threads in equal shares.
Blocks make_blocks(const core::SnapshotDb& db, int threads = 1);

// One iteration of the camera search, with the trigonometry of its grid precomputed.
struct GridTrig {
  float dyaw[5], cdy[5], sdy[5];  // iterations >= 1: offsets from the centre and their cos/sin
  float dpitch[5], cdp[5], sdp[5];
  float yaw0[5], cy0[5], sy0[5];  // iteration 0: absolute cameras
  float pitch0[5], cp0[5], sp0[5];
  float lo, hi, clo, slo, chi, shi;  // pitch range and the trigonometry of its ends
};
GridTrig grid_trig(const CameraSearch& s, int iteration);

// The best camera of one block: per lane, over the four labellings.
struct BlockResult {
  float score[kLanes], yaw[kLanes], pitch[kLanes];
  uint8_t labelling[kLanes];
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
//   N / sqrt(D) <= sqrt(A_xz^T M_xz^-1 A_xz + B^T M^-1 B) = sqrt(|Kxz A_xz|^2 + |K B|^2)
// with K = L^-1 for the Cholesky factor M = L L^T (and Kxz that of M's x-z block). M and
// so K depend on the snapshot and on which joints were drawn, not on where: Whitening
// holds them per snapshot for one set of weights, built once (invert_blocks), and a
// query's bound needs only A and B (kernel_impl.inc). Lanes whose scatter is too close
// to singular to whiten in float get +infinity (never pruned).
struct Whitening {
  float k00[kLanes], k10[kLanes], k11[kLanes], k20[kLanes], k21[kLanes], k22[kLanes];  // K, lower triangle
  float m10[kLanes], m11[kLanes];                                                      // Kxz = [[k00, 0], [m10, m11]]
  float fallback[kLanes];  // 0, or +infinity where no bound is known
};
using InvertBlocks = void (*)(const Block* blocks, size_t count, const float* weight, Whitening* out);

struct BlockBound {
  float bound[kLanes];
};
// whitening[c]: the whitening of blocks[0, count) for labelling c's weights.
using BoundBlocks = void (*)(const Block* blocks, const Whitening* const* whitening, size_t count,
                             const PreparedSketch& sketch, BlockBound* out);

void invert_blocks_avx2(const Block*, size_t, const float*, Whitening*);
void invert_blocks_generic(const Block*, size_t, const float*, Whitening*);
void bound_blocks_avx2(const Block*, const Whitening* const*, size_t, const PreparedSketch&, BlockBound*);
void bound_blocks_generic(const Block*, const Whitening* const*, size_t, const PreparedSketch&, BlockBound*);

// The kernel's atan2 for y >= 0 (|error| < 1e-6 rad), exposed for tests.
float atan2_nonneg(float y, float x);

// The widest kernel this processor runs, and its name ("avx2" or "generic").
ScoreBlocks best_kernel(const char** name = nullptr);
// The bound and its whitening of the same width as best_kernel().
BoundBlocks best_bound();
InvertBlocks best_invert();

}  // namespace s2m::engine::cpu
