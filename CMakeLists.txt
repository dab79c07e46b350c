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

# The Python module `sketch2mocap` (python/, docs/python.md): pybind11 and pybind11_json with
# the interpreter's headers (Debian: pybind11-dev, pybind11-json-dev, python3-dev). ON by
# default when they are found, OFF otherwise; never under sanitizers or fuzzing, whose
# runtimes an extension module cannot bring into python3.
if(NOT S2M_SANITIZE AND NOT S2M_FUZZ)
  # Debian's interpreter, the one scripts/install-deps.sh installs numpy, pytest and
  # matplotlib for, unless another is given (-DPython3_EXECUTABLE=$(which python3) for a venv).
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
  endif()
  find_package(Python3 3.9 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 2.10 CONFIG QUIET)
    find_package(pybind11_json CONFIG QUIET)
  endif()
endif()
if(Python3_FOUND AND pybind11_FOUND AND pybind11_json_FOUND)
  option(S2M_PYTHON "Build the Python module sketch2mocap (python/)" ON)
elseif(S2M_PYTHON)
  message(FATAL_ERROR "S2M_PYTHON needs Python 3 with its headers, pybind11 and pybind11_json (scripts/install-deps.sh), "
                      "and no S2M_SANITIZE or S2M_FUZZ")
else()
  set(S2M_PYTHON OFF)  # not cached: found on a later configure once installed
  message(STATUS "Python module: off (needs python3-dev, pybind11-dev, pybind11-json-dev; not under S2M_SANITIZE "
                 "or S2M_FUZZ)")
endif()
if(S2M_PYTHON)
  # The module links the static libraries into a shared object (docs/python.md measures
  # that this costs the program no speed).
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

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
if(S2M_PYTHON)
  add_subdirectory(python)
endif()

if(S2M_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(S2M_BUILD_BENCH)
  add_subdirectory(bench)
endif()
