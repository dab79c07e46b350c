# Placeholder until the Vulkan backend lands.
target_sources(s2m_engine PRIVATE ${CMAKE_CURRENT_LIST_DIR}/vulkan_matcher.cc)
