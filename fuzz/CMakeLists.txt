# The fuzz targets (targets.h) and their seeds, in a library the normal test suite links
# to replay tests/fuzz_regressions/; with S2M_FUZZ (clang, scripts/fuzz.sh) also one
# libFuzzer program per target, s2m_fuzz_<target>.
add_library(s2m_fuzz STATIC targets.cc seeds.cc fixtures.cc)
target_link_libraries(s2m_fuzz PUBLIC s2m_image s2m_serve s2m_app)
target_compile_definitions(s2m_fuzz PRIVATE S2M_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(s2m_fuzz_seeds make_seeds.cc)
target_link_libraries(s2m_fuzz_seeds PRIVATE s2m_fuzz)
# libs2m_image.so (engine/sketch/image_library.h) and libs2m_serve.so (app/serve_library.h)
# resolve their symbols in them.
set_target_properties(s2m_fuzz_seeds PROPERTIES ENABLE_EXPORTS ON)

if(S2M_FUZZ)
  foreach(target asf amc bvh name_map query timeline database image http)
    add_executable(s2m_fuzz_${target} fuzzer_main.cc)
    target_compile_definitions(s2m_fuzz_${target} PRIVATE S2M_FUZZ_TARGET="${target}")
    target_link_libraries(s2m_fuzz_${target} PRIVATE s2m_fuzz)
    target_link_options(s2m_fuzz_${target} PRIVATE -fsanitize=fuzzer)
    set_target_properties(s2m_fuzz_${target} PROPERTIES ENABLE_EXPORTS ON)
  endforeach()
endif()
