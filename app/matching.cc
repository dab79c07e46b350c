#include "app/matching.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace s2m::app {

void add_engine_flags(CLI::App* cmd, EngineArgs& e, bool with_cost, bool with_calibration) {
  cmd->add_option("--backend", e.backend,
                  "cpu (all cores), vulkan (compute shaders), auto (Vulkan if a device works, else the CPU) "
                  "or reference (the literal, single-threaded Algorithm 3)")
      ->check(CLI::IsMember({"cpu", "vulkan", "auto", "reference"}))
      ->capture_default_str();
  if (with_cost)
    cmd->add_option("--cost", e.cost,
                    "points (default: the drawn and the projected joints as two centred, scaled point sets) or "
                    "angle (the method's Equation 3.2 with the Table 4.1 weights)")
        ->check(CLI::IsMember({"points", "angle"}))
        ->capture_default_str();
  cmd->add_option("--iterations", e.iterations,
                  "Camera search iterations: 5 x 5 yaw/pitch grids, each 3 times finer than the last "
                  "(5: yaw to 0.9 degrees)")
      ->check(CLI::Range(1, 12))
      ->capture_default_str();
  cmd->add_option("--shrink", e.shrink, "How much finer each camera-search iteration's grid is than the last")
      ->check(CLI::Range(1.5, 5.0))
      ->capture_default_str();
  cmd->add_option("--pitch-range", e.pitch_range, "Camera pitches searched, degrees above the horizon: MIN,MAX")
      ->delimiter(',')
      ->expected(2)
      ->capture_default_str();
  cmd->add_flag("--ann", e.ann,
                "Candidates from the database's FLANN index (<database>.ann, built by index --ann), rescored by the "
                "exact camera search: faster on large databases, may miss a few of the exhaustive results");
  cmd->add_option("--ann-index", e.ann_index, "ANN index file to use instead of <database>.ann (implies --ann)");
  cmd->add_option("--ann-neighbours", e.ann_search.neighbours, "ANN: nearest descriptors fetched per labelling")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--ann-checks", e.ann_search.checks, "ANN: index leaves visited per labelling (precision)")
      ->check(CLI::Range(1, 100000000))
      ->capture_default_str();
  cmd->add_option("--consensus", e.consensus,
                  "Re-rank a key pose's first N results so the first is the pose the others agree with most "
                  "(engine/rank/consensus.h; 0: the matcher's order)")
      ->check(CLI::Range(0, 32))
      ->capture_default_str();
  cmd->add_option("--consensus-margin", e.consensus_margin,
                  "Only results scoring within this of the best are re-ranked by consensus")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--diversity", e.diversity,
                  "After the first result, a result within 10 degrees (3D) of one above it gives way by up to this "
                  "much score to other readings of the drawing (engine/rank/consensus.h; 0: off)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  if (with_calibration)
    cmd->add_option("--calibration", e.calibration,
                    "Error model for the results' estimated pose error (written by `eval --calibrate`); default: "
                    "DATABASE.calibration.json when it exists; none: no estimate");
}

std::shared_ptr<const engine::AnnIndex> open_ann(const EngineArgs& e, const std::string& database_path,
                                                 const core::SnapshotDb& db) {
  if (!e.ann && e.ann_index.empty()) return nullptr;
  if (e.ann_index.empty() && database_path.empty()) throw std::invalid_argument("--ann needs the database's path");
  const std::string file = e.ann_index.empty() ? engine::ann_path(database_path).string() : e.ann_index;
  return std::make_shared<const engine::AnnIndex>(engine::AnnIndex::load(file, db));
}

engine::CameraSearch camera_search(const EngineArgs& e) {
  engine::CameraSearch s;
  s.iterations = e.iterations;
  s.shrink = e.shrink;
  const float lo = e.pitch_range.at(0), hi = e.pitch_range.at(1);
  if (!(lo < hi) || lo < -89 || hi > 89)
    throw std::invalid_argument("--pitch-range needs MIN < MAX within -89..89 degrees");
  s.pitch_min = lo * static_cast<float>(M_PI / 180.0);
  s.pitch_max = hi * static_cast<float>(M_PI / 180.0);
  return s;
}

engine::SearcherOptions searcher_options(const EngineArgs& e, int max_results, const core::Database* db,
                                         const std::string& database_path) {
  engine::SearcherOptions o;
  o.consensus.candidates = e.consensus;
  o.consensus.margin = e.consensus_margin;
  o.consensus.diversity = e.diversity;
  if (db && e.calibration != "none" && !(e.calibration.empty() && database_path.empty())) {
    const bool given = !e.calibration.empty();
    const std::string path = given ? e.calibration : engine::calibration_path(database_path);
    o.error_model = engine::read_error_model(path, engine::database_fingerprint(db->snapshots));
    if (given && !o.error_model) throw core::InputError(path, "--calibration: no such file");
  }
  if (!engine::parse_backend(e.backend, o.backend)) throw std::invalid_argument("--backend " + e.backend);
  if (!engine::parse_cost(e.cost, o.cost)) throw std::invalid_argument("--cost " + e.cost);
  o.search = camera_search(e);
  o.max_results = max_results;
  o.ann_search = e.ann_search;
  return o;
}

engine::NoteSink stderr_notes(bool quiet) {
  // A sink that drops the notes, never an empty one: callers call it without checking.
  if (quiet) return [](const std::string&) {};
  return [](const std::string& note) { std::fprintf(stderr, "note: %s\n", note.c_str()); };
}

std::unique_ptr<engine::Matcher> open_matcher(const core::Database& db, const EngineArgs& e, bool quiet,
                                              int max_results, std::shared_ptr<const engine::AnnIndex> ann) {
  const engine::SearcherOptions o = searcher_options(e, max_results);
  std::string note;
  auto m = engine::make_matcher(db.snapshots, db.motion, o.backend, &note, max_results);
  if (!note.empty()) stderr_notes(quiet)(note);
  if (ann)
    m = engine::make_ann_matcher(db.snapshots, db.motion.clips.size(), std::move(ann), e.ann_search, std::move(m));
  return m;
}

std::unique_ptr<engine::CurveMatcher> open_curve_matcher(const engine::JointTracks& tracks, const EngineArgs& e,
                                                         bool quiet) {
  engine::Backend backend;
  if (!engine::parse_backend(e.backend, backend)) throw std::invalid_argument("--backend " + e.backend);
  std::string note;
  auto m = engine::make_curve_matcher(tracks, backend, &note);
  if (!note.empty()) stderr_notes(quiet)(note);
  return m;
}

}  // namespace s2m::app
