#pragma once
// The JSON of a search (engine/search/search.h) as `query --json` prints it and the sketch
// pad's POST /api/query answers it: the one place that turns results into text.
// Angles are degrees here (yaw in [0, 360), pitch above the horizon); canvas points
// have y down, as drawn.
//
//   { "backend", "cost", "text", "clips_searched" and "text_words" (with a description
//     filter: per word, "described" and "labelled", the clips its description or action left),
//     "poses": [ { "pose": p, "milliseconds": ms,
//                  "figure": { "drawn", "compared", "share", "parts" }   how much of the figure was matched
//                  "sketch": {joint: [x, y], ...}                       (with projections)
//                  "strokes": [ { "part", "given" }, ... ]               (with projections: the part
//                             each stroke became, in drawing order; given: named by the query)
//                  "results": [ { "rank", "clip", "description", "snapshot", "frame", "time",
//                                 "score", "consensus_deg", "error_estimate_deg" (null without
//                                 an error model), "promoted" (by action variety),
//                                 "yaw", "pitch", "arms_swapped", "legs_swapped",
//                                 "joints2d", "overlay" (with projections) }, ... ] }, ... ],
//     several key poses or curves, also:
//     "milliseconds", "curve_backend", "time_sigma", "curve_weight", "curve_window",
//     "curves": [ { "kind", "joint", "joint_inferred", "pose", "points" } ],
//     "results": [ { "rank", "clip", "description", "score", "pose_score", "curve_score"
//                    (null without curves), "poses": [ { "pose", "snapshot", "frame",
//                    "time", "score", "time_weight", "yaw", "pitch", "arms_swapped",
//                    "legs_swapped", ("joints2d", "overlay") }, ... ],
//                    "curves": [ { "curve", "joint", "score", "start", "end" }, ... ] }, ... ] }
// joints2d: the matched snapshot through its camera, metres, x right, y up, pelvis at
// the origin; overlay: the same figure fitted over the sketch, canvas units, y down.

#include <nlohmann/json.hpp>
#include <string>

#include "core/database.h"
#include "engine/search/collection.h"
#include "engine/sketch/query.h"

namespace s2m::app {

// With several databases, "databases" lists them and every result names its clip
// "K:NAME" and has "database" and "database_index" (engine/search/collection.h).
nlohmann::json search_json(const engine::Collection& collection, const engine::Query& query,
                           const engine::SearchRequest& request, const engine::SearchResult& result,
                           bool with_projections);

// A standard joint's name, "-" for none (-1).
std::string joint_name(int joint);

}  // namespace s2m::app
