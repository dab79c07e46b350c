find_package(benchmark REQUIRED)

add_executable(s2m_bench_indexer indexer_bench.cc)
target_link_libraries(s2m_bench_indexer PRIVATE s2m_indexer benchmark::benchmark)
target_compile_definitions(s2m_bench_indexer PRIVATE S2M_SHARED_MOCAP="${S2M_SHARED_MOCAP}"
                                                     S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(s2m_bench_matcher matcher_bench.cc)
target_link_libraries(s2m_bench_matcher PRIVATE s2m_indexer s2m_eval benchmark::benchmark)
target_compile_definitions(s2m_bench_matcher PRIVATE S2M_SHARED_MOCAP="${S2M_SHARED_MOCAP}"
                                                     S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(s2m_bench_viewer viewer_bench.cc)
find_package(OpenCV REQUIRED core imgproc)
target_link_libraries(s2m_bench_viewer PRIVATE s2m_app benchmark::benchmark s2m_render opencv_core opencv_imgproc)
set_target_properties(s2m_bench_viewer PROPERTIES ENABLE_EXPORTS ON)
target_compile_definitions(s2m_bench_viewer PRIVATE S2M_SHARED_MOCAP="${S2M_SHARED_MOCAP}" S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(s2m_bench_curve curve_bench.cc)
target_link_libraries(s2m_bench_curve PRIVATE s2m_indexer s2m_eval benchmark::benchmark)
target_compile_definitions(s2m_bench_curve PRIVATE S2M_SHARED_MOCAP="${S2M_SHARED_MOCAP}"
                                                   S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(s2m_bench_request request_bench.cc)
target_link_libraries(s2m_bench_request PRIVATE s2m_serve s2m_app benchmark::benchmark)
set_target_properties(s2m_bench_request PROPERTIES ENABLE_EXPORTS ON)
target_compile_definitions(s2m_bench_request PRIVATE S2M_SHARED_MOCAP="${S2M_SHARED_MOCAP}"
                                                     S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# A drawing on paper as a query: its cost and its agreement with the JSON query
# (the pencil drawings are tests/pencil.cc's).
add_executable(s2m_bench_image image_bench.cc ${CMAKE_SOURCE_DIR}/tests/pencil.cc)
target_link_libraries(s2m_bench_image PRIVATE s2m_image s2m_indexer s2m_engine opencv_imgcodecs benchmark::benchmark)
set_target_properties(s2m_bench_image PROPERTIES ENABLE_EXPORTS ON)
target_compile_definitions(s2m_bench_image PRIVATE S2M_SHARED_MOCAP="${S2M_SHARED_MOCAP}"
                                                   S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_executable(s2m_bench_scale scale_bench.cc)
target_link_libraries(s2m_bench_scale PRIVATE s2m_eval benchmark::benchmark)

# The sketch pad's server under load, through its HTTP stack on the loopback.
add_executable(s2m_bench_server_load server_load_bench.cc)
target_link_libraries(s2m_bench_server_load PRIVATE s2m_serve s2m_app benchmark::benchmark)
set_target_properties(s2m_bench_server_load PROPERTIES ENABLE_EXPORTS ON)
target_compile_definitions(s2m_bench_server_load PRIVATE S2M_SHARED_MOCAP="${S2M_SHARED_MOCAP}"
                                                         S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
