add_library(s2m_engine
  query.cc
  matcher.cc
  pose_math.cc
  reference_matcher.cc
  backends.cc
  eval.cc
  cpu/cpu_matcher.cc
)
target_link_libraries(s2m_engine PUBLIC s2m_core Threads::Threads)
# The hot loops divide and take square roots across lanes; errno would stop them vectorising.
target_compile_options(s2m_engine PRIVATE -O3 -fno-math-errno)
# The Vulkan backend (engine/vulkan) is the only code that includes Vulkan headers.
include(vulkan/vulkan.cmake)
