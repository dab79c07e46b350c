// `eval`: the method's accuracy test.

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "app/matching.h"
#include "app/result_json.h"
#include "core/database.h"
#include "engine/combine.h"
#include "engine/curve.h"
#include "engine/curve_matcher.h"
#include "engine/eval.h"
#include "engine/matcher.h"
#include "engine/query.h"

namespace s2m::app {

namespace {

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
  if (a.cost == "points") opt.costs = {engine::Cost::kPoints};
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

void add_eval_command(CLI::App& app, std::vector<Command>& out) {
  auto ea_ptr = std::make_shared<EvalArgs>();
  EvalArgs& ea = *ea_ptr;
  CLI::App* eval = app.add_subcommand(
      "eval", "The method's accuracy test (section 5.2): random snapshots drawn from random cameras, jittered, queried");
  eval->add_option("database", ea.database, "Database file written by `index`")->required();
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
  eval->add_option("--cost", ea.cost, "points, angle, or both side by side")
      ->check(CLI::IsMember({"points", "angle", "both"}))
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
