#pragma once
// The image query (engine/sketch/image_strokes.h, engine/sketch/pencil.h) lives in its own shared
// library, libs2m_image.so, which the program loads the first time a command reads a
// drawing on paper: linked in, OpenCV's image codecs and contrib load about 140 shared
// libraries (GDAL and its formats) at every start of every command, and resolving their
// symbols was a third of a one-shot query's time (docs/speed-and-scale.md).
// Tests and benchmarks link the library directly.

#include <cstdint>
#include <glm/vec2.hpp>
#include <optional>
#include <string>
#include <vector>

#include "engine/sketch/query.h"

namespace s2m::engine {

// The strokes traced from a drawing (image_strokes.h trace_strokes), image pixels, y down.
struct ImageStrokes {
  int width = 0, height = 0;
  std::vector<std::vector<glm::vec2>> strokes;
  double line_width = 0;  // the ink's mean width, image pixels
};

// A drawing read: the strokes traced from it and the query they make.
struct ImageReading {
  ImageStrokes traced;
  Query query;
};

struct ImageFunctions {
  // An image file read (read_image), traced (trace_strokes) and read into a query
  // (image_query). With `debug_png` given, what was read is drawn over the drawing into
  // that file (draw_reading), the strokes uncoloured when the stroke reader fails, before
  // its error is thrown.
  ImageReading (*read_file)(const std::string& path, const std::string& debug_png);
  // The same from an image's bytes (an upload), errors naming `where`.
  ImageReading (*read_bytes)(const std::string& bytes, const std::string& where);
  // read_pencil_drawing (image_strokes.h): eval --input image.
  std::optional<Sketch2D> (*read_pencil_drawing)(const std::vector<std::vector<glm::vec2>>& strokes, uint32_t seed);
};

// The sides a drawing on paper may have, pixels (engine/sketch/image_strokes.h reads it).
inline constexpr int kMinImageSide = 32;     // pixels, either side
inline constexpr int kMaxImageSide = 12000;  // pixels, either side

// Sets OPENCV_IO_MAX_IMAGE_PIXELS (unless the user has) to kMaxImageSide squared, for the
// image codecs that libs2m_image.so loads: call before that, and before threads start.
void limit_decoded_pixels();

// The functions of libs2m_image.so, loaded on the first call (limit_decoded_pixels first): $S2M_IMAGE_LIBRARY when set
// (only that file), else beside the program (its folder, or ../engine/ in the build tree), else where
// the build put it. Throws core::InputError naming the paths tried when none loads.
const ImageFunctions& image_functions();

}  // namespace s2m::engine

// The library's one entry point, looked up by name.
extern "C" const s2m::engine::ImageFunctions* s2m_image_functions();
