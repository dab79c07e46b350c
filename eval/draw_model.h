#pragma once
// How a person draws a pose as strokes: the query model of `eval --input strokes`.
//
// An animator looks at a pose (here: a frame of a clip seen from a camera) and draws a
// stick figure in six strokes, in the order the method asks for (section 3.3): spine,
// head, two arms, two legs, each stroke labelled with its part. What we model, and why:
//
// - Projection, then foreshortening as people draw it. A bone pointing at the viewer
//   projects short; people draw such a bone longer than its projection, because they
//   know how long an arm is (under-foreshortening). Each bone's drawn length is
//   projected + foreshortening * (true 3D length - projected), along its projected
//   direction: 0 draws the exact projection, 1 every bone at its full length. This is a
//   modelling assumption, not a measurement; 0.3 is the default.
// - Rough proportions: every bone then scaled by a factor in [1 - distort, 1 + distort],
//   its children carried along (as the joint input's --distort).
// - Strokes through the joints the extractor (engine/sketch/query.h extract_skeleton) reads:
//   spine pelvis -> lower spine -> upper spine -> collar; arms shoulder -> elbow -> hand
//   and legs hip -> knee -> foot (the extractor puts the shoulder or hip at the stroke's
//   start; with `limbs_from_trunk` arms start at the collar and legs at the pelvis, as
//   many people draw a stick figure: the extractor then reads the collar as the
//   shoulder); nobody draws the wrist (hand dummy), so an arm bends only at the elbow.
//   The head is a circle from the chin (upper neck) to the crown (head joint) with
//   probability head_circle_share, else an open line collar -> lower neck -> upper
//   neck -> head.
// - Direction: the spine and an open head line are drawn either way (even odds), a
//   circle clockwise or not from a random start; limbs are drawn outward from the body,
//   except with probability inward_share from the hand or foot in.
// - Ends that overshoot or stop short: each end of an open stroke moves along its end
//   segment by a factor in [-end_error, end_error] of that segment's length; a circle
//   sweeps 360 degrees * (1 + a factor in [-end_error, end_error]).
// - A hand's wobble, not white noise: offsets of exactly wobble * the figure's height,
//   in random directions, at knots every kWobbleKnot figure heights along the stroke,
//   blended smoothly between knots (smoothstep): low-frequency, continuous, with a
//   continuous slope. The figure's height is that of the true projection.
// - Missing parts: parts in `drop` are not drawn (the spine is always drawn: the
//   extractor needs it).
//
// The figure is drawn on a canvas as the sketch pad has it (y down), kCanvasHeight
// units tall, centred at (kCanvasHeight, 0.75 * kCanvasHeight). Same pose, camera,
// options and seed: the same strokes.

#include <array>
#include <cstdint>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <vector>

#include "core/skeleton.h"
#include "engine/sketch/query.h"

namespace s2m::engine {

inline constexpr float kCanvasHeight = 400.0f;  // the drawn figure's height, canvas units
inline constexpr float kWobbleKnot = 0.15f;     // figure heights of stroke between wobble knots
inline constexpr float kStrokeStep = 0.01f;     // figure heights between a stroke's points

struct DrawOptions {
  double wobble = 0.01;         // fraction of the figure's height
  double distort = 0.0;         // each bone scaled by [1 - d, 1 + d]
  double end_error = 0.1;       // ends overshoot or stop short by up to this share of the end segment
  double foreshortening = 0.3;  // share of a bone's lost projected length that is drawn anyway
  double head_circle_share = 0.7;
  double inward_share = 0.2;      // limbs drawn from the hand or foot towards the body
  bool limbs_from_trunk = false;  // arms from the collar, legs from the pelvis
  std::array<bool, 6> drop{};     // [Part]: not drawn
};

struct DrawnFigure {
  std::vector<Stroke> strokes;                   // in drawing order, each with its part; canvas units, y down
  std::array<glm::vec2, core::kJoints> truth{};  // the exact projection on the same canvas, y down
  // The figure the strokes are drawn through, before ends and wobble: foreshortening as
  // drawn and rough proportions applied; same canvas.
  std::array<glm::vec2, core::kJoints> drawn{};
  float height = 0;  // of the true projection, canvas units (kCanvasHeight)
  float scale = 0;   // canvas units per metre
};

// Draws `pose` ([joint], metres, y up) seen from the camera at (yaw, pitch), radians
// (engine/match/pose_math.h camera_axes).
DrawnFigure draw_figure(const core::JointPositions& pose, float yaw, float pitch, const DrawOptions& options,
                        uint64_t seed);

}  // namespace s2m::engine
