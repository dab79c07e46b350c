#pragma once
// A rotation curve as drawn (section 3.4.2.2): the query reader checks that one is an
// arc, and the curve matchers (engine/match/curve.h) compare it with the joints' real
// rotations.

#include <array>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <span>

namespace s2m::engine {

// What a drawn arc says about a rotation, in screen coordinates (x right, y up, z
// toward the viewer): the arc is read as a circle of radius Rx seen at a slant.
// PCA gives xi_x, xi_y; the arc's box in that frame has radii Rx >= Ry; Equation 3.4
// gives the depth dZ = +-sqrt(Rx^2 - Ry^2) of Ry xi_y; the axis is
// normalize(Rx xi_x x (Ry xi_y + dZ z)), one for each sign of dZ. The angle: every
// point, relative to the box centre at (u, v), is lifted to u xi_x + v xi_y +
// (v / Ry) dZ z on that circle and the signed angles between consecutive lifted points
// about the axis are summed (for arcs under half a turn this is the method's dot
// product of the two ends; the sum also reads longer arcs and the drawing's sense).
struct DrawnRotation {
  std::array<glm::vec3, 2> axis{};  // unit, the right-hand rule gives the drawn sense
  std::array<float, 2> angle{};     // radians swept, > 0
  bool valid = false;               // false: no arc (a line or a point)
};
DrawnRotation analyse_rotation_curve(std::span<const glm::vec2> points);

}  // namespace s2m::engine
