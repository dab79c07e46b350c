add_library(s2m_indexer
  text.cc
  raw_clip.cc
  asf_amc.cc
  bvh.cc
  name_map.cc
  builder.cc
  resample.cc
  collection.cc
  augment.cc
)
target_link_libraries(s2m_indexer PUBLIC s2m_core Threads::Threads)
# Forward kinematics takes sines and cosines of every channel of every frame.
target_compile_options(s2m_indexer PRIVATE -O3 -fno-math-errno)
