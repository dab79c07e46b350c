add_library(s2m_indexer
  text.cc
  raw_clip.cc
  asf_amc.cc
  bvh.cc
  name_map.cc
  auto_map.cc
  assimp_reader.cc
  builder.cc
  resample.cc
  collection.cc
  augment.cc
)
find_package(assimp REQUIRED)  # Debian's libassimp-dev: FBX, glTF, Collada
target_link_libraries(s2m_indexer PUBLIC s2m_core Threads::Threads PRIVATE assimp::assimp)
# Forward kinematics takes sines and cosines of every channel of every frame.
target_compile_options(s2m_indexer PRIVATE -O3 -fno-math-errno)
