# Clip blending, BVH export, previews and reference sheets (issue 5). Reads the motion
# database through core only.
find_package(OpenCV REQUIRED core imgproc imgcodecs videoio)
find_package(GIF REQUIRED)

add_library(s2m_viewer
  timeline.cc
  blend.cc
  bvh_export.cc
  render_library.cc
)
# render.h hands out cv::Mat: its headers are needed, its libraries are not (the
# renderers are in s2m_render, loaded when a command renders: render_library.h).
target_link_libraries(s2m_viewer PUBLIC s2m_core ${CMAKE_DL_LIBS})
target_include_directories(s2m_viewer SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_options(s2m_viewer PRIVATE -O3 -fno-math-errno)
target_compile_definitions(s2m_viewer PRIVATE S2M_RENDER_LIBRARY="$<TARGET_FILE:s2m_render>")

# The renderers with OpenCV and giflib, a shared library. Its references to core and
# viewer (InputError, forward_kinematics, Animation) are resolved against the program
# that loads it, which exports them (ENABLE_EXPORTS on the programs that load or link it).
add_library(s2m_render SHARED render.cc)
target_include_directories(s2m_render PRIVATE $<TARGET_PROPERTY:s2m_core,INTERFACE_INCLUDE_DIRECTORIES>)
target_include_directories(s2m_render SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(s2m_render PRIVATE $<TARGET_PROPERTY:s2m_core,INTERFACE_COMPILE_DEFINITIONS>)
target_link_libraries(s2m_render PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio GIF::GIF
                      glm::glm nlohmann_json::nlohmann_json)
target_compile_options(s2m_render PRIVATE -O3 -fno-math-errno)
