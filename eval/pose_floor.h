#pragma once
// The library floor of an accuracy test: the smallest pose error (eval/eval.h
// pose_error) of any snapshot of the searched database against a query's true 3D pose,
// i.e. the best answer any matcher could give from these snapshots.
//
// pose_error costs a few hundred microseconds per snapshot, too slow for every snapshot
// of a database per query; this finds the same minimum, exactly, by ruling pairs
// (snapshot, labelling) out with lower bounds. With u_k the query's unit bone
// directions and v_k the snapshot's (relabelled), the cosine of bone k after a turn of
// the snapshot by `yaw` about the vertical is, in closed form,
//   cos t_k(yaw) = a_k + b_k cos(yaw) + c_k sin(yaw) = a_k + r_k cos(yaw - phi_k),
//   a_k = u.y v.y,  b_k = u.x v.x + u.z v.z,  c_k = u.x v.z - u.z v.x,  r_k = |(b_k, c_k)|.
// Lower bounds of the mean angle over every yaw, cheapest first:
//   - cosine sum: S* = sum a + |(sum b, sum c)| is the largest sum of cosines, and every
//     angle has t >= kAngleBound (2 - 2 cos t), so mean t >= 2 kAngleBound (1 - S* / n);
//   - elevation: no turn about the vertical changes a bone's elevation, so bone k is at
//     least |asin(u.y) - asin(v.y)| off;
//   - yaw intervals: over each of kCoarseIntervals (then kFineIntervals) equal yaw
//     intervals, each bone at its own best yaw within the interval (the one nearest
//     phi_k); the least interval sum.
// Pairs are tried best first by S* (the closed-form best yaw's cosine sum, which puts
// the floor's pair at or near the top), each pair's bounds are checked against the best
// error found so far, and pose_error_labelled runs only on pairs no bound rules out.
// The bounds are computed in double and pose_error in float; kBoundSlack covers the
// difference, so the result equals the least pose_error over the searched snapshots.

#include <cstdint>
#include <glm/vec3.hpp>
#include <vector>

#include "core/database.h"
#include "engine/match/pose_math.h"
#include "eval/eval.h"

namespace s2m::engine {

inline constexpr double kAngleBound = 0.6899;  // below min acos(x) / (2 - 2x) over [-1, 1) = 0.69003
inline constexpr int kCoarseIntervals = 12;
inline constexpr int kFineIntervals = 36;
inline constexpr int kFirstExact = 8;  // pairs with the largest S* evaluated before any pruning

struct FloorResult {
  double error = 180;     // degrees; 180 when every snapshot is excluded
  int32_t snapshot = -1;  // the snapshot that reaches it (the first in S* order among equals)
  int evaluated = 0;      // pairs (snapshot, labelling) on which pose_error_labelled ran
};

class PoseFloor {
 public:
  // Keeps the unit bone directions and elevations of every snapshot of `db` (which must
  // outlive it).
  explicit PoseFloor(const core::SnapshotDb& db);

  // The floor for the true pose `truth` over the snapshots whose clip is not excluded
  // (excluded_clip[clip] != 0; empty: none is).
  FloorResult floor(const core::JointPositions& truth, const std::vector<uint8_t>& excluded_clip) const;

 private:
  const core::SnapshotDb& db_;
  std::vector<glm::vec3> dir_;                      // [snapshot * kBones + bone], unit, as pose_error normalises
  std::vector<double> elevation_;                   // [snapshot * kBones + bone], radians, asin of dir_.y
  std::array<std::array<int, kBones>, 4> relabel_;  // [labelling][bone]: the bone it reads under that labelling
};

}  // namespace s2m::engine
