#pragma once
// One ranking of clips from a whole query (section 3.4.3): every key pose matched
// (3.4.1), several poses combined by Equation 3.5, curves (3.4.2) folded in by
// Equation 3.6.
//
// Equation 3.5, as we read it. Key poses j = 0 .. P-1 in drawn order, d_j the desired
// time of those that give one, M_j(s) the pose-matching score of snapshot s. In each
// clip we choose snapshots s_0 <= s_1 <= ... <= s_{P-1} (the drawn order; equal times
// allowed) maximising
//     M = (1 / P) sum_j M_j(s_j) G(t(s_j) - t(s_a) - (d_j - d_a)),  G(x) = exp(-x^2 / (2 sigma^2)),
// where a is the first pose with a desired time (the anchor: only time differences mean
// anything, since the user does not know where in a clip the motion lies) and G is 1
// for the anchor and for poses without a time. With fewer than two timed poses only the
// order counts. Dividing by P keeps M in [0, 1] like a single pose's score. The maximum
// is exact: for each anchor snapshot a chain of running maxima over the later poses,
// O(P n^2) for a clip of n snapshots (O(P n) when only the order counts).
//
// Equation 3.6: F = (1 - w) M + w C, C the mean of the query's curve scores, each the
// best sub-window (curve.h) of a window of +-curve_window seconds around the time its
// key pose matched in that clip, among the sub-windows that hold that time (a curve
// drawn beside a key pose shows motion through it: trailing into the pose as a comics
// motion line, or leaving it), projected by the camera that match found, the curve's
// joint relabelled by the left/right labelling that match chose. Without curves F = M.
// The pose scores of good matches differ in the third decimal while curve scores spread
// over [0, 1], so w is small: see CombineOptions::curve_weight.

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "core/database.h"
#include "engine/match/curve.h"
#include "engine/match/curve_matcher.h"
#include "engine/match/matcher.h"
#include "engine/sketch/query.h"

namespace s2m::engine {

struct CombineOptions {
  MatchOptions match;       // pose matching; per_clip is ignored
  double time_sigma = 0.5;  // seconds, Equation 3.5's Gaussian
  // w of Equation 3.6, in [0, 1]. 0.01 lifted top-1 most on `eval --with-curve` of
  // ../shared/mocap (docs/accuracy.md has the numbers); larger weights let a curve override
  // clearly better poses.
  double curve_weight = 0.01;
  double curve_window = 1.0;       // seconds either side of the matched time that curves search
  bool curve_through_pose = true;  // sub-windows must hold the matched time (curve.h anchor)
};

// Where one key pose matched in a clip.
struct PoseHit {
  int32_t snapshot = -1;     // index into the snapshot database
  float score = 0;           // M_j(s_j)
  float weight = 1;          // G(...) of Equation 3.5
  float yaw = 0, pitch = 0;  // camera, radians
  uint8_t labelling = 0;     // left/right labelling, as MatchResults::labelling
};

// Where one curve matched in a clip.
struct CurveHit {
  float score = 0;            // [0, 1]
  int32_t joint = -1;         // the clip's joint compared (the curve's, relabelled)
  double start = 0, end = 0;  // seconds from the clip's start of the best sub-window
};

struct ClipMatch {
  int32_t clip = -1;
  std::vector<PoseHit> poses;    // [key pose]
  float pose_score = 0;          // M, Equation 3.5
  std::vector<CurveHit> curves;  // [curve]
  float curve_score = 0;         // C
  float score = 0;               // F, Equation 3.6
};

// Equation 3.5 in one clip: scores[j][s] is pose j's score of the clip's snapshot s,
// times[s] its time (non-decreasing), desired[j] pose j's desired time. Returns the
// snapshot chosen for each pose (-1 for all when the clip has none) and the sum of
// weighted scores (not yet divided by P); weights[j] receives G for each pose. Ties go
// to the earlier snapshots.
struct PoseSequence {
  std::vector<int32_t> pick;
  std::vector<float> weight;
  double total = 0;
};
PoseSequence best_pose_sequence(std::span<const std::span<const float>> scores, std::span<const float> times,
                                std::span<const std::optional<double>> desired, double sigma);

// Every clip with snapshots, best first (ties to the lower clip index), from each key
// pose's scoring pass (`scored[pose]`, Matcher::score_all). `curves` may be null when
// the query has no trajectory curve; `tracks` when it has no curve at all.
std::vector<ClipMatch> rank_clips(const core::Database& db, std::span<const ScoredSnapshots> scored,
                                  const JointTracks* tracks, const CurveMatcher* curves, const Query& query,
                                  const CombineOptions& options);

// The same, scoring each key pose with `matcher` first.
std::vector<ClipMatch> search_clips(const core::Database& db, const Matcher& matcher, const JointTracks* tracks,
                                    const CurveMatcher* curves, const Query& query, const CombineOptions& options);

}  // namespace s2m::engine
