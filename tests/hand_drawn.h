#pragma once
// Strokes as a hand draws them through known points, for the stroke reader's tests:
// smooth wobble (a few low-frequency sinusoids, seeded), exact ends, uneven spacing;
// and stick figures with known joints in random plausible poses.

#include <array>
#include <glm/vec2.hpp>
#include <random>
#include <vector>

namespace s2m::testing {

// The canvas every drawing here is on (engine/sketch/query.h: canvas units, y down).
inline constexpr float kCanvasWidth = 800, kCanvasHeight = 600;
// Wobble of a steady hand: 1% of the canvas, peak per axis.
inline constexpr float kWobble = 0.01f * kCanvasWidth;

// A stroke along the polyline `through`: points 2 to 5 units apart, each moved by a
// smooth wobble (per axis, three sinusoids of wavelength 20 to 120 units, random phase,
// peaks adding up to `amplitude`) less the straight line between its values at the two
// ends, so the first and last points are exactly through.front() and through.back().
std::vector<glm::vec2> draw_through(const std::vector<glm::vec2>& through, float amplitude, std::mt19937& rng);

// A closed circle of `radius` about `centre`, starting and ending at a random point of it,
// wobbling as draw_through.
std::vector<glm::vec2> draw_circle(const glm::vec2& centre, float radius, float amplitude, std::mt19937& rng);

// A limb's true joints: root (shoulder, hip), mid (elbow, knee), end (hand, foot).
struct TrueLimb {
  glm::vec2 root, mid, end;
};

// A stick figure's true joints on the canvas (y down), upright around the canvas centre,
// its bones scaled to a standing height of `height` units and foreshortened at random.
struct TrueFigure {
  float height = 350;  // standing height, canvas units: the scale errors are measured in
  glm::vec2 pelvis, collar;
  glm::vec2 head_centre;  // the head drawn as a circle
  float head_radius = 0;
  glm::vec2 head_top;             // the head drawn as an open line from the collar
  std::array<TrueLimb, 4> limbs;  // left arm, right arm, left leg, right leg
};

// The spine leans up to 17 degrees from upright; arms start up to 12 units from the
// collar and point anywhere but within 30 degrees of down along the trunk, legs start
// as near the pelvis and point within 70 degrees of down; every limb bends by
// `min_bend_deg` to `max_bend_deg` (either way) at the elbow or knee, its two segments
// foreshortened independently as if tilted out of the picture plane at random (length
// times sqrt(1 - z^2), z uniform in -0.9..0.9: 44-100%, 89% typically), so the elbow
// is not always halfway along the stroke.
TrueFigure random_figure(std::mt19937& rng, float min_bend_deg, float max_bend_deg);

// A limb of upper and lower length (before foreshortening) from `root`, the upper
// segment at `angle` radians (canvas frame, y down) and bending by `bend` radians.
TrueLimb make_limb(const glm::vec2& root, float upper, float lower, float angle, float bend);

}  // namespace s2m::testing
