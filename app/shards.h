#pragma once
// Several database files searched as one collection (issue 10 part 5): each file is
// mapped and searched on its own (its own Searcher), and their answers are merged.
// The merge is exact: every list a search returns is the best `top` of its file, by a
// score that depends on the sketch and that file's clip only, so the best `top` of the
// union lie among the files' best `top` and merging by score finds them. Clips stay
// unambiguous: with several files every result names its "database" (the file as
// given) and "database_index".

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace s2m::app {

// Merges the search_json (result_json.h) of one query over several databases, given in
// the same order as `databases`: each per-pose "results" list and the combined
// "results" are merged by score, best first (ties: the earlier file, then its own
// order), cut to `top` and ranked again. Counts ("clips_searched") and "milliseconds"
// are summed (the files are searched one after the other). One file: returned as it is.
nlohmann::json merge_search_json(const std::vector<nlohmann::json>& per_database,
                                 const std::vector<std::string>& databases, int top);

}  // namespace s2m::app
