# The engine, one library per stage of a query (docs/architecture.md), each linking only
# the stages before it: reading the sketch (sketch/) -> matching every snapshot (match/)
# -> ranking (rank/) -> the search front ends call (search/). The accuracy test (eval/,
# at the top of the tree) sits above them; no engine library includes it.

# Flags of every engine library. The hot loops divide and take square roots across lanes
# under a select; errno and floating-point traps would stop them vectorising.
function(s2m_engine_library target)
  target_compile_options(${target} PRIVATE -O3 -fno-math-errno -fno-trapping-math)
endfunction()

add_subdirectory(sketch)
add_subdirectory(match)
add_subdirectory(rank)
add_subdirectory(search)

# The whole runtime, for what uses every stage (app/, bench/, tests/).
add_library(s2m_engine INTERFACE)
target_link_libraries(s2m_engine INTERFACE s2m_search)
