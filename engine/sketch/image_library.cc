#include "engine/sketch/image_library.h"

#include <cstdlib>
#include <string>

#include "core/shared_library.h"

namespace s2m::engine {

void limit_decoded_pixels() {
  // OpenCV reads its pixel limit when its image codecs load, with libs2m_image.so: every
  // decoder then refuses more pixels than our largest image before allocating them (our
  // own header check, engine/sketch/image_strokes.cc, covers the common formats; this the rest).
  // A value the user set is kept. `serve` calls this before its threads start.
  const std::string pixels = std::to_string(static_cast<long long>(kMaxImageSide) * kMaxImageSide);
  setenv("OPENCV_IO_MAX_IMAGE_PIXELS", pixels.c_str(), 0);
}

const ImageFunctions& image_functions() {
  static const bool limited = (limit_decoded_pixels(), true);
  (void)limited;
  static const core::SharedLibrary lib{"libs2m_image.so", "S2M_IMAGE_LIBRARY",   "engine",
                                       S2M_IMAGE_LIBRARY, "s2m_image_functions", "the image reader (OpenCV)"};
  return *static_cast<const ImageFunctions*>(core::load_shared_library(lib));
}

}  // namespace s2m::engine
