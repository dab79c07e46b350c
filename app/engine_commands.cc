// `query`: matching a sketch (one or more key poses, maybe joint curves).

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "app/matching.h"
#include "core/database.h"
#include "engine/combine.h"
#include "engine/curve.h"
#include "engine/curve_matcher.h"
#include "engine/matcher.h"
#include "engine/query.h"

namespace s2m::app {

namespace {

// ---- query ---------------------------------------------------------------------

struct QueryArgs {
  std::string database, sketch;
  int top = 10;
  bool json = false, all_snapshots = false;
  double time_sigma = 0.5, curve_weight = 0.01, curve_window = 1.0;
  EngineArgs engine;
};

// Flags of Equations 3.5 and 3.6 (`eval` has its own copy in app/eval_command.cc).
void add_curve_weight_flags(CLI::App* cmd, double& weight, double& window) {
  cmd->add_option("--curve-weight", weight,
                  "w of Equation 3.6: final score = (1 - w) pose score + w curve score, for queries with curves "
                  "(good pose matches differ in the third decimal, curve scores over 0..1: keep it small)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--curve-window", window,
                  "Seconds either side of the time a key pose matched in a clip within which its curves are sought")
      ->check(CLI::Range(0.1, 5.0))
      ->capture_default_str();
}

// The curve matcher the flags ask for (the pose matcher's backend). Writes why it fell
// back to the CPU to stderr unless `quiet`.
std::unique_ptr<engine::CurveMatcher> open_curve_matcher(const engine::JointTracks& tracks, const EngineArgs& e,
                                                         bool quiet) {
  engine::Backend backend;
  engine::parse_backend(e.backend, backend);
  std::string note;
  auto m = engine::make_curve_matcher(tracks, backend, &note);
  if (!note.empty() && !quiet) std::fprintf(stderr, "note: %s\n", note.c_str());
  return m;
}

std::string joint_name(int j) { return j >= 0 ? std::string(core::kJointName[static_cast<size_t>(j)]) : "-"; }

// Several key poses or curves: one ranking of clips by Equations 3.5 and 3.6.
int run_combined_query(const QueryArgs& a, const engine::Query& query, const core::Database& db,
                       const engine::Matcher& matcher, const engine::MatchOptions& opt) {
  engine::SearchOptions so;
  so.match = opt;
  so.time_sigma = a.time_sigma;
  so.curve_weight = a.curve_weight;
  so.curve_window = a.curve_window;
  const bool any_curve = !query.curves.empty();
  bool any_trajectory = false;
  for (const engine::Curve& c : query.curves) any_trajectory |= c.kind == engine::CurveKind::kTrajectory;
  std::unique_ptr<engine::JointTracks> tracks;
  std::unique_ptr<engine::CurveMatcher> curves;
  if (any_curve) tracks = std::make_unique<engine::JointTracks>(engine::build_joint_tracks(db.motion));
  if (any_trajectory) curves = open_curve_matcher(*tracks, a.engine, a.json);
  const auto start = std::chrono::steady_clock::now();
  const std::vector<engine::ClipMatch> ranked = engine::search_clips(db, matcher, tracks.get(), curves.get(), query, so);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const nlohmann::json results = combined_results(db, ranked, any_curve, a.top);

  if (a.json) {
    nlohmann::json out;
    out["database"] = a.database;
    out["sketch"] = a.sketch;
    out["backend"] = matcher.name();
    out["curve_backend"] = curves ? nlohmann::json(curves->name()) : nlohmann::json(nullptr);
    out["cost"] = engine::to_string(opt.cost);
    out["time_sigma"] = a.time_sigma;
    out["curve_weight"] = a.curve_weight;
    out["curve_window"] = a.curve_window;
    out["milliseconds"] = ms;
    out["curves"] = curve_list(query);
    out["results"] = results;
    // Each key pose on its own, as a one-pose query lists it.
    out["poses"] = match_poses(db, matcher, query, opt, a.top);
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::printf("query %s: %zu key pose%s, %zu curve%s; %zu snapshots of %zu clips, %s backend, %s cost", a.sketch.c_str(),
              query.poses.size(), query.poses.size() == 1 ? "" : "s", query.curves.size(),
              query.curves.size() == 1 ? "" : "s", db.snapshots.size(), db.motion.clips.size(),
              matcher.name().c_str(), engine::to_string(opt.cost));
  if (curves) std::printf(", curves on %s", curves->name().c_str());
  std::printf(", %.1f ms\n", ms);
  for (size_t j = 0; j < query.poses.size(); ++j) {
    if (query.poses[j].time) std::printf("  pose %zu: desired time %.2fs\n", j, *query.poses[j].time);
    else std::printf("  pose %zu: no desired time\n", j);
  }
  for (size_t c = 0; c < query.curves.size(); ++c) {
    const engine::Curve& k = query.curves[c];
    std::printf("  curve %zu: %s of %s%s, from pose %d\n", c, engine::to_string(k.kind), joint_name(k.joint).c_str(),
                k.joint_inferred ? " (the joint nearest its last point)" : "", k.pose);
  }
  if (any_curve)
    std::printf("final = (1 - w) pose + w curve (Equation 3.6), w = %g; pose = Equation 3.5 (sigma %.2f s)\n\n",
                a.curve_weight, a.time_sigma);
  else
    std::printf("final = pose = Equation 3.5 (sigma %.2f s)\n\n", a.time_sigma);
  std::printf("  %4s  %-14s %6s %6s %6s", "rank", "clip", "final", "pose", "curve");
  for (size_t j = 0; j < query.poses.size(); ++j) std::printf("  %-22s", ("pose " + std::to_string(j) + " time score*G").c_str());
  for (size_t c = 0; c < query.curves.size(); ++c) std::printf("  %-24s", ("curve " + std::to_string(c) + " score joint span").c_str());
  std::printf("  description\n");
  for (const auto& x : results) {
    std::printf("  %4d  %-14s %6.3f %6.3f ", x["rank"].get<int>(), x["clip"].get<std::string>().c_str(),
                x["score"].get<double>(), x["pose_score"].get<double>());
    if (any_curve) std::printf("%6.3f", x["curve_score"].get<double>());
    else std::printf("%6s", "-");
    for (const auto& p : x["poses"]) {
      char cell[64];
      std::snprintf(cell, sizeof cell, "%6.2fs %5.3f*%4.2f", p["time"].get<double>(), p["score"].get<double>(),
                    p["time_weight"].get<double>());
      std::printf("  %-22s", cell);
    }
    for (const auto& c : x["curves"]) {
      char cell[80];
      std::snprintf(cell, sizeof cell, "%5.3f %s %.2f-%.2fs", c["score"].get<double>(),
                    c["joint"].get<std::string>().c_str(), c["start"].get<double>(), c["end"].get<double>());
      std::printf("  %-24s", cell);
    }
    std::printf("  %s\n", x["description"].get<std::string>().c_str());
  }
  return 0;
}

int run_query(const QueryArgs& a) {
  const engine::Query query = engine::read_query(a.sketch);
  const core::Database db = core::read_database(a.database);
  const auto matcher = open_matcher(db, a.engine, a.json, a.top);
  const engine::MatchOptions opt = match_options(a.engine, a.all_snapshots);
  if (query.poses.size() > 1 || !query.curves.empty()) {
    if (a.all_snapshots)
      throw std::invalid_argument("--all-snapshots lists one key pose's snapshots; this query has " +
                                  std::to_string(query.poses.size()) + " key poses and " +
                                  std::to_string(query.curves.size()) + " curves");
    return run_combined_query(a, query, db, *matcher, opt);
  }
  nlohmann::json out;
  out["database"] = a.database;
  out["sketch"] = a.sketch;
  out["backend"] = matcher->name();
  out["cost"] = engine::to_string(opt.cost);
  out["poses"] = match_poses(db, *matcher, query, opt, a.top);
  if (a.json) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  for (size_t p = 0; p < query.poses.size(); ++p) {
    const nlohmann::json& results = out["poses"][p]["results"];
    const double ms = out["poses"][p]["milliseconds"].get<double>();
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
  query->add_option("--time-sigma", qa.time_sigma,
                    "Width (standard deviation, seconds) of Equation 3.5's Gaussian: how far from its desired time, "
                    "relative to the first timed key pose, a key pose may match")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  add_curve_weight_flags(query, qa.curve_weight, qa.curve_window);
  add_engine_flags(query, qa.engine, true);

  out.push_back({query, [qa_ptr] { return run_query(*qa_ptr); }});
}

}  // namespace s2m::app
