#pragma once
// The sketch pad's JSON answers that are not HTTP (app/sketch_pad.h keeps the routes,
// app/serve_run.cc the socket): the database summary, the standard skeleton, a clip's
// frames for playback, and the query request read from a POST body. docs/api.md
// documents the fields.

#include <nlohmann/json.hpp>
#include <string>

#include "core/database.h"
#include "core/error.h"
#include "engine/search/collection.h"
#include "engine/sketch/query.h"
#include "viewer/blend.h"

namespace s2m::app {

// The API's version, /api/database's "api_version": raised when an answer changes in a
// way a client (the Blender add-on, blender/sketch2mocap) must know about.
inline constexpr int kApiVersion = 1;

// Limits of one request, in the user's terms.
inline constexpr size_t kMaxBodyBytes = 1 << 20;  // 1 MiB: a sketch of a few thousand points is ~100 KiB
inline constexpr double kPlaybackFps = 30.0;      // /api/clip frames per second
// What one query may cost: each key pose is one scoring pass over every snapshot and each
// curve one comparison per clip, so these bound the seconds a request holds the matcher
// (measured with bench/s2m_bench_request; docs/api.md). Points are counted over
// strokes and curves together.
inline constexpr size_t kMaxKeyPoses = 8;
inline constexpr size_t kMaxCurves = 8;
inline constexpr size_t kMaxStrokePoints = 5000;  // per stroke or curve
inline constexpr size_t kMaxPoints = 20000;       // per request
inline constexpr size_t kMaxRigBones = 2000;      // bones of an armature sent to /api/rig_map
inline constexpr size_t kMaxHeaders = 100;        // header lines of one request
inline constexpr double kMaxBlendFrames = 36000;  // a blend's frames (20 minutes at 30 fps): its answer's size

// A request over one of the limits: the sketch pad answers 413 with the message, the
// limit's name ("key_poses", "curves", "stroke_points", "points", "ranges") and its value.
struct RequestTooLarge : core::InputError {
  std::string limit;
  size_t max;
  RequestTooLarge(const std::string& file, std::string limit_name, size_t limit_value, const std::string& message)
      : core::InputError(file, message), limit(std::move(limit_name)), max(limit_value) {}
};

// GET /api/database: the clips and what the engine offers. With several databases,
// "database" joins their names, "databases" lists them, and clips are named K:NAME.
nlohmann::json database_json(const engine::Collection& collection);

// GET /api/skeleton: the joints, a typical figure (rest bones averaged over the clips),
// the compared bones and the joints each stroke gives.
nlohmann::json skeleton_json(const core::Database& db);

// GET /api/clip: clip `c`'s frames as standard-skeleton joint positions at kPlaybackFps.
nlohmann::json clip_json(const core::Database& db, size_t c);

// POST /api/blend?format=json: the blended animation as joint positions, for clients that
// pose their own armature (the Blender add-on retargets with them): "fps", "frame_count",
// "joints" (names), "parents", and "positions", one array of 63 numbers per frame (x, y, z
// of the 21 joints; metres, world, y up), as /api/clip.
nlohmann::json blend_positions_json(const viewer::Animation& anim);

// GET /api/name_maps: the name maps that ship (indexer/name_map.h), so that a client can
// find the standard joints on an armature of Mixamo, CMU or our own naming: "maps", each
// "name", "anchor" ("head": a point is a joint's origin, a bone's head; "tail": the end of
// the bone of that name, as in CMU's ASF) and "joints": {standard joint: name, or
// {"between": [a, b], "at": f}}.
nlohmann::json name_maps_json();

// POST /api/rig_map: the indexer's map for an armature no shipped map fits (the Blender
// add-on asks it for an Unreal mannequin or a Mixamo import whose head has no end bone).
// The body: {"bones": [{"name", "parent" (a name or null), "head": [x, y, z], "tail":
// [x, y, z]}]}, world positions, y up. Each bone is a joint at its head; a bone without
// children ends at its tail, as an end site "NAME_End". The answer: "map", "how" (as
// `index` prints), and "joints": {standard joint: a bone name (its head), {"tail": bone}
// (that bone's tail: an end site, or a head top added along the head bone) or
// {"between": [a, b], "at": f}}. Throws core::InputError naming the field for a bad
// body, or why no map fits.
nlohmann::json rig_map_json(const nlohmann::json& body);

// POST /api/query: the query and the request's options ("top", "all_snapshots",
// "time_sigma", "curve_weight", "curve_window", "text"). Throws RequestTooLarge for a
// request over the limits above (checked before any stroke is read) and core::InputError
// naming the field for a bad value.
struct QueryRequest {
  engine::Query query;
  engine::SearchRequest request;
};
QueryRequest parse_query_request(const nlohmann::json& body);

}  // namespace s2m::app
