// `query` and `eval`: matching a sketch (one or more key poses, maybe joint curves),
// and the method's accuracy test.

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
#include "engine/eval.h"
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

// Flags of Equations 3.5 and 3.6, shared by `query` and `eval`.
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
  std::string with_curve;  // joint name, empty: none
  double curve_duration = 1.0, curve_weight = 0.01, curve_window = 1.0;
  EngineArgs engine;
};

int run_eval(const EvalArgs& a) {
  int curve_joint = -1;
  if (!a.with_curve.empty()) {
    curve_joint = core::joint_from_name(a.with_curve);
    if (curve_joint < 0 || curve_joint == core::kLeftHandDummy || curve_joint == core::kRightHandDummy)
      throw std::invalid_argument("--with-curve " + a.with_curve +
                                  ": not a standard joint (right_hand, left_foot, head, pelvis, ...)");
  }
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
  opt.curve_joint = curve_joint;
  opt.curve_duration = a.curve_duration;
  opt.curve_weight = a.curve_weight;
  opt.curve_window = a.curve_window;
  std::unique_ptr<engine::JointTracks> tracks;
  std::unique_ptr<engine::CurveMatcher> curves;
  if (curve_joint >= 0) {
    tracks = std::make_unique<engine::JointTracks>(engine::build_joint_tracks(db.motion));
    curves = open_curve_matcher(*tracks, a.engine, a.json);
  }
  const auto start = std::chrono::steady_clock::now();
  const std::vector<engine::EvalRow> rows =
      curves ? engine::evaluate(db, *matcher, *tracks, *curves, opt) : engine::evaluate(db.snapshots, *matcher, opt);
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
    out["with_curve"] = curve_joint >= 0 ? nlohmann::json(a.with_curve) : nlohmann::json(nullptr);
    if (curves) {
      out["curve_backend"] = curves->name();
      out["curve_duration"] = a.curve_duration;
      out["curve_weight"] = a.curve_weight;
      out["curve_window"] = a.curve_window;
    }
    out["seconds"] = secs;
    out["rows"] = nlohmann::json::array();
    for (const auto& r : rows) {
      nlohmann::json success;
      for (size_t n = 0; n < engine::kSuccessRanks.size(); ++n) success[std::to_string(engine::kSuccessRanks[n])] = r.success[n];
      out["rows"].push_back({{"cost", engine::to_string(r.cost)},
                             {"jitter", r.jitter},
                             {"curve", r.curve_joint >= 0 ? nlohmann::json(joint_name(r.curve_joint)) : nlohmann::json(nullptr)},
                             {"share_with_curve", r.curve_share},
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
  if (curves)
    std::printf("\ncurve rows: %s's trajectory over %.2f s around the query time, jittered alike at knots every %.2f s; "
                "final = (1 - %.2f) pose + %.2f curve; curves sought +-%.2f s around each clip's match, on %s",
                a.with_curve.c_str(), a.curve_duration, engine::kCurveKnotSeconds, a.curve_weight, a.curve_weight,
                a.curve_window, curves->name().c_str());
  std::printf("\n\n  %-7s %-7s %-11s", "jitter", "cost", "curve");
  for (int n : engine::kSuccessRanks) std::printf("  top-%-3d", n);
  std::printf("  pose-err  <15deg\n");
  for (const auto& r : rows) {
    std::printf("  %-7.3f %-7s %-11s", r.jitter, engine::to_string(r.cost), joint_name(r.curve_joint).c_str());
    for (double s : r.success) std::printf("  %5.1f%% ", 100 * s);
    std::printf("  %6.1f   %5.1f%%\n", r.median_pose_error, 100 * r.share_under_15);
  }
  std::printf("\n(top-n: share of queries whose own clip is among the first n clips; pose-err: median degrees "
              "between true and top-1 bone directions)\n");
  for (const auto& r : rows)
    if (r.curve_joint >= 0)
      std::printf("jitter %.3f, %s: %.1f%% of the queries carried a curve (the others' %s moved less than %.0f%% of "
                  "the figure's height on screen, and are ranked by the pose alone)\n",
                  r.jitter, engine::to_string(r.cost), 100 * r.curve_share, a.with_curve.c_str(),
                  100 * engine::kCurveMinPath);
  std::printf("%.1f s\n", secs);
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
  eval->add_option("--with-curve", ea.with_curve,
                   "Also run every row with the queries carrying this joint's true trajectory (e.g. right_hand), "
                   "projected and jittered like the pose, and show both");
  eval->add_option("--curve-duration", ea.curve_duration, "Seconds of trajectory drawn, centred on the query's time")
      ->check(CLI::Range(0.1, 10.0))
      ->capture_default_str();
  add_curve_weight_flags(eval, ea.curve_weight, ea.curve_window);
  add_engine_flags(eval, ea.engine, false);

  out.push_back({eval, [ea_ptr] { return run_eval(*ea_ptr); }});
}

}  // namespace s2m::app
