#pragma once
// A query: one or more key poses drawn on a canvas, each as strokes or as joint
// positions, turned into 2D skeletons of the standard joints.
//
// Query file (JSON):
//   { "width": 800, "height": 600,            canvas size, y grows downward
//     "poses": [ { "time": 0.0,               optional, seconds
//                  "strokes": [ { "part": "spine", "points": [[x, y], ...] }, ... ] },
//                { "joints": { "pelvis": [x, y], "collar": [x, y], ... } } ],
//     "curves": [ { "kind": "trajectory",     optional; or "rotation"
//                   "joint": "right_hand",    optional, see Curve::joint
//                   "pose": 0,                optional, the key pose it starts from
//                   "points": [[x, y], ...] } ] }   optional
// Parts: spine, head, arm (left_arm, right_arm), leg (left_leg, right_leg). "part" is
// optional: strokes without it are recognised from the figure's shape (read_parts below),
// in any drawing order and either direction. Key poses come in time order: a pose's
// "time" may not be before an earlier pose's.

#include <array>
#include <glm/vec2.hpp>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/skeleton.h"

namespace s2m::engine {

// A 2D skeleton: screen positions with y up (the canvas's y flipped), in canvas
// units. Joints that were not drawn are absent.
struct Sketch2D {
  std::array<glm::vec2, core::kJoints> joints{};
  std::array<bool, core::kJoints> present{};
};

enum class Part { kSpine, kHead, kLeftArm, kRightArm, kLeftLeg, kRightLeg };

struct Stroke {
  // The part the stroke became. After parse_query every stroke has its final part,
  // whether the query named it or read_parts recognised it.
  Part part = Part::kSpine;
  // True when the query gave "part" for this stroke; a bare "arm" or "leg" counts as
  // given (the kind was named), its side then follows the rule of read_parts.
  bool part_given = false;
  std::vector<glm::vec2> canvas_points;  // canvas units, y down, as drawn (a Curve's points are y up)
};

// A line drawn where the figure's feet stand (engine/rank/ground.h): two points, sketch units,
// y up, as Sketch2D.
struct GroundLine {
  glm::vec2 a{}, b{};
};

struct KeyPose {
  std::optional<double> time;   // desired time, seconds
  std::vector<Stroke> strokes;  // in drawing order, each with its final part; empty when given as joints
  Sketch2D skeleton;
  std::optional<GroundLine> ground;  // "ground" of the query: none when not drawn
};

// A joint curve drawn beside a key pose (section 3.4.2): the path the joint travels
// (trajectory) or the arc its bone sweeps as it turns (rotation).
enum class CurveKind { kTrajectory, kRotation };
const char* to_string(CurveKind k);
// "spine", "head", "left_arm", "right_arm", "left_leg", "right_leg".
const char* to_string(Part p);

struct Curve {
  CurveKind kind = CurveKind::kTrajectory;
  // The standard joint (core/skeleton.h) whose motion it shows; for a rotation, the
  // joint's own bone (from its parent to it) is the one that turns. When the query
  // leaves "joint" out, the joint of the pose's sketch nearest the curve's last drawn
  // point: comics artists draw motion lines trailing behind the moving part, so the
  // line ends at it (SMACC, section 4.1).
  int joint = -1;
  bool joint_inferred = false;
  int pose = 0;                   // index into Query::poses
  std::vector<glm::vec2> points;  // as Sketch2D: canvas units, y up (a Stroke's canvas_points flipped)
};

struct Query {
  double width = 0, height = 0;
  std::vector<KeyPose> poses;
  std::vector<Curve> curves;
  // Several key poses or any curve: the answer is a ranking of clips (Equations 3.5 and
  // 3.6) beside each pose's own; else one pose's ranking of snapshots.
  bool combined() const { return poses.size() > 1 || !curves.empty(); }
};

// The joint of `sketch` (hand dummies aside) nearest `point` (y up), ties to the lower
// joint index; -1 when the sketch has no joint.
int nearest_joint(const Sketch2D& sketch, const glm::vec2& point);

// How far from the collar or the pelvis a part may attach (read_parts), as a share of
// the figure's reach: the spine's length, or half the longest open stroke when that is
// more (a spine drawn short, turned towards the viewer). kPartAttach reads hand-drawn
// figures whose limbs start at the shoulders and hips, apart from the spine; an image's
// strokes meet where the ink does, so image_query first reads with kTightAttach.
inline constexpr float kPartAttach = 1.0f;
inline constexpr float kTightAttach = 0.5f;

// Parses and checks a query; throws core::InputError naming `file` and the field at
// fault ("poses[0].strokes[2]: needs at least two points, has 1"). `attach`: read_parts.
Query parse_query(const nlohmann::json& j, const std::string& file, float attach = kPartAttach);
Query read_query(const std::string& path);

// What a stroke of the query names itself: nothing (recognised from the figure), one
// part, or only its kind ("arm", "leg": the side is left to read_parts).
enum class Named { kNothing, kPart, kArm, kLeg };
struct StrokeName {
  Named named = Named::kNothing;
  Part part = Part::kSpine;  // when named == kPart
};

// Gives every stroke its part (and part_given), keeping the parts the query named and
// recognising the rest from the figure's shape; `names` runs parallel to `strokes`.
// Throws core::InputError naming `where`.strokes[k] for a stroke that cannot be placed.
//   1. Head: the one loop, a closed stroke (ends within a quarter of its length of each
//      other) about as wide as long (principal axes within 2:1; a limb folded back on
//      itself is closed but thin). Two loops, or one beside a named head, cannot be placed.
//   2. Every reading of the other strokes is tried: each stroke not named as the spine,
//      either of its ends the collar (the end nearer a known head), every other stroke
//      attached at the collar (arms, at most one open head) or at the pelvis (legs),
//      within the parts still free. A stroke's attachment is its end nearer that point
//      (any point of a loop); a stroke with one end on the spine and the other well off
//      it attaches where it leaves the spine.
//   3. When one stroke more than the free arms is at the collar and the head is free,
//      the most head-like of them is an open head: the short stroke on top of the spine,
//      carrying it on (least length / spine length + 2 (1 - cos a), a its turn from the
//      direction of the spine's upper third).
//   4. The reading kept attaches its parts most closely: least sum of the attachment
//      distances, plus the open head's unlikeness (in spine lengths), plus how far the
//      collar (pelvis) lies from the midpoint of the two arms' (legs') starts, plus a
//      little for the collar below the pelvis on the canvas (engine/sketch/query.cc kHeadShape).
//   5. A part of it farther than `attach` times the figure's reach (the spine's length,
//      or half the longest open stroke when that is more) from where it attaches cannot
//      be placed, a loop head too; so cannot a stroke that starts at the other end of the
//      spine when that end was full (three legs at the pelvis: the last drawn is named).
//   6. Left and right: the method tries all four left/right labellings (matcher.h), so
//      only consistency matters. Named sides are kept; the other arms (legs) take the
//      free sides in drawing order, left first.
// A whole figure drawn in the guided order (spine, head, arm, arm, leg, leg) reads as
// that order did. Geometry cannot tell every partial figure apart: readings that cost
// the same keep the earlier drawn spine, and an open head is recognised only where a
// stroke too many for the arms starts at the collar (draw the head closed, or name it,
// otherwise).
void read_parts(std::vector<Stroke>& strokes, const std::vector<StrokeName>& names, const std::string& where,
                float attach = kPartAttach);

// Whether the spine's first point is the collar (its upper end), from the strokes known
// to be the head (may be null), arms and legs: the end nearer the head; else the end the
// arms attach to and the legs do not (sums of their nearer ends' distances); else the
// upper end on the canvas. What extract_skeleton orients the spine by, once read_parts
// has given every stroke its part.
bool collar_is_front(const std::vector<glm::vec2>& spine, const Stroke* head, const std::vector<const Stroke*>& arms,
                     const std::vector<const Stroke*>& legs);

// A limb stroke, points from its attachment (shoulder, hip) to its far end (hand, foot),
// read as two straight segments meeting at the elbow (knee): of the stroke's points
// resampled evenly by arc length (65), the break is the one between 10% and 90% of the
// way along minimising the sum of squared distances of the points before it to the
// segment from the first point to the break, and of the points after it to the segment
// from the break to the last point. A least-squares fit over the whole stroke, so a
// wobble of the hand, however sharp, does not pass for an elbow (the sharpest turn did).
// The stroke is straight, and the joint sits halfway along (the standard skeleton's
// bone-length ratio), unless two segments fit it clearly better than the one straight
// line between its ends: the RMS distance of the points must drop by kMinBendGain of
// the stroke's length, which is what a clean 20-degree bend halfway along gains
// (sin(10 deg) / (2 sqrt 3) = 0.050), the threshold the sharpest-turn rule had.
// Measured on strokes drawn through known joints with 1%-of-canvas wobble
// (tests/stroke_reader_test.cc), mean elbow/knee error in figure heights: 0.025 for
// limbs bent under 30 degrees, 0.024 for 30-90, 0.018 for 90-150; the sharpest turn
// gave 0.067, 0.039 and 0.019. On limbs bent under 90 degrees the fit is no better than
// putting every elbow halfway (0.023-0.025): there the wobble, more than the method,
// sets the error.
struct LimbFit {
  glm::vec2 joint{0.0f};  // the elbow (knee), in the stroke's units: a point of the stroke
  float at = 0.5f;        // arc-length fraction (0..1) of the stroke at the break
  bool bent = false;      // false: straight, joint at the bone-length ratio
};
inline constexpr float kMinBendGain = 0.05f;
LimbFit fit_limb(const std::vector<glm::vec2>& limb);
// The point `t` (0..1) of the way along polyline `p` by arc length (its first point when
// it has no length): how the reader places points along strokes.
glm::vec2 point_along(const std::vector<glm::vec2>& p, float t);

// Stroke-based skeleton extraction (section 3.3 of the method), from strokes with their
// parts: four points evenly along the spine (pelvis, lower spine, upper spine, collar,
// the collar chosen by collar_is_front); lower neck, upper neck and head along the head
// stroke (a closed head stroke is a circle: head at its centre); hips at the end of the
// leg strokes nearer the pelvis; shoulders at the end of the arm strokes that puts the two
// shoulders either side of the collar and near it, favouring the drawn first point (a
// hand folded onto the chest can lie nearer the collar than its shoulder; engine/sketch/query.cc
// orient_arms); elbows and knees by fit_limb; the hand dummy two
// thirds of the way along the stroke from the elbow's break to the hand; hands and feet
// at the far end. `where` prefixes error messages.
Sketch2D extract_skeleton(const std::vector<Stroke>& strokes, const std::string& where);

// Parses a part name ("spine", "head", "arm", "left_arm", ...); nullopt if unknown.
std::optional<Part> parse_part(const std::string& name);

}  // namespace s2m::engine
