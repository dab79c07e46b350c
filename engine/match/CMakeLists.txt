# Matching: the Matcher interface (matcher.h), the reference that defines the right
# answer, the CPU backend (cpu/), the Vulkan backend (vulkan/, shaders/), the ANN
# candidate stage (ann.h) and joint curves (curve.h, curve_matcher.h).
add_library(s2m_match STATIC
  matcher.cc
  pose_math.cc
  reference_matcher.cc
  backends.cc
  ann.cc
  curve.cc
  cpu/cpu_matcher.cc
  cpu/cpu_curve_matcher.cc
  cpu/kernel_generic.cc
  cpu/kernel_avx2.cc
)
target_link_libraries(s2m_match PUBLIC s2m_sketch Threads::Threads)
s2m_engine_library(s2m_match)
# FLANN (the ANN candidate stage, ann.cc) is header-only for C++; its serialisation uses LZ4.
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
target_link_libraries(s2m_match PRIVATE PkgConfig::LZ4 ZLIB::ZLIB)
# One copy of the matching kernel for AVX2 + FMA, picked at run time (cpu/kernel.h).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|i.86")
  set_source_files_properties(cpu/kernel_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  # The generic copy passes 32-byte vector types between functions of its own anonymous
  # namespace, where GCC's note that AVX would change their calling convention is moot.
  set_source_files_properties(cpu/kernel_generic.cc PROPERTIES COMPILE_OPTIONS "-Wno-psabi")
endif()
# The Vulkan backend (vulkan/) is the only code that includes Vulkan headers.
include(vulkan/vulkan.cmake)
