#pragma once
// The method's accuracy test (section 5.2): draw a random snapshot from a random camera,
// jitter it, query, and see whether its own clip comes back among the first n, and how
// far the top result's pose is from the true one.

#include <array>
#include <cstdint>
#include <vector>

#include "core/database.h"
#include "engine/matcher.h"

namespace s2m::engine {

inline constexpr std::array<int, 6> kSuccessRanks = {1, 2, 4, 8, 16, 32};

struct EvalOptions {
  int queries = 1000;
  std::vector<double> jitter = {0.01, 0.02, 0.05};  // fractions of the drawn figure's height
  double extremity_jitter = -1;  // hands and feet; < 0: same as the others
  double distort = 0;            // each drawn bone scaled by a factor in [1 - d, 1 + d]
  uint64_t seed = 1;
  std::vector<Cost> costs = {Cost::kVector, Cost::kAngle};
  CameraSearch search;
};

struct EvalRow {
  Cost cost;
  double jitter;
  std::array<double, kSuccessRanks.size()> success{};  // share of queries whose clip is in the first n
  double median_pose_error = 0;                          // degrees
  double share_under_15 = 0;                             // share with pose error < 15 degrees
};

// One drawn test query: the true snapshot and the 2D joints the user "drew".
struct EvalQuery {
  int32_t snapshot;
  float yaw, pitch;  // radians
  Sketch2D sketch;
};

// The query `index` of a run: the same seed gives the same queries for every cost and backend.
EvalQuery make_eval_query(const core::SnapshotDb& db, uint64_t seed, int index, double jitter,
                          double extremity_jitter, double distort);

// Mean angle in degrees between the 3D bone directions of two snapshots after the best
// rotation about the vertical axis and the best left/right labelling.
double pose_error(const core::SnapshotDb& db, int32_t a, int32_t b);

std::vector<EvalRow> evaluate(const core::SnapshotDb& db, const Matcher& matcher, const EvalOptions& options);

}  // namespace s2m::engine
