#include "viewer/render_library.h"

#include "core/shared_library.h"

namespace s2m::viewer {

const RenderFunctions& render_functions() {
  static const core::SharedLibrary lib{"libs2m_render.so", "S2M_RENDER_LIBRARY",   "viewer",
                                       S2M_RENDER_LIBRARY, "s2m_render_functions", "the renderers (OpenCV)"};
  return *static_cast<const RenderFunctions*>(core::load_shared_library(lib));
}

}  // namespace s2m::viewer
