#pragma once
// The sketch pad's JSON answers that are not HTTP (app/serve_command.cc keeps HTTP):
// the database summary, the standard skeleton, a clip's frames for playback, and the
// query request read from a POST body. The README's API table documents the fields.

#include <nlohmann/json.hpp>
#include <string>

#include "core/database.h"
#include "engine/query.h"
#include "engine/search.h"

namespace s2m::app {

// Limits of one request, in the user's terms.
inline constexpr size_t kMaxBodyBytes = 1 << 20;  // 1 MiB: a sketch of a few thousand points is ~100 KiB
inline constexpr int kMaxTop = 100;               // results per key pose
inline constexpr double kPlaybackFps = 30.0;      // /api/clip frames per second
inline constexpr size_t kMaxTextBytes = 200;       // the description filter's words

// GET /api/database: the clips and what the engine offers.
nlohmann::json database_json(const engine::Searcher& searcher, const std::string& database_name);

// GET /api/skeleton: the joints, a typical figure (rest bones averaged over the clips),
// the compared bones and the joints each stroke gives.
nlohmann::json skeleton_json(const core::Database& db);

// GET /api/clip: clip `c`'s frames as standard-skeleton joint positions at kPlaybackFps.
nlohmann::json clip_json(const core::Database& db, size_t c);

// POST /api/query: the query and the request's options ("top", "all_snapshots",
// "time_sigma", "curve_weight", "curve_window", "text"). Throws core::InputError naming the
// field for a bad value.
struct QueryRequest {
  engine::Query query;
  engine::SearchRequest request;
};
QueryRequest parse_query_request(const nlohmann::json& body);

}  // namespace s2m::app
