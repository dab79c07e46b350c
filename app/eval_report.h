#pragma once
// What `eval` prints: the rows of engine::evaluate as tables or as JSON.

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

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

// --trace: every query of every row as a CSV line to `path` (`out` kept open by the
// caller for the run), chained after opt.trace. Throws core::InputError naming `path`
// when it cannot be written.
void add_trace_writer(engine::EvalOptions& opt, const std::string& path, const core::Database& db, std::ofstream& out);
// --dump: for ranking research, every query's results in eval's order, each with its
// true pose error, and the pose distances between them, as JSON lines; the first line
// lists the clips' labels.
void add_dump_writer(engine::EvalOptions& opt, const std::string& path, const core::Database& db, std::ofstream& out);

}  // namespace s2m::app
