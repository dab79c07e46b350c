# Ranking: key poses combined (combine.h, Equations 3.5 and 3.6), consensus and the
# error model (consensus.h), the ground line (ground.h), action labels and variety
# (action_labels.h), typical-pose suppression (hubness.h).
add_library(s2m_rank STATIC combine.cc consensus.cc ground.cc action_labels.cc hubness.cc)
target_link_libraries(s2m_rank PUBLIC s2m_match PRIVATE nlohmann_json::nlohmann_json)
s2m_engine_library(s2m_rank)
