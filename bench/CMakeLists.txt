find_package(benchmark REQUIRED)

add_executable(s2m_bench_indexer indexer_bench.cc)
target_link_libraries(s2m_bench_indexer PRIVATE s2m_indexer benchmark::benchmark)
target_compile_definitions(s2m_bench_indexer PRIVATE S2M_SHARED_MOCAP="${S2M_SHARED_MOCAP}"
                                                     S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
