cmake_minimum_required(VERSION 3.25)
project(sketch2mocap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(S2M_BUILD_TESTS "Build the GoogleTest suite" ON)
option(S2M_BUILD_BENCH "Build the Google Benchmark programs" ON)

add_compile_options(-Wall -Wextra -Wpedantic)

# Sanitizers for every target, as -fsanitize= takes them: address,undefined is what
# scripts/sanitize.sh (and CI) runs the unit suite under. Any report aborts the program
# (no recovery), so a test that triggers one fails.
set(S2M_SANITIZE "" CACHE STRING "Build with these sanitizers, e.g. address,undefined (empty: none)")
if(S2M_SANITIZE)
  add_compile_options(-fsanitize=${S2M_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${S2M_SANITIZE})
endif()
# libFuzzer programs (fuzz/): every target gets coverage instrumentation; scripts/fuzz.sh
# builds them in build-fuzz/ with clang and S2M_SANITIZE=address,undefined.
option(S2M_FUZZ "Build the libFuzzer programs of fuzz/ (needs clang)" OFF)
if(S2M_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "S2M_FUZZ needs clang: configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
  add_link_options(-fsanitize=fuzzer-no-link)  # the coverage callbacks, for programs without libFuzzer's main
endif()
# GLM: radians everywhere, no implicit degree APIs.
add_compile_definitions(GLM_FORCE_RADIANS GLM_ENABLE_EXPERIMENTAL)

find_package(Threads REQUIRED)
find_package(glm REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
# cpp-httplib (Debian: libcpp-httplib-dev) ships a pkg-config file, no CMake package.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# Where the shared CMU corpus lives for tests and benchmarks (skipped when absent).
set(S2M_SHARED_MOCAP "${CMAKE_SOURCE_DIR}/../shared/mocap" CACHE PATH "CMU motion-capture corpus")

add_subdirectory(core)
add_subdirectory(indexer)
add_subdirectory(engine)
add_subdirectory(eval)
add_subdirectory(viewer)
add_subdirectory(data)
add_subdirectory(app)
add_subdirectory(fuzz)

if(S2M_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(S2M_BUILD_BENCH)
  add_subdirectory(bench)
endif()
