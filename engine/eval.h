#pragma once
// The method's accuracy test (section 5.2): draw a random snapshot from a random camera,
// jitter it, query, and see whether its own clip comes back among the first n, and how
// far the top result's pose is from the true one.

#include <array>
#include <cstdint>
#include <vector>

#include "core/database.h"
#include "engine/curve.h"
#include "engine/curve_matcher.h"
#include "engine/matcher.h"

namespace s2m::engine {

inline constexpr std::array<int, 6> kSuccessRanks = {1, 2, 4, 8, 16, 32};

struct EvalOptions {
  int queries = 1000;
  std::vector<double> jitter = {0.01, 0.02, 0.05};  // fractions of the drawn figure's height
  double extremity_jitter = -1;  // hands and feet; < 0: same as the others
  double distort = 0;            // each drawn bone scaled by a factor in [1 - d, 1 + d]
  uint64_t seed = 1;
  std::vector<Cost> costs = {Cost::kPoints, Cost::kAngle};
  CameraSearch search;
  // --with-curve: each query also carries the trajectory of this standard joint from the
  // query's own clip (make_eval_curve), and every row is run again with it; -1: none.
  int curve_joint = -1;
  double curve_duration = 1.0;  // seconds of trajectory drawn, centred on the query's time
  double curve_weight = 0.01;   // w of Equation 3.6 (SearchOptions::curve_weight)
  double curve_window = 1.0;    // seconds either side of the matched time searched
};

struct EvalRow {
  Cost cost;
  double jitter;
  int curve_joint = -1;  // the joint whose trajectory the queries carried; -1: pose only
  double curve_share = 0;  // share of the queries that carried one (make_eval_curve)
  std::array<double, kSuccessRanks.size()> success{};  // share of queries whose clip is in the first n
  double median_pose_error = 0;                          // degrees
  double share_under_15 = 0;                             // share with pose error < 15 degrees
};

// One drawn test query: the true snapshot and the 2D joints the user "drew".
struct EvalQuery {
  int32_t snapshot;
  float yaw, pitch;  // radians
  float height;      // of the projected figure, screen metres: what jitter is a fraction of
  Sketch2D sketch;
};

// The query `index` of a run: the same seed gives the same queries for every cost and backend.
EvalQuery make_eval_query(const core::SnapshotDb& db, uint64_t seed, int index, double jitter,
                          double extremity_jitter, double distort);

// Mean angle in degrees between the 3D bone directions of two snapshots after the best
// rotation about the vertical axis and the best left/right labelling.
double pose_error(const core::SnapshotDb& db, int32_t a, int32_t b);

std::vector<EvalRow> evaluate(const core::SnapshotDb& db, const Matcher& matcher, const EvalOptions& options);

// The trajectory the user "drew" beside query `index` (q, made by make_eval_query with
// the same seed and index): `joint`'s track in the query snapshot's clip over `duration`
// seconds centred on its time (cut at the clip's ends), at 30 samples per second,
// projected by the query's camera, y up, and jittered like the pose but as a hand
// wobbles rather than as a seismograph: offsets of exactly jitter * q.height in random
// directions at knots every kCurveKnotSeconds, linear between them. Empty when the
// window holds fewer than two samples, or when the joint's projected path is shorter
// than kCurveMinPath figure heights: nobody draws a motion line for a part at rest, and
// such a "curve" would be the jitter's own shape.
inline constexpr double kCurveKnotSeconds = 0.25;
inline constexpr double kCurveMinPath = 0.15;
std::vector<glm::vec2> make_eval_curve(const core::Database& db, const JointTracks& tracks, const EvalQuery& q,
                                       uint64_t seed, int index, int joint, double duration, double jitter);

// The test of `evaluate` on the full database; with options.curve_joint >= 0, each
// (jitter, cost) row is followed by the same queries carrying the joint's trajectory,
// ranked by Equation 3.6 (engine/combine.h) with curves matched by `curves`.
std::vector<EvalRow> evaluate(const core::Database& db, const Matcher& matcher, const JointTracks& tracks,
                              const CurveMatcher& curves, const EvalOptions& options);

}  // namespace s2m::engine
