// `query` and `eval`: matching a sketch, and the method's accuracy test.

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "core/database.h"
#include "engine/eval.h"
#include "engine/matcher.h"
#include "engine/query.h"

namespace s2m::app {

namespace {

// Flags every engine command shares.

struct EngineArgs {
  std::string backend = "auto";
  std::string cost = "vector";
  int iterations = 5;
  float shrink = 3.0f;
  std::vector<float> pitch_range = {-10.0f, 55.0f};
};

void add_engine_flags(CLI::App* cmd, EngineArgs& e, bool with_cost) {
  cmd->add_option("--backend", e.backend,
                  "cpu (all cores), vulkan (compute shaders), auto (Vulkan if a device works, else the CPU) "
                  "or reference (the literal, single-threaded Algorithm 3)")
      ->check(CLI::IsMember({"cpu", "vulkan", "auto", "reference"}))
      ->capture_default_str();
  if (with_cost)
    cmd->add_option("--cost", e.cost,
                    "vector (default: drawn vs projected bone vectors, scale-free) or angle (the method's Equation "
                    "3.2 with the Table 4.1 weights)")
        ->check(CLI::IsMember({"vector", "angle"}))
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
}

engine::CameraSearch camera_search(const EngineArgs& e) {
  engine::CameraSearch s;
  s.iterations = e.iterations;
  s.shrink = e.shrink;
  s.pitch_min = e.pitch_range.at(0);
  s.pitch_max = e.pitch_range.at(1);
  if (!(s.pitch_min < s.pitch_max) || s.pitch_min < -89 || s.pitch_max > 89)
    throw std::invalid_argument("--pitch-range needs MIN < MAX within -89..89 degrees");
  return s;
}

// The Vulkan backend returns at most this many results; `auto` uses the CPU beyond it.
constexpr int kVulkanMaxResults = 1024;

std::unique_ptr<engine::Matcher> open_matcher(const core::Database& db, const EngineArgs& e, bool quiet, int k) {
  engine::Backend backend;
  engine::parse_backend(e.backend, backend);
  std::string note;
  if (backend == engine::Backend::kAuto && k > kVulkanMaxResults) {
    backend = engine::Backend::kCpu;
    note = "the Vulkan backend returns at most " + std::to_string(kVulkanMaxResults) + " results (asked for " +
           std::to_string(k) + "), using the CPU backend";
  }
  auto m = engine::make_matcher(db.snapshots, db.motion, backend, &note);
  if (!note.empty() && !quiet) std::fprintf(stderr, "note: %s\n", note.c_str());
  return m;
}

// ---- query ---------------------------------------------------------------------

struct QueryArgs {
  std::string database, sketch;
  int top = 10;
  bool json = false, all_snapshots = false;
  EngineArgs engine;
};

int run_query(const QueryArgs& a) {
  const engine::Query query = engine::read_query(a.sketch);
  const core::Database db = core::read_database(a.database);
  const auto matcher = open_matcher(db, a.engine, a.json, a.top);
  engine::MatchOptions opt;
  engine::parse_cost(a.engine.cost, opt.cost);
  opt.search = camera_search(a.engine);
  opt.per_clip = !a.all_snapshots;
  nlohmann::json out;
  out["database"] = a.database;
  out["sketch"] = a.sketch;
  out["backend"] = matcher->name();
  out["cost"] = engine::to_string(opt.cost);
  out["poses"] = nlohmann::json::array();
  for (size_t p = 0; p < query.poses.size(); ++p) {
    const auto start = std::chrono::steady_clock::now();
    const engine::MatchResults r = matcher->match(query.poses[p].skeleton, a.top, opt);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    nlohmann::json results = nlohmann::json::array();
    for (size_t i = 0; i < r.size() && r.snapshot[i] >= 0; ++i) {
      const size_t s = static_cast<size_t>(r.snapshot[i]);
      const core::ClipInfo& clip = db.motion.clips[static_cast<size_t>(db.snapshots.clip[s])];
      results.push_back({{"rank", i + 1},
                         {"clip", clip.name},
                         {"description", clip.description},
                         {"snapshot", r.snapshot[i]},
                         {"frame", db.snapshots.frame[s]},
                         {"time", db.snapshots.time[s]},
                         {"score", r.score[i]},
                         {"yaw", r.yaw[i]},
                         {"pitch", r.pitch[i]},
                         {"arms_swapped", (r.swapped[i] & 1) != 0},
                         {"legs_swapped", (r.swapped[i] & 2) != 0}});
    }
    out["poses"].push_back({{"pose", p}, {"milliseconds", ms}, {"results", results}});
    if (a.json) continue;
    std::printf("pose %zu of %s: %zu snapshots of %zu clips, %s backend, %s cost, %.1f ms\n", p, a.sketch.c_str(),
                db.snapshots.size(), db.motion.clips.size(), matcher->name().c_str(), engine::to_string(opt.cost), ms);
    std::printf("  %4s  %-14s %6s %7s %6s %6s %6s  %-10s %s\n", "rank", "clip", "frame", "time", "score", "yaw",
                "pitch", "swapped", "description");
    for (const auto& x : results) {
      const std::string swapped = std::string(x["arms_swapped"] ? "arms " : "") + (x["legs_swapped"] ? "legs" : "");
      std::printf("  %4d  %-14s %6d %6.2fs %6.3f %6.1f %6.1f  %-10s %s\n", x["rank"].get<int>(),
                  x["clip"].get<std::string>().c_str(), x["frame"].get<int>(), x["time"].get<double>(),
                  x["score"].get<double>(), x["yaw"].get<double>(), x["pitch"].get<double>(),
                  swapped.empty() ? "-" : swapped.c_str(), x["description"].get<std::string>().c_str());
    }
  }
  if (a.json) std::cout << out.dump(2) << "\n";
  return 0;
}

// ---- eval ----------------------------------------------------------------------

struct EvalArgs {
  std::string database;
  int queries = 1000;
  std::vector<double> jitter = {0.01, 0.02, 0.05};
  double extremity_jitter = -1;
  double distort = 0;
  std::string cost = "both";
  uint64_t seed = 1;
  bool json = false;
  EngineArgs engine;
};

int run_eval(const EvalArgs& a) {
  const core::Database db = core::read_database(a.database);
  const auto matcher = open_matcher(db, a.engine, a.json, engine::kSuccessRanks.back());
  engine::EvalOptions opt;
  opt.queries = a.queries;
  opt.jitter = a.jitter;
  opt.extremity_jitter = a.extremity_jitter;
  opt.distort = a.distort;
  opt.seed = a.seed;
  opt.search = camera_search(a.engine);
  if (a.cost == "vector") opt.costs = {engine::Cost::kVector};
  if (a.cost == "angle") opt.costs = {engine::Cost::kAngle};
  const auto start = std::chrono::steady_clock::now();
  const std::vector<engine::EvalRow> rows = engine::evaluate(db.snapshots, *matcher, opt);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (a.json) {
    nlohmann::json out;
    out["database"] = a.database;
    out["backend"] = matcher->name();
    out["snapshots"] = db.snapshots.size();
    out["clips"] = db.motion.clips.size();
    out["queries"] = a.queries;
    out["seed"] = a.seed;
    out["extremity_jitter"] = a.extremity_jitter;
    out["distort"] = a.distort;
    out["seconds"] = secs;
    out["rows"] = nlohmann::json::array();
    for (const auto& r : rows) {
      nlohmann::json success;
      for (size_t n = 0; n < engine::kSuccessRanks.size(); ++n) success[std::to_string(engine::kSuccessRanks[n])] = r.success[n];
      out["rows"].push_back({{"cost", engine::to_string(r.cost)},
                             {"jitter", r.jitter},
                             {"success", success},
                             {"median_pose_error_deg", r.median_pose_error},
                             {"share_pose_error_under_15_deg", r.share_under_15}});
    }
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::printf("eval of %s: %zu snapshots of %zu clips, %d queries per row, seed %llu, %s backend\n", a.database.c_str(),
              db.snapshots.size(), db.motion.clips.size(), a.queries, static_cast<unsigned long long>(a.seed),
              matcher->name().c_str());
  std::printf("cameras: yaw 0-360, pitch 0-45 degrees; jitter in fractions of the figure's height");
  if (a.extremity_jitter >= 0) std::printf(", hands and feet %.3f", a.extremity_jitter);
  if (a.distort > 0) std::printf(", bones scaled by up to +-%.0f%%", a.distort * 100);
  std::printf("\n\n  %-7s %-7s", "jitter", "cost");
  for (int n : engine::kSuccessRanks) std::printf("  top-%-3d", n);
  std::printf("  pose-err  <15deg\n");
  for (const auto& r : rows) {
    std::printf("  %-7.3f %-7s", r.jitter, engine::to_string(r.cost));
    for (double s : r.success) std::printf("  %5.1f%% ", 100 * s);
    std::printf("  %6.1f   %5.1f%%\n", r.median_pose_error, 100 * r.share_under_15);
  }
  std::printf("\n(top-n: share of queries whose own clip is among the first n clips; pose-err: median degrees "
              "between true and top-1 bone directions)\n%.1f s\n", secs);
  return 0;
}

}  // namespace

void add_engine_commands(CLI::App& app, std::vector<Command>& out) {
  auto qa_ptr = std::make_shared<QueryArgs>();
  QueryArgs& qa = *qa_ptr;
  CLI::App* query = app.add_subcommand("query", "Find the clips whose poses look like a sketch");
  query->add_option("database", qa.database, "Database file written by `index`")->required()->check(CLI::ExistingFile);
  query->add_option("sketch", qa.sketch, "Query JSON (strokes or joints per pose; see README)")
      ->required()
      ->check(CLI::ExistingFile);
  query->add_option("-k,--top", qa.top, "How many results")->check(CLI::Range(1, 100000))->capture_default_str();
  query->add_flag("--all-snapshots", qa.all_snapshots, "List every snapshot, not only the best one of each clip");
  query->add_flag("--json", qa.json, "Print JSON instead of a table");
  add_engine_flags(query, qa.engine, true);

  out.push_back({query, [qa_ptr] { return run_query(*qa_ptr); }});
  auto ea_ptr = std::make_shared<EvalArgs>();
  EvalArgs& ea = *ea_ptr;
  CLI::App* eval = app.add_subcommand(
      "eval", "The method's accuracy test (section 5.2): random snapshots drawn from random cameras, jittered, queried");
  eval->add_option("database", ea.database, "Database file written by `index`")->required()->check(CLI::ExistingFile);
  eval->add_option("--queries", ea.queries, "Queries per jitter level and cost")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  eval->add_option("--jitter", ea.jitter, "Jitter levels: each joint moves up to this fraction of the figure's height")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  eval->add_option("--extremity-jitter", ea.extremity_jitter, "Jitter of hands and feet (default: as the others)")
      ->check(CLI::Range(0.0, 1.0));
  eval->add_option("--distort", ea.distort, "Scale every drawn bone by a random factor within 1 +- this")
      ->check(CLI::Range(0.0, 0.9))
      ->capture_default_str();
  eval->add_option("--cost", ea.cost, "vector, angle, or both side by side")
      ->check(CLI::IsMember({"vector", "angle", "both"}))
      ->capture_default_str();
  eval->add_option("--seed", ea.seed, "Random seed: the same seed draws the same queries")->capture_default_str();
  eval->add_flag("--json", ea.json, "Print JSON instead of a table");
  add_engine_flags(eval, ea.engine, false);

  out.push_back({eval, [ea_ptr] { return run_eval(*ea_ptr); }});
}

}  // namespace s2m::app
