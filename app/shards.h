#pragma once
// Several database files searched as one collection (issue 10 part 5): each file is
// mapped and searched on its own (its own Searcher), and their answers are merged.
// The merge is exact: every list a search returns is the best `top` of its file, by a
// score that depends on the sketch and that file's clip only, so the best `top` of the
// union lie among the files' best `top` and merging by score finds them. A one-pose
// query's consensus and diversity re-rank the union's best, so each file answers in
// score order and the merged list is re-ranked here, as one file's search does it. Clips stay
// unambiguous: with several files every result names its "database" (the file as
// given) and "database_index".

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "engine/rank/consensus.h"
#include "engine/search/search.h"

namespace s2m::app {

// What the merge needs to re-rank a one-pose query's merged list as one database's
// search would (consensus and diversity, engine/rank/consensus.h), per file: the poses of
// its results in its list's order (searched with SearchRequest::rerank = false, so the
// list is by score and holds at least the consensus's candidates), and its error model.
struct FileRerank {
  std::vector<core::JointPositions> poses;
  std::optional<engine::ErrorModel> error_model;
};

// Merges the search_json (result_json.h) of one query over several databases, given in
// the same order as `databases`: each per-pose "results" list and the combined
// "results" are merged by score, best first (ties: the earlier file, then its own
// order), cut to `top` and ranked again. Counts ("clips_searched") and "milliseconds"
// are summed (the files are searched one after the other). One file: returned as it is.
// A file's FileRerank from its one-pose answer (searched with rerank = false).
FileRerank file_rerank(const engine::SearchResult& result, const engine::SearcherOptions& options);

// With `rerank` (one per file) and a one-pose query, the merged list's first
// `consensus.candidates` are re-ranked before the cut, and their "consensus_deg" and
// "error_estimate_deg" (from the error model of the file each comes from) set anew;
// then, with vary_actions > 1, places 2 to vary_actions go to actions not yet shown
// (engine/rank/consensus.h, action variety; each result's action read from its
// "description"), as one file's search with SearchRequest::vary_actions does.
nlohmann::json merge_search_json(const std::vector<nlohmann::json>& per_database,
                                 const std::vector<std::string>& databases, int top,
                                 const std::vector<FileRerank>* rerank = nullptr,
                                 const engine::ConsensusOptions& consensus = {}, int vary_actions = 0);

}  // namespace s2m::app
