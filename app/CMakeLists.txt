# The edge: the command line, the sketch pad's server and the text formats (results,
# timelines) in one library the tests link, and the program.
add_library(s2m_app STATIC
  eval_command.cc
  eval_report.cc
  index_commands.cc
  info_command.cc
  matching.cc
  query_command.cc
  result_json.cc
  serve_command.cc
  timeline_io.cc
  viewer_commands.cc
)
target_link_libraries(s2m_app PUBLIC s2m_indexer s2m_eval s2m_engine s2m_viewer CLI11::CLI11)
target_compile_definitions(s2m_app PRIVATE S2M_SERVE_LIBRARY="$<TARGET_FILE:s2m_serve>")

# `serve`: the HTTP server, the sketch pad's routes and API answers, and the embedded
# page, a shared library the program loads when `serve` runs (serve_library.h): linked
# in, cpp-httplib with OpenSSL and brotli would load at every start of every command.
# Its references to core, indexer, engine, viewer and app resolve against the program
# that loads it (ENABLE_EXPORTS on the programs that load or link it).
add_library(s2m_serve SHARED serve_run.cc sketch_pad.cc server_api.cc rig_map_json.cc)
target_include_directories(s2m_serve PUBLIC $<TARGET_PROPERTY:s2m_core,INTERFACE_INCLUDE_DIRECTORIES>
                                            $<TARGET_PROPERTY:s2m_engine,INTERFACE_INCLUDE_DIRECTORIES>)
target_include_directories(s2m_serve PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_compile_definitions(s2m_serve PRIVATE $<TARGET_PROPERTY:s2m_core,INTERFACE_COMPILE_DEFINITIONS>)
target_link_libraries(s2m_serve PUBLIC PkgConfig::HTTPLIB PRIVATE glm::glm nlohmann_json::nlohmann_json CLI11::CLI11)
add_executable(sketch2mocap main.cc)
target_link_libraries(sketch2mocap PRIVATE s2m_app)
# libs2m_render.so, loaded by `render`, libs2m_image.so, loaded by `query --image`,
# libs2m_assimp.so, loaded by `index` of an FBX, glTF or Collada file, and libs2m_serve.so,
# loaded by `serve`, resolve their core, engine, indexer, viewer and app symbols here.
set_target_properties(sketch2mocap PROPERTIES ENABLE_EXPORTS ON)
add_dependencies(sketch2mocap s2m_render s2m_image s2m_assimp s2m_serve)
if(S2M_SANITIZE)
  target_sources(sketch2mocap PRIVATE ${PROJECT_SOURCE_DIR}/cmake/sanitizer_keep_libraries.cc)
endif()

# The sketch pad's page: every file of web/ embedded in the binary (app/web_resources.h),
# so `serve` needs no files on disk.
file(GLOB_RECURSE S2M_WEB_FILES CONFIGURE_DEPENDS "${CMAKE_SOURCE_DIR}/web/*")
set(S2M_WEB_SOURCE "${CMAKE_CURRENT_BINARY_DIR}/web_resources.cc")
add_custom_command(
  OUTPUT "${S2M_WEB_SOURCE}"
  COMMAND "${CMAKE_COMMAND}" "-DOUTPUT=${S2M_WEB_SOURCE}" "-DBASE=${CMAKE_SOURCE_DIR}/web" "-DINPUTS=${S2M_WEB_FILES}"
          "-DHEADER=app/web_resources.h" "-DNAMESPACE=s2m::app" "-DFUNCTION=web_resources"
          -P "${CMAKE_SOURCE_DIR}/cmake/embed_files.cmake"
  DEPENDS ${S2M_WEB_FILES} "${CMAKE_SOURCE_DIR}/cmake/embed_files.cmake"
  COMMENT "Embedding web/ in web_resources.cc"
  VERBATIM)
target_sources(s2m_serve PRIVATE "${S2M_WEB_SOURCE}")
