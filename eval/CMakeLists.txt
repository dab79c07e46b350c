# The accuracy test (eval.h): protocols, measures, the library floor (pose_floor.h) and
# the drawing model (draw_model.h), above the engine's search, which never includes it.
add_library(s2m_eval STATIC eval.cc eval_protocol.cc eval_measure.cc pose_floor.cc draw_model.cc)
target_link_libraries(s2m_eval PUBLIC s2m_engine)
s2m_engine_library(s2m_eval)
