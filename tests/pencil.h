#pragma once
// Stick figures drawn as a pencil on paper would draw them, photographed, for the image
// query's tests and benchmark (engine/image_strokes.h): the strokes of a sketch JSON
// (data/sketches/) rendered with an uneven line on grainy paper under uneven light.
// Everything is made from a seed at run time; no image is stored.

#include <array>
#include <cstdint>
#include <glm/vec2.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "engine/query.h"

namespace s2m::testing {

// How one drawing looks; pencil_style(seed) draws one at random within the ranges noted.
struct PencilStyle {
  double scale = 1.0;        // image pixels per canvas unit (0.8-1.6)
  double width = 3.0;        // mean line width, image pixels (1.5-5)
  double width_swing = 0.3;  // +- share the width varies along a stroke (0-0.4)
  double ink = 90;           // darkest grey of the line (40-130), paper 255 = white
  double paper = 225;        // paper grey (200-240)
  double grain = 6;          // paper noise, grey levels standard deviation (2-9)
  int gaps = 1;              // breaks per stroke where the pencil lifted (0-2)
  double gap = 3.0;          // length of a break, image pixels (1-1.2 line widths + 2)
  double blur = 0.8;         // Gaussian blur sigma, image pixels (0.3-1.3): focus
  double light = 0.3;        // darkening from the lit corner to the far one (0-0.45)
  double light_angle = 0;    // the light's direction, radians
  uint32_t seed = 0;
};
PencilStyle pencil_style(uint32_t seed);

// The strokes (canvas units, y down) on a canvas of canvas_w x canvas_h, as an 8-bit grey
// image of (canvas * style.scale) pixels.
cv::Mat draw_pencil(const std::vector<std::vector<glm::vec2>>& strokes, double canvas_w, double canvas_h,
                    const PencilStyle& style);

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
