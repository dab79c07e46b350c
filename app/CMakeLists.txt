add_executable(sketch2mocap main.cc index_commands.cc engine_commands.cc)
target_link_libraries(sketch2mocap PRIVATE s2m_indexer s2m_engine CLI11::CLI11)
