# Clip blending, BVH export, previews and reference sheets (issue 5). Reads the motion
# database through core only.
find_package(OpenCV REQUIRED core imgproc imgcodecs videoio)
find_package(GIF REQUIRED)

add_library(s2m_viewer
  timeline.cc
  blend.cc
  bvh_export.cc
  render.cc
)
# render.h hands out cv::Mat; tests read the GIFs back with giflib.
target_link_libraries(s2m_viewer PUBLIC s2m_core ${OpenCV_LIBS} GIF::GIF)
target_include_directories(s2m_viewer SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_options(s2m_viewer PRIVATE -O3 -fno-math-errno)
