# The program that writes data/sample (a small CMU-style ASF skeleton and AMC clips).
add_executable(make_sample make_sample.cc)
target_link_libraries(make_sample PRIVATE glm::glm)
