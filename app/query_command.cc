// `query`: one sketch (one or more key poses, maybe joint curves) against a database,
// through the one search (engine/search.h), printed as a table or as JSON (result_json.h).

#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "app/commands.h"
#include "app/matching.h"
#include "app/result_json.h"
#include "core/database.h"
#include "engine/query.h"
#include "engine/search.h"

namespace s2m::app {

namespace {

using nlohmann::json;

struct QueryArgs {
  std::string database, sketch;
  int top = 10;
  bool json = false, all_snapshots = false;
  engine::SearchRequest request;
  EngineArgs engine;
};

void print_pose_table(const QueryArgs& a, const engine::Searcher& s, const json& out) {
  const core::Database& db = s.database();
  for (const json& pose : out["poses"]) {
    std::printf("pose %d of %s: %zu snapshots of %zu clips, %s backend, %s cost, %.1f ms\n", pose["pose"].get<int>(),
                a.sketch.c_str(), db.snapshots.size(), db.motion.clips.size(), s.matcher().name().c_str(),
                engine::to_string(s.options().cost), pose["milliseconds"].get<double>());
    const json& fig = pose["figure"];
    if (fig["drawn"] != fig["compared"])
      std::printf("  matched on %d of the figure's %d points (%s): a partial sketch fits many poses\n",
                  fig["drawn"].get<int>(), fig["compared"].get<int>(), fig["parts"].dump().c_str());
    // "~error": the estimated pose error in degrees, when the database has an error model.
    std::printf("  %4s  %-14s %6s %7s %6s %6s %6s %6s  %-10s %s\n", "rank", "clip", "frame", "time", "score",
                "~error", "yaw", "pitch", "swapped", "description");
    for (const json& x : pose["results"]) {
      const std::string swapped = std::string(x["arms_swapped"] ? "arms " : "") + (x["legs_swapped"] ? "legs" : "");
      char estimate[16] = "-";
      if (x["error_estimate_deg"].is_number())
        std::snprintf(estimate, sizeof estimate, "%.0f deg", x["error_estimate_deg"].get<double>());
      std::printf("  %4d  %-14s %6d %6.2fs %6.3f %6s %6.1f %6.1f  %-10s %s\n", x["rank"].get<int>(),
                  x["clip"].get<std::string>().c_str(), x["frame"].get<int>(), x["time"].get<double>(),
                  x["score"].get<double>(), estimate, x["yaw"].get<double>(), x["pitch"].get<double>(),
                  swapped.empty() ? "-" : swapped.c_str(), x["description"].get<std::string>().c_str());
    }
  }
}

void print_combined_table(const QueryArgs& a, const engine::Searcher& s, const engine::Query& query, const json& out) {
  const core::Database& db = s.database();
  const bool any_curve = !query.curves.empty();
  std::printf("query %s: %zu key pose%s, %zu curve%s; %zu snapshots of %zu clips, %s backend, %s cost",
              a.sketch.c_str(), query.poses.size(), query.poses.size() == 1 ? "" : "s", query.curves.size(),
              query.curves.size() == 1 ? "" : "s", db.snapshots.size(), db.motion.clips.size(),
              s.matcher().name().c_str(), engine::to_string(s.options().cost));
  if (!out["curve_backend"].is_null()) std::printf(", curves on %s", out["curve_backend"].get<std::string>().c_str());
  std::printf(", %.1f ms\n", out["milliseconds"].get<double>());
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
                a.request.curve_weight, a.request.time_sigma);
  else
    std::printf("final = pose = Equation 3.5 (sigma %.2f s)\n\n", a.request.time_sigma);
  std::printf("  %4s  %-14s %6s %6s %6s", "rank", "clip", "final", "pose", "curve");
  for (size_t j = 0; j < query.poses.size(); ++j)
    std::printf("  %-22s", ("pose " + std::to_string(j) + " time score*G").c_str());
  for (size_t c = 0; c < query.curves.size(); ++c)
    std::printf("  %-24s", ("curve " + std::to_string(c) + " score joint span").c_str());
  std::printf("  description\n");
  for (const json& x : out["results"]) {
    std::printf("  %4d  %-14s %6.3f %6.3f ", x["rank"].get<int>(), x["clip"].get<std::string>().c_str(),
                x["score"].get<double>(), x["pose_score"].get<double>());
    if (any_curve) std::printf("%6.3f", x["curve_score"].get<double>());
    else std::printf("%6s", "-");
    for (const json& p : x["poses"]) {
      char cell[64];
      std::snprintf(cell, sizeof cell, "%6.2fs %5.3f*%4.2f", p["time"].get<double>(), p["score"].get<double>(),
                    p["time_weight"].get<double>());
      std::printf("  %-22s", cell);
    }
    for (const json& c : x["curves"]) {
      char cell[80];
      std::snprintf(cell, sizeof cell, "%5.3f %s %.2f-%.2fs", c["score"].get<double>(),
                    c["joint"].get<std::string>().c_str(), c["start"].get<double>(), c["end"].get<double>());
      std::printf("  %-24s", cell);
    }
    std::printf("  %s\n", x["description"].get<std::string>().c_str());
  }
}

int run_query(QueryArgs& a) {
  const engine::Query query = engine::read_query(a.sketch);
  const core::Database db = core::read_database(a.database);
  const engine::Searcher searcher(db, searcher_options(a.engine, a.top, &db, a.database), stderr_notes(a.json));
  a.request.top = a.top;
  a.request.all_snapshots = a.all_snapshots;
  const bool combined = query.poses.size() > 1 || !query.curves.empty();
  if (combined && a.all_snapshots)
    throw std::invalid_argument("--all-snapshots lists one key pose's snapshots; this query has " +
                                std::to_string(query.poses.size()) + " key poses and " +
                                std::to_string(query.curves.size()) + " curves");
  const engine::SearchResult result = searcher.search(query, a.request);
  if (!a.request.text.empty() && !a.json)
    std::printf("clips described by \"%s\": %d of %zu\n", a.request.text.c_str(), result.clips_searched,
                db.motion.clips.size());
  json out = {{"database", a.database}, {"sketch", a.sketch}};
  out.update(search_json(searcher, query, a.request, result, false));
  if (a.json) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  if (combined) print_combined_table(a, searcher, query, out);
  else print_pose_table(a, searcher, out);
  return 0;
}

}  // namespace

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

void add_query_command(CLI::App& app, std::vector<Command>& out) {
  auto qa = std::make_shared<QueryArgs>();
  CLI::App* query = app.add_subcommand("query", "Find the clips whose poses look like a sketch");
  query->add_option("database", qa->database, "Database file written by `index`")->required();
  query->add_option("sketch", qa->sketch, "Query JSON (strokes or joints per pose; see README)")->required();
  query->add_option("-k,--top", qa->top, "How many results")->check(CLI::Range(1, 100000))->capture_default_str();
  query->add_flag("--all-snapshots", qa->all_snapshots, "List every snapshot, not only the best one of each clip");
  query->add_flag("--json", qa->json, "Print JSON instead of a table");
  query
      ->add_option("--time-sigma", qa->request.time_sigma,
                   "Width (standard deviation, seconds) of Equation 3.5's Gaussian: how far from its desired time, "
                   "relative to the first timed key pose, a key pose may match")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  query->add_option("--text", qa->request.text,
                    "Only clips whose name or description contains every one of these words (any case), e.g. "
                    "--text kick or --text \"walk slow\"");
  add_curve_weight_flags(query, qa->request.curve_weight, qa->request.curve_window);
  add_engine_flags(query, qa->engine, true);
  out.push_back({query, [qa] { return run_query(*qa); }});
}

}  // namespace s2m::app
