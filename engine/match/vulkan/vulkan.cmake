# The Vulkan compute backend, included from engine/match/CMakeLists.txt (target s2m_match).
# Every shaders/*.comp is compiled to SPIR-V at build time and embedded in the binary
# as a uint32_t array (generated source vulkan_shaders.cc, declared by
# engine/match/vulkan/spirv.h), so the program needs no shader files at run time.

find_package(Vulkan REQUIRED)
find_program(S2M_GLSLANG_VALIDATOR glslangValidator)
if(NOT S2M_GLSLANG_VALIDATOR)
  message(FATAL_ERROR
    "glslangValidator was not found: the Vulkan backend compiles shaders/*.comp with it. "
    "Install glslang-tools (Debian/Ubuntu) or the Vulkan SDK, or set S2M_GLSLANG_VALIDATOR "
    "to its path.")
endif()

get_filename_component(S2M_SHADER_DIR "${CMAKE_CURRENT_LIST_DIR}/../../../shaders" ABSOLUTE)
file(GLOB S2M_SHADER_SOURCES CONFIGURE_DEPENDS "${S2M_SHADER_DIR}/*.comp")
file(GLOB S2M_SHADER_INCLUDES CONFIGURE_DEPENDS "${S2M_SHADER_DIR}/*.glsl")
set(S2M_SHADER_OUT "${CMAKE_CURRENT_BINARY_DIR}/vulkan_generated")
file(MAKE_DIRECTORY "${S2M_SHADER_OUT}")

set(S2M_SPIRV_FILES)
foreach(src IN LISTS S2M_SHADER_SOURCES)
  get_filename_component(name "${src}" NAME_WE)
  set(spv "${S2M_SHADER_OUT}/${name}.spv")
  # Vulkan 1.1 (SPIR-V 1.3) only, so any Vulkan 1.1 device runs the shaders; --spirv-val
  # runs the SPIR-V validator on the result.
  add_custom_command(
    OUTPUT "${spv}"
    COMMAND "${S2M_GLSLANG_VALIDATOR}" --quiet --target-env vulkan1.1 --spirv-val
            -I${S2M_SHADER_DIR} -o "${spv}" "${src}"
    DEPENDS "${src}" ${S2M_SHADER_INCLUDES}
    COMMENT "Compiling shader ${name}.comp to SPIR-V"
    VERBATIM)
  list(APPEND S2M_SPIRV_FILES "${spv}")
endforeach()

set(S2M_SHADER_SOURCE "${S2M_SHADER_OUT}/vulkan_shaders.cc")
add_custom_command(
  OUTPUT "${S2M_SHADER_SOURCE}"
  COMMAND "${CMAKE_COMMAND}" "-DOUTPUT=${S2M_SHADER_SOURCE}" "-DINPUTS=${S2M_SPIRV_FILES}"
          -P "${CMAKE_CURRENT_LIST_DIR}/embed_spirv.cmake"
  DEPENDS ${S2M_SPIRV_FILES} "${CMAKE_CURRENT_LIST_DIR}/embed_spirv.cmake"
  COMMENT "Embedding SPIR-V in vulkan_shaders.cc"
  VERBATIM)

target_sources(s2m_match PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/context.cc
  ${CMAKE_CURRENT_LIST_DIR}/vulkan_matcher.cc
  ${CMAKE_CURRENT_LIST_DIR}/vulkan_curve_matcher.cc
  "${S2M_SHADER_SOURCE}")
target_link_libraries(s2m_match PRIVATE Vulkan::Vulkan)
