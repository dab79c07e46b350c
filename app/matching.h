#pragma once
// The engine flags every command that matches sketches shares (`query`, `eval`,
// `serve`), and the searcher or matcher they ask for.

#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

#include "core/database.h"
#include "engine/match/curve.h"
#include "engine/match/curve_matcher.h"
#include "engine/match/matcher.h"
#include "engine/search/search.h"

namespace s2m::app {

struct EngineArgs {
  std::string backend = "auto";
  std::string cost = "points";
  int iterations = 5;
  float shrink = 3.0f;
  std::vector<float> pitch_range = {-10.0f, 55.0f};  // degrees
  bool ann = false;        // --ann: candidates from the database's ANN index
  std::string ann_index;   // --ann-index FILE (implies --ann); else "<database>.ann"
  engine::AnnSearch ann_search;
  int consensus = engine::ConsensusOptions{}.candidates;
  double consensus_margin = engine::ConsensusOptions{}.margin;
  double diversity = engine::ConsensusOptions{}.diversity;
  std::string calibration;  // the error model's file; empty: DATABASE.calibration.json if it exists; "none": off
};

// --backend, --cost (when `with_cost`), --iterations, --shrink, --pitch-range, --consensus,
// --calibration (when `with_calibration`).
void add_engine_flags(CLI::App* cmd, EngineArgs& e, bool with_cost, bool with_calibration = true);

// The ANN index the flags ask for (null without --ann), read and checked against `db`
// (the database read from `database_path`); throws InputError as AnnIndex::load does.
std::shared_ptr<const engine::AnnIndex> open_ann(const EngineArgs& e, const std::string& database_path,
                                                 const core::SnapshotDb& db);

// The camera search the flags ask for (radians); throws std::invalid_argument for a bad pitch range.
engine::CameraSearch camera_search(const EngineArgs& e);

// Backend, cost, camera search and consensus from the flags, for requests of up to
// `max_results`; with `db`, also the error model of the database read from
// `database_path` (--calibration), refused with core::InputError when it is another
// database's.
engine::SearcherOptions searcher_options(const EngineArgs& e, int max_results, const core::Database* db = nullptr,
                                         const std::string& database_path = "");

// Writes a backend's note ("no usable Vulkan device ..., using the CPU backend") to
// stderr unless `quiet`.
engine::NoteSink stderr_notes(bool quiet);

// The matcher the flags ask for, able to return `max_results` results (behind the ANN
// candidate stage when `ann` is given).
std::unique_ptr<engine::Matcher> open_matcher(const core::Database& db, const EngineArgs& e, bool quiet,
                                              int max_results, std::shared_ptr<const engine::AnnIndex> ann = nullptr);

// The curve matcher the flags ask for (the pose matcher's backend), notes as above.
std::unique_ptr<engine::CurveMatcher> open_curve_matcher(const engine::JointTracks& tracks, const EngineArgs& e,
                                                         bool quiet);

}  // namespace s2m::app
