#pragma once
// What every command that matches sketches shares (`query`, `eval`, `serve`): the
// engine flags, opening a matcher, and the JSON of a query's results.

#include <CLI/CLI.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/database.h"
#include "engine/combine.h"
#include "engine/matcher.h"
#include "engine/query.h"

namespace s2m::app {

struct EngineArgs {
  std::string backend = "auto";
  std::string cost = "vector";
  int iterations = 5;
  float shrink = 3.0f;
  std::vector<float> pitch_range = {-10.0f, 55.0f};
};

// --backend, --cost (when `with_cost`), --iterations, --shrink, --pitch-range.
void add_engine_flags(CLI::App* cmd, EngineArgs& e, bool with_cost);

// The camera search the flags ask for; throws std::invalid_argument for a bad pitch range.
engine::CameraSearch camera_search(const EngineArgs& e);

// Cost and camera search from the flags; the best snapshot of each clip unless `all_snapshots`.
engine::MatchOptions match_options(const EngineArgs& e, bool all_snapshots);

// The Vulkan backend returns at most this many results; `auto` uses the CPU beyond it.
inline constexpr int kVulkanMaxResults = 1024;

// The matcher the flags ask for, able to return `k` results. Writes why it fell back to
// the CPU to stderr unless `quiet`.
std::unique_ptr<engine::Matcher> open_matcher(const core::Database& db, const EngineArgs& e, bool quiet, int k);

// Matches every key pose of `query` on its own and returns, as `query --json` prints it,
//   [ { "pose": p, "milliseconds": ms, "results": [ { "rank", "clip", "description",
//       "snapshot", "frame", "time", "score", "yaw", "pitch", "arms_swapped",
//       "legs_swapped" }, ... ] }, ... ]
// with the best `top` results of each pose, best first.
nlohmann::json match_poses(const core::Database& db, const engine::Matcher& matcher, const engine::Query& query,
                           const engine::MatchOptions& options, int top);

// A whole query ranked as one (engine/combine.h: key poses by Equation 3.5, curves by
// Equation 3.6), the best `top` clips as `query --json` prints them:
//   [ { "rank", "clip", "description", "score", "pose_score", "curve_score" (null
//       without curves), "poses": [ { "pose", "snapshot", "frame", "time", "score",
//       "time_weight", "yaw", "pitch", "arms_swapped", "legs_swapped" }, ... ],
//       "curves": [ { "curve", "joint", "score", "start", "end" }, ... ] }, ... ]
nlohmann::json combined_results(const core::Database& db, const std::vector<engine::ClipMatch>& ranked, bool any_curve,
                                int top);

// The query's curves as parsed: [ { "kind", "joint", "joint_inferred", "pose", "points" } ].
nlohmann::json curve_list(const engine::Query& query);

}  // namespace s2m::app
