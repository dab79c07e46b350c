#pragma once
// The image query's tests and benchmark (engine/sketch/image_strokes.h): the sketches of
// data/sketches drawn in pencil (engine/sketch/pencil.h) at run time, no image stored, and how
// far the joints read from a drawing lie from the sketch's own.

#include <array>
#include <cstdint>
#include <glm/vec2.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "engine/sketch/pencil.h"
#include "engine/sketch/query.h"

namespace s2m::testing {

using engine::draw_pencil;
using engine::pencil_style;
using engine::PencilStyle;

// Every key pose drawn as strokes in the sketch JSONs of `dir` (data/sketches): its
// name ("walk", "two_poses#1"), the pose alone as a query (curves left out), and its
// strokes as drawn (canvas units, y down). Sorted by name.
struct SketchFigure {
  std::string name;
  engine::Query query;
  std::vector<std::vector<glm::vec2>> strokes;
};
std::vector<SketchFigure> sketch_figures(const std::string& dir);

// How far the joints read from a drawing (`got`, image pixels) lie from the sketch's own
// (`want`, canvas units), the image being the canvas times `scale`: the mean distance of
// the compared joints (those of a matching weight) present in both, as a share of
// `want`'s height, each side's arm and leg in the better labelling (the search tries
// both, and an image has no drawing order to take sides from). Per joint into
// `per_joint` (-1 where a joint is absent); 1 when no joint is shared.
double joint_error(const engine::Sketch2D& want, const engine::Sketch2D& got, double scale,
                   std::array<double, core::kJoints>* per_joint = nullptr);

}  // namespace s2m::testing
