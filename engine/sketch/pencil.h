#pragma once
// Stick figures drawn as a pencil on paper would draw them, photographed: strokes
// rendered with an uneven line on grainy paper under uneven light. The image query's
// tests and benchmark draw data/sketches with it, and `eval --input image` every query
// (engine/sketch/image_strokes.h reads the drawings back). Everything is made from a seed.

#include <cstdint>
#include <glm/vec2.hpp>
#include <opencv2/core.hpp>
#include <vector>

namespace s2m::engine {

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

}  // namespace s2m::engine
