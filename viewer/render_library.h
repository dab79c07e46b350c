#pragma once
// The renderers (viewer/render.h) live in their own shared library, libs2m_render.so,
// which the program loads the first time a command renders: linked in, OpenCV's image
// codecs and video I/O would load about 240 shared libraries (GDAL, GStreamer, FFmpeg)
// at every start of every command, 200 ms before `--version` could print (docs/speed-and-scale.md). Tests and
// benchmarks link the library directly.

#include <filesystem>

#include "viewer/render.h"

namespace s2m::viewer {

struct RenderFunctions {
  int (*video)(const Animation&, const std::filesystem::path&, const RenderOptions&);
  int (*gif)(const Animation&, const std::filesystem::path&, const RenderOptions&);
  int (*contact_sheet)(const Animation&, const std::filesystem::path&, const RenderOptions&, int key_frame_count);
  int (*reference_sheet)(const Animation&, const std::filesystem::path&, const RenderOptions&, int key_frame_count);
};

// The renderers of libs2m_render.so, loaded on the first call: $S2M_RENDER_LIBRARY when
// set (only that file), else beside the program (its folder, or ../viewer/ in the build tree), else
// where the build put it. Throws InputError naming the paths tried when none loads.
const RenderFunctions& render_functions();

}  // namespace s2m::viewer

// The library's one entry point, looked up by name.
extern "C" const s2m::viewer::RenderFunctions* s2m_render_functions();
