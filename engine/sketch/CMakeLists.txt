# Reading the sketch: the query JSON and the stroke reader (query.h), and the reader of
# drawings on paper (image_strokes.h) behind its loader (image_library.h).
add_library(s2m_sketch STATIC query.cc drawn_rotation.cc image_library.cc)
target_link_libraries(s2m_sketch PUBLIC s2m_core)
s2m_engine_library(s2m_sketch)

# A drawing on paper read into strokes (image_strokes.h), a shared library the program
# loads when a command reads a drawing (image_library.h): linked in, OpenCV's image codecs
# and contrib would load about 140 shared libraries at every start. Its references to
# core and engine resolve against the program that loads it (ENABLE_EXPORTS on the
# programs that load or link it). Tests and benchmarks link it directly.
find_package(OpenCV REQUIRED core imgproc imgcodecs ximgproc)
add_library(s2m_image SHARED image_strokes.cc pencil.cc image_entry.cc)
target_include_directories(s2m_image PUBLIC $<TARGET_PROPERTY:s2m_core,INTERFACE_INCLUDE_DIRECTORIES>)
target_include_directories(s2m_image SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(s2m_image PRIVATE $<TARGET_PROPERTY:s2m_core,INTERFACE_COMPILE_DEFINITIONS>)
target_link_libraries(s2m_image PUBLIC opencv_core opencv_imgproc PRIVATE opencv_imgcodecs opencv_ximgproc glm::glm
                      nlohmann_json::nlohmann_json)
target_compile_definitions(s2m_sketch PRIVATE S2M_IMAGE_LIBRARY="$<TARGET_FILE:s2m_image>")
