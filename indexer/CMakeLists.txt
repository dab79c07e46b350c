add_library(s2m_indexer
  text.cc
  raw_clip.cc
  asf_amc.cc
  bvh.cc
  name_map.cc
  auto_map.cc
  named_map.cc
  assimp_library.cc
  builder.cc
  resample.cc
  collection.cc
  augment.cc
)
target_link_libraries(s2m_indexer PUBLIC s2m_core Threads::Threads)
target_compile_definitions(s2m_indexer PRIVATE S2M_ASSIMP_LIBRARY="$<TARGET_FILE:s2m_assimp>")

# The FBX, glTF and Collada reader on assimp (Debian's libassimp-dev), a shared library
# the program loads when it reads such a file (assimp_library.h). Its references to core
# and indexer resolve against the program that loads it (ENABLE_EXPORTS on the programs
# that load or link it).
find_package(assimp REQUIRED)
add_library(s2m_assimp SHARED assimp_reader.cc)
target_include_directories(s2m_assimp PRIVATE $<TARGET_PROPERTY:s2m_core,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(s2m_assimp PRIVATE $<TARGET_PROPERTY:s2m_core,INTERFACE_COMPILE_DEFINITIONS>)
target_link_libraries(s2m_assimp PRIVATE assimp::assimp glm::glm nlohmann_json::nlohmann_json)
# Forward kinematics takes sines and cosines of every channel of every frame.
target_compile_options(s2m_indexer PRIVATE -O3 -fno-math-errno)
