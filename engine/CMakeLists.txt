add_library(s2m_engine
  query.cc
  matcher.cc
  pose_math.cc
  reference_matcher.cc
  backends.cc
  eval.cc
  eval_protocol.cc
  eval_measure.cc
  pose_floor.cc
  draw_model.cc
  action_labels.cc
  curve.cc
  combine.cc
  search.cc
  hubness.cc
  ann.cc
  consensus.cc
  ground.cc
  image_library.cc
  cpu/cpu_matcher.cc
  cpu/cpu_curve_matcher.cc
  cpu/kernel_generic.cc
  cpu/kernel_avx2.cc
)
target_link_libraries(s2m_engine PUBLIC s2m_core Threads::Threads)
# FLANN (the ANN candidate stage, ann.cc) is header-only for C++; its serialisation uses LZ4.
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
target_link_libraries(s2m_engine PRIVATE PkgConfig::LZ4 ZLIB::ZLIB)
# The hot loops divide and take square roots across lanes under a select; errno and
# floating-point traps would stop them vectorising.
target_compile_options(s2m_engine PRIVATE -O3 -fno-math-errno -fno-trapping-math)
# One copy of the matching kernel for AVX2 + FMA, picked at run time (cpu/kernel.h).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|i.86")
  set_source_files_properties(cpu/kernel_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  # The generic copy passes 32-byte vector types between functions of its own anonymous
  # namespace, where GCC's note that AVX would change their calling convention is moot.
  set_source_files_properties(cpu/kernel_generic.cc PROPERTIES COMPILE_OPTIONS "-Wno-psabi")
endif()
# The Vulkan backend (engine/vulkan) is the only code that includes Vulkan headers.
include(vulkan/vulkan.cmake)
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
target_compile_definitions(s2m_engine PRIVATE S2M_IMAGE_LIBRARY="$<TARGET_FILE:s2m_image>")
