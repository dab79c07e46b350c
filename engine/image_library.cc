#include "engine/image_library.h"

#include "core/shared_library.h"

namespace s2m::engine {

const ImageFunctions& image_functions() {
  static const core::SharedLibrary lib{"libs2m_image.so", "S2M_IMAGE_LIBRARY",   "engine",
                                       S2M_IMAGE_LIBRARY, "s2m_image_functions", "the image reader (OpenCV)"};
  return *static_cast<const ImageFunctions*>(core::load_shared_library(lib));
}

}  // namespace s2m::engine
