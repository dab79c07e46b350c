#pragma once
// What `eval` prints: the rows of engine::evaluate as tables or as JSON.

#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/database.h"
#include "engine/match/curve_matcher.h"
#include "engine/search/collection.h"
#include "eval/eval.h"

namespace s2m::app {

// The run a report describes.
struct EvalRun {
  std::string database;
  std::string backend, curve_backend;  // curve_backend: empty without --with-curve
  size_t snapshots = 0, clips = 0;
  const engine::EvalOptions* options = nullptr;
  std::string with_curve;  // joint name, empty: none
  std::string leave_out;   // as given ("each", "05,16"), empty: none
  double seconds = 0;
};

// Every field of every row, and the run's settings (seed included).
nlohmann::json eval_json(const EvalRun& run, const std::vector<engine::EvalRow>& rows);

// The tables: pose errors against the floor, own clip among the first n (when
// searched), action retrieval with a line per label.
void print_eval_tables(const EvalRun& run, const std::vector<engine::EvalRow>& rows);

// What a run of the accuracy test needs besides its options: the names the record
// gives it, and whether to fit the error model on its queries (--calibrate).
struct EvalRunSpec {
  std::string database;    // the file, as given: the record's name and the model's place
  std::string with_curve;  // joint name, empty: none
  std::string leave_out;   // as given ("each", "05,16"), empty: none
  std::string input;       // "joints", "strokes" or "image", for the model's fitted_on
  bool calibrate = false;
};
struct EvalOutcome {
  std::vector<engine::EvalRow> rows;
  EvalRun run;  // run.options points at the options evaluated
  std::optional<engine::ErrorModel> model;  // fitted and written to model_path with calibrate
  std::string model_path;
};
// Whether a run of these options can fit the error model: leave-out queries of one cost
// and one key pose, re-ranked by consensus (what the model reads).
inline bool can_calibrate(const engine::EvalOptions& opt, const engine::SearcherOptions& search) {
  return opt.leave_out.active() && search.consensus.candidates > 1 && opt.costs.size() == 1 && opt.key_poses == 1;
}

// The test as `eval` runs it, for the command and the Python module alike: the rows
// (each followed by its curve row when `curves` is given), the run's record (seconds
// timed), and with spec.calibrate the error model fitted on the queries' first results
// and written beside the database. The caller checks first that the options allow a
// calibration. Throws as engine::evaluate and engine::fit_error_model do.
EvalOutcome run_evaluation(const core::Database& db, const engine::Collection& collection,
                           const engine::JointTracks* tracks, const engine::CurveMatcher* curves,
                           engine::EvalOptions& opt, const EvalRunSpec& spec);

// --trace: every query of every row as a CSV line to `path` (`out` kept open by the
// caller for the run), chained after opt.trace. Throws core::InputError naming `path`
// when it cannot be written.
void add_trace_writer(engine::EvalOptions& opt, const std::string& path, const core::Database& db, std::ofstream& out);
// --dump: for ranking research, every query's results in eval's order, each with its
// true pose error, and the pose distances between them, as JSON lines; the first line
// lists the clips' labels.
void add_dump_writer(engine::EvalOptions& opt, const std::string& path, const core::Database& db, std::ofstream& out);

}  // namespace s2m::app
