#pragma once
// Pose matching (section 3.4.1 of the method): every snapshot is projected with an
// orthographic camera found by an adaptive search, compared with the sketch, and the
// best k come back. One interface, three backends: the literal reference (Algorithm 3
// as written, single-threaded), the CPU backend (all cores, vectorised) and the Vulkan
// compute backend. The reference defines the answer; the others must agree with it.

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/database.h"
#include "engine/sketch/query.h"

namespace s2m::engine {

// How a projected snapshot is compared with the sketch.
enum class Cost {
  // Equation 3.2 with the Table 4.1 weights: the weighted mean angle between drawn and
  // projected parent-relative bone vectors. Score = 1 - mean angle / pi.
  kAngle,
  // Default. The drawn figure and the projected snapshot compared as two point sets:
  // the pelvis and the 18 joints ending a compared bone, each set moved to its centroid
  // and scaled to unit size, every drawn joint weighted alike; score = the cosine
  // between the two stacked position vectors, i.e. sqrt(1 - the least-squares residual
  // after the best scale). A joint's jitter moves one point instead of turning two
  // bones, so short bones (hips, neck, clavicles) stop adding noise; only the
  // drawing's own proportions are used, never a bone length of ours.
  kPoints,
};

const char* to_string(Cost c);
bool parse_cost(const std::string& name, Cost& out);

// The adaptive camera search of Algorithm 3, extended to pitch. Iteration 0 tries five
// yaws 72 degrees apart (0, 72, ..., 288) and five pitches evenly over
// [pitch_min, pitch_max]: a 5 x 5 grid. Each later iteration tries a 5 x 5 grid centred
// on the best camera so far with both spacings divided by `shrink`, pitches clamped to
// the range. With shrink 3 the five new yaws span two thirds of the old spacing on
// either side, more than the half that holds the optimum of a smooth cost, and five
// iterations end at a yaw spacing of 72 / 81 = 0.89 degrees and a pitch spacing of
// 0.2 degrees. Each of the four left/right labellings is searched on its own.
struct CameraSearch {
  int iterations = 5;
  float shrink = 3.0f;
  // Radians above the horizon (-10 and 55 degrees), written as the degrees are
  // converted everywhere so that every backend builds the same grid.
  float pitch_min = -10.0f * static_cast<float>(M_PI / 180.0);
  float pitch_max = 55.0f * static_cast<float>(M_PI / 180.0);
};

struct MatchOptions {
  Cost cost = Cost::kPoints;
  CameraSearch search;
  bool per_clip = true;  // the best snapshot of each clip, else every snapshot
  // Clips match() leaves out (excluded_clips[clip] != 0), as a text filter or eval's
  // leave-one-subject-out do: their snapshots neither count towards the k-th best nor
  // are returned. Null: every clip. score_all() ignores it. The CPU backend keeps its
  // bounds with it; the others select from their whole scoring pass.
  const std::vector<uint8_t>* excluded_clips = nullptr;
};

// The top k, best first, padded with snapshot = -1 when there are fewer than k.
struct MatchResults {
  std::vector<int32_t> snapshot;   // index into the snapshot database
  std::vector<float> score;        // similarity in [0, 1], 1 = identical
  std::vector<float> yaw;          // camera yaw, radians in [0, 2 pi)
  std::vector<float> pitch;        // camera pitch, radians above the horizon
  std::vector<uint8_t> labelling;  // bit 0: arms swapped, bit 1: legs swapped

  size_t size() const { return snapshot.size(); }
  void resize(size_t k);
};

// Every snapshot's best camera and its score, as a scoring pass finds them before any
// selection: what combining several key poses (Equation 3.5) needs.
struct ScoredSnapshots {
  std::vector<float> score;        // [snapshot], similarity in [0, 1]
  std::vector<float> yaw;          // [snapshot], radians (not yet wrapped to [0, 2 pi))
  std::vector<float> pitch;        // [snapshot], radians
  std::vector<uint8_t> labelling;  // [snapshot], left/right labelling as MatchResults::labelling

  size_t size() const { return score.size(); }
  void resize(size_t n) {
    score.resize(n);
    yaw.resize(n);
    pitch.resize(n);
    labelling.resize(n);
  }
};

class Matcher {
 public:
  virtual ~Matcher() = default;
  // Scores every snapshot against the sketch and returns the best k of the clips not
  // excluded (options.excluded_clips), best first; ties go to the lower snapshot index.
  virtual MatchResults match(const Sketch2D& sketch, int k, const MatchOptions& options) const = 0;
  // The score and best camera of every snapshot (options.per_clip is ignored): the pass
  // match() selects from, read back whole.
  virtual ScoredSnapshots score_all(const Sketch2D& sketch, const MatchOptions& options) const = 0;
  // "reference", "cpu" or "vulkan (<device name>)".
  virtual std::string name() const = 0;
};

enum class Backend { kReference, kCpu, kVulkan, kAuto };
bool parse_backend(const std::string& name, Backend& out);

// The Vulkan backend's match() returns at most this many results.
inline constexpr int kVulkanMaxResults = 1024;

// Creates a matcher over `db` (which must outlive it) able to return `max_results`
// results. kAuto tries Vulkan and falls back to the CPU, writing why to `note` when
// given; past kVulkanMaxResults it uses the CPU and says so. kVulkan throws
// std::runtime_error with the reason when no Vulkan device can be used, or when
// `max_results` is past its limit.
std::unique_ptr<Matcher> make_matcher(const core::SnapshotDb& db, const core::MotionDb& motion, Backend backend,
                                      std::string* note = nullptr, int max_results = 0);

}  // namespace s2m::engine
