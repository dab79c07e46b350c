// libs2m_image.so's entry point (engine/sketch/image_library.h): the image query behind a table
// of functions whose arguments and results carry no OpenCV type.

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "engine/sketch/image_library.h"
#include "engine/sketch/image_strokes.h"

namespace s2m::engine {
namespace {

void write_debug(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception&) {
  }
  if (!ok) throw core::InputError(path, "--image-debug: cannot write this image (a .png in a folder that exists)");
}

ImageReading read(const cv::Mat& image, const std::string& where, const std::string& debug_png) {
  ImageReading out;
  out.traced = trace_strokes(image, where);
  try {
    out.query = image_query(out.traced, where);
  } catch (const core::InputError&) {
    if (!debug_png.empty()) {
      // The strokes as traced, all in the spine's colour: no part was given to them.
      Query raw;
      raw.width = out.traced.width, raw.height = out.traced.height;
      raw.poses.resize(1);
      for (const auto& s : out.traced.strokes) raw.poses[0].strokes.push_back({Part::kSpine, false, s});
      write_debug(debug_png, draw_reading(image, raw));
    }
    throw;
  }
  if (!debug_png.empty()) write_debug(debug_png, draw_reading(image, out.query));
  return out;
}

ImageReading read_file(const std::string& path, const std::string& debug_png) {
  return read(read_image(path), path, debug_png);
}

ImageReading read_bytes(const std::string& bytes, const std::string& where) {
  return read(decode_image(bytes, where), where, "");
}

}  // namespace
}  // namespace s2m::engine

extern "C" const s2m::engine::ImageFunctions* s2m_image_functions() {
  static const s2m::engine::ImageFunctions f{s2m::engine::read_file, s2m::engine::read_bytes,
                                             s2m::engine::read_pencil_drawing};
  return &f;
}
