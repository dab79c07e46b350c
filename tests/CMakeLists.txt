find_package(GTest REQUIRED)
include(GoogleTest)

# Every *_test.cc here is one part of the one test program.
file(GLOB S2M_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_executable(s2m_tests ${S2M_TEST_SOURCES} test_util.cc synthetic.cc)
target_link_libraries(s2m_tests PRIVATE s2m_indexer s2m_engine GTest::gtest GTest::gtest_main)
target_compile_definitions(s2m_tests PRIVATE
  S2M_SHARED_MOCAP="${S2M_SHARED_MOCAP}"
  S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  S2M_APP="$<TARGET_FILE:sketch2mocap>")
add_dependencies(s2m_tests sketch2mocap)
gtest_discover_tests(s2m_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
