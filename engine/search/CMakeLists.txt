# The search every front end calls: one database's Searcher (search.h) and the
# Collection of one or more databases searched as one (collection.h).
add_library(s2m_search STATIC search.cc collection.cc)
target_link_libraries(s2m_search PUBLIC s2m_rank)
s2m_engine_library(s2m_search)
