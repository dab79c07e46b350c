#pragma once
// The ground line: a line a key pose may draw where the figure's feet stand (issue 13,
// part 5). A stick figure alone does not say how high it is: a crouch with the feet
// drawn close under the pelvis and a tuck jump can draw alike, and a leg lifted towards
// the camera looks like a leg standing further back. The line does: the lower foot on
// it means standing, both feet above it airborne, and the pelvis's height over it tells
// a crouch from a stand or a jump. The database has what the line is compared with,
// each frame's pelvis height in the world.
//
// Model. Each clip's ground level is the level its lower ankle reaches at its 5th percentile
// over the clip's snapshots (robust to a capture's own ground offset and to a few
// frames with a foot through the ground), less kAnkleHeight, the ankle's height over the
// sole. The drawn line is the ground under the snapshot's support foot (the lower one in
// the world) seen through the matched camera: an orthographic camera has no roll, so
// the ground point under a foot projects onto a horizontal screen line. What the line
// says is the clearance of the lower drawn foot over it (the pelvis's height when no
// leg is drawn), in units of the figure's size (the root mean square distance of its
// compared points from their centroid, as the points cost normalises them); the
// snapshot's is the same through its camera. Measured from the foot, the clearance does
// not depend on how long the legs were drawn: standing is about 0.2 (the ankle over the
// sole), a jump's peak 0.5 to 1.5. Every score loses
//     weight * max(0, |drawn - predicted| - kGroundTolerance)^2,
// so the line only ever lowers scores, and only of poses whose clearance disagrees with
// it by more than a drawing's error: airborne poses for a figure standing on the line,
// grounded ones for a figure drawn above it.
//
// Measured (docs/accuracy.md): leave-one-subject-out, strokes, at characteristic poses
// a jump's peak brings a jump among the first 4 results for 43% of queries against 6%
// without the line; the pose error of those first results rises, because other
// subjects' airborne poses differ more from the drawn one than the standing poses that
// look like it. The line is the user's to draw; without it nothing changes.

#include <cstdint>
#include <optional>
#include <vector>

#include <glm/vec2.hpp>

#include "core/database.h"
#include "engine/match/matcher.h"
#include "engine/sketch/query.h"

namespace s2m::engine {

inline constexpr float kAnkleHeight = 0.08f;      // metres from the sole to the ankle joint
inline constexpr double kGroundWeight = 0.5;      // the default weight of the ground term
inline constexpr double kGroundTolerance = 0.15;  // figure sizes of clearance error that cost nothing

// Per snapshot: the pelvis's height over its clip's ground level, metres (NaN for a snapshot
// whose clip has none: the ground term then leaves it alone). Reads the root positions.
std::vector<float> pelvis_heights(const core::Database& db);

// The ground level of one clip, metres, world y (see the model above).
float clip_ground_level(const core::Database& db, int32_t clip);

// The pelvis's height over its clip's ground level at `frame` of `clip`, metres.
float frame_pelvis_height(const core::Database& db, int32_t clip, int32_t frame);

// The drawn pelvis's height over `ground` (the line through its two points, sketch
// units, y up), measured vertically, in units of the drawn figure's size.
double drawn_ground_height(const Sketch2D& sketch, const GroundLine& ground);

// The same for snapshot `s` through camera (yaw, pitch) with labelling `labelling`, compared
// with the sketch's drawn points; NaN when its height is unknown.
double predicted_ground_height(const core::SnapshotDb& db, const std::vector<float>& heights, const Sketch2D& sketch,
                               int32_t s, float yaw, float pitch, int labelling);

// Every score of `scored` (a pass over `db` for `sketch`) lowered by the ground term.
void apply_ground(ScoredSnapshots& scored, const core::SnapshotDb& db, const std::vector<float>& heights,
                  const Sketch2D& sketch, const GroundLine& ground, double weight = kGroundWeight);

}  // namespace s2m::engine
