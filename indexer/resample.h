#pragma once
// Choosing the key poses of a clip that go into the snapshot database.

#include <vector>

#include "core/database.h"
#include "indexer/builder.h"

namespace s2m::indexer {

// Frames of `clip` to keep as snapshots, ascending.
//
// kTime (Algorithm 1): one frame every 1/snapshot_rate seconds.
//
// kAngle (Algorithm 2, made precise): candidate poses are taken every 1/snapshot_rate
// seconds. A pose is described by the 3D directions of its weighted bones
// (core::kMatchWeight > 0), with the clip's heading removed (the hip line is turned
// to the x axis), since cameras are searched around the vertical axis anyway. Let
// A = the largest angle any weighted bone has turned since the last kept pose, and
// a_min = angle_threshold / 6. A candidate is kept when
//   - it is the first or the last, or
//   - A >= angle_threshold (the pose has changed enough), or
//   - a limb bone (weight >= 0.08: knees, feet, elbows, hands) reverses its motion
//     there, i.e. Equation 3.1's sgn(v_t, v_t+1) = 0 for its direction's first
//     derivative v, and A >= a_min: the extreme poses (a walk's contact and passing
//     poses) are kept even when the pose has not yet turned by the threshold, or
//   - time_threshold seconds have passed since the last kept pose and A >= a_min, so
//     slow motion is still sampled while a held pose is not repeated.
std::vector<int> resample(const StandardClip& clip, const core::ResampleParams& params);

// The stored positions (core::SnapshotDb::positions) of the frames `kept` of `clip`,
// kStoredPerSnapshot values each. Throws InputError naming the clip's file, the frame
// and the joint when a joint lies farther from the pelvis than core::kPositionReach
// (a rig in the wrong unit).
std::vector<int16_t> stored_positions(const StandardClip& clip, const std::vector<int>& kept);

}  // namespace s2m::indexer
