add_library(s2m_core
  error.cc
  skeleton.cc
  pose.cc
  database.cc
  mapped_file.cc
  memory.cc
  json_text.cc
  shared_library.cc
)
target_include_directories(s2m_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(s2m_core PUBLIC glm::glm nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
