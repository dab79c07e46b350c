find_package(GTest REQUIRED)
include(GoogleTest)

# Every *_test.cc here is one part of the one test program.
file(GLOB S2M_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_executable(s2m_tests ${S2M_TEST_SOURCES} test_util.cc synthetic.cc hand_drawn.cc pencil.cc)
target_link_libraries(s2m_tests PRIVATE s2m_app s2m_fuzz GTest::gtest GTest::gtest_main)
# The renderers and the OpenCV the viewer tests read pictures and videos back with.
find_package(OpenCV REQUIRED core imgproc imgcodecs videoio)
find_package(GIF REQUIRED)
target_link_libraries(s2m_tests PRIVATE s2m_render s2m_image s2m_assimp s2m_serve opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio GIF::GIF)
set_target_properties(s2m_tests PROPERTIES ENABLE_EXPORTS ON)
if(S2M_SANITIZE)  # see cmake/sanitizer_keep_libraries.cc
  target_sources(s2m_tests PRIVATE ${PROJECT_SOURCE_DIR}/cmake/sanitizer_keep_libraries.cc)
endif()
target_compile_definitions(s2m_tests PRIVATE
  S2M_SHARED_MOCAP="${S2M_SHARED_MOCAP}"
  S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  S2M_APP="$<TARGET_FILE:sketch2mocap>")
add_dependencies(s2m_tests sketch2mocap)
gtest_discover_tests(s2m_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# The sketch pad end to end in headless Chromium (tests/e2e/run.mjs). It exits 77, a
# skip, when Chromium or tests/e2e/node_modules (`npm ci`, scripts/install-e2e.sh) is missing.
find_program(S2M_NODE node)
if(S2M_NODE)
  add_test(NAME s2m_e2e
           COMMAND "${S2M_NODE}" "${CMAKE_CURRENT_SOURCE_DIR}/e2e/run.mjs" --app "$<TARGET_FILE:sketch2mocap>"
                   --screenshot "${CMAKE_CURRENT_BINARY_DIR}/sketchpad.png" --timeout 240)
else()
  add_test(NAME s2m_e2e COMMAND sh -c "echo 'SKIP: node is not installed (scripts/install-e2e.sh)'; exit 77")
endif()
set_tests_properties(s2m_e2e PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# The Python module's tests (tests/python, pytest) against the module and the program of
# this build (docs/python.md). Not with sanitizers: the module is not built there.
if(S2M_PYTHON AND NOT S2M_SANITIZE)
  add_test(NAME s2m_python
           COMMAND "${Python3_EXECUTABLE}" -m pytest -q -p no:cacheprovider "${CMAKE_CURRENT_SOURCE_DIR}/python")
  set_tests_properties(s2m_python PROPERTIES TIMEOUT 900 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;S2M_APP=$<TARGET_FILE:sketch2mocap>;S2M_SHARED_MOCAP=${S2M_SHARED_MOCAP}")
endif()
