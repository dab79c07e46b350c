// `query`: one sketch (one or more key poses, maybe joint curves) against a database,
// through the one search (engine/search/search.h), printed as a table or as JSON (result_json.h).

#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "app/commands.h"
#include "app/matching.h"
#include "app/result_json.h"
#include "core/database.h"
#include "core/error.h"
#include "engine/match/pose_math.h"
#include "engine/search/collection.h"
#include "engine/sketch/image_library.h"
#include "engine/sketch/query.h"

namespace s2m::app {

namespace {

using nlohmann::json;

struct QueryArgs {
  std::vector<std::string> databases;
  std::string sketch;
  std::string image, image_debug;  // --image: a drawing on paper instead of a sketch JSON
  int top = engine::SearchRequest::kDefaultTop;
  bool json = false, all_snapshots = false;
  engine::SearchRequest request;
  EngineArgs engine;
};

// The tables' heading: what was searched, by what.
std::string searched_line(const engine::Collection& c, const engine::SearchRequest& request) {
  const engine::Searcher& first = c.searcher(0);
  return std::to_string(c.snapshot_count()) + " snapshots of " + std::to_string(c.clip_count()) + " clips, " +
         first.matcher().name() + " backend, " + engine::to_string(request.cost.value_or(first.options().cost)) +
         " cost";
}

void print_pose_table(const QueryArgs& a, const engine::Collection& c, const engine::Query& query,
                      const engine::SearchResult& result) {
  for (size_t p = 0; p < result.poses.size(); ++p) {
    const engine::PoseRanking& pose = result.poses[p];
    std::printf("pose %zu of %s: %s, %.1f ms\n", p, a.sketch.c_str(), searched_line(c, a.request).c_str(),
                pose.milliseconds);
    const engine::Coverage fig = engine::coverage(query.poses[p].skeleton);
    if (fig.drawn != fig.compared) {
      std::string parts;
      for (const std::string& part : fig.parts) parts += (parts.empty() ? "" : ", ") + part;
      std::printf("  matched on %d of the figure's %d points (%s): a partial sketch fits many poses\n", fig.drawn,
                  fig.compared, parts.c_str());
    }
    // "~error": the estimated pose error in degrees, when the database has an error model.
    std::printf("  %4s  %-14s %6s %7s %6s %6s %6s %6s  %-10s %s\n", "rank", "clip", "frame", "time", "score",
                "~error", "yaw", "pitch", "swapped", "description");
    for (size_t i = 0; i < pose.hits.size(); ++i) {
      const engine::SnapshotHit& h = pose.hits[i];
      const core::Database& db = c.database(static_cast<size_t>(h.database));
      const size_t s = static_cast<size_t>(h.snapshot);
      const std::string swapped = std::string(h.labelling & 1 ? "arms " : "") + (h.labelling & 2 ? "legs" : "");
      char estimate[16] = "-";
      if (h.error_estimate_deg >= 0) std::snprintf(estimate, sizeof estimate, "%.0f deg", h.error_estimate_deg);
      std::printf("  %4zu  %-14s %6d %6.2fs %6.3f %6s %6.1f %6.1f  %-10s %s\n", i + 1,
                  c.clip_name(static_cast<size_t>(h.database), h.clip).c_str(), db.snapshots.frame[s],
                  db.snapshots.time[s], h.score, estimate, engine::yaw_degrees(h.yaw), engine::degrees(h.pitch),
                  swapped.empty() ? "-" : swapped.c_str(),
                  db.motion.clips[static_cast<size_t>(h.clip)].description.c_str());
    }
  }
}

void print_combined_table(const QueryArgs& a, const engine::Collection& c, const engine::Query& query,
                          const engine::SearchResult& result) {
  const bool any_curve = !query.curves.empty();
  std::printf("query %s: %zu key pose%s, %zu curve%s; %s", a.sketch.c_str(), query.poses.size(),
              query.poses.size() == 1 ? "" : "s", query.curves.size(), query.curves.size() == 1 ? "" : "s",
              searched_line(c, a.request).c_str());
  if (!result.curve_backend.empty()) std::printf(", curves on %s", result.curve_backend.c_str());
  std::printf(", %.1f ms\n", result.milliseconds);
  for (size_t j = 0; j < query.poses.size(); ++j) {
    if (query.poses[j].time) std::printf("  pose %zu: desired time %.2fs\n", j, *query.poses[j].time);
    else std::printf("  pose %zu: no desired time\n", j);
  }
  for (size_t k = 0; k < query.curves.size(); ++k) {
    const engine::Curve& curve = query.curves[k];
    std::printf("  curve %zu: %s of %s%s, from pose %d\n", k, engine::to_string(curve.kind),
                joint_name(curve.joint).c_str(), curve.joint_inferred ? " (the joint nearest its last point)" : "",
                curve.pose);
  }
  if (any_curve)
    std::printf("final = (1 - w) pose + w curve (Equation 3.6), w = %g; pose = Equation 3.5 (sigma %.2f s)\n\n",
                a.request.curve_weight, a.request.time_sigma);
  else
    std::printf("final = pose = Equation 3.5 (sigma %.2f s)\n\n", a.request.time_sigma);
  std::printf("  %4s  %-14s %6s %6s %6s", "rank", "clip", "final", "pose", "curve");
  for (size_t j = 0; j < query.poses.size(); ++j)
    std::printf("  %-22s", ("pose " + std::to_string(j) + " time score*G").c_str());
  for (size_t k = 0; k < query.curves.size(); ++k)
    std::printf("  %-24s", ("curve " + std::to_string(k) + " score joint span").c_str());
  std::printf("  description\n");
  for (size_t i = 0; i < result.clips.size(); ++i) {
    const engine::RankedClip& rc = result.clips[i];
    const engine::ClipMatch& m = rc.match;
    const core::Database& db = c.database(static_cast<size_t>(rc.database));
    std::printf("  %4zu  %-14s %6.3f %6.3f ", i + 1, c.clip_name(static_cast<size_t>(rc.database), m.clip).c_str(),
                m.score, m.pose_score);
    if (any_curve)
      std::printf("%6.3f", m.curve_score);
    else std::printf("%6s", "-");
    for (const engine::PoseHit& h : m.poses) {
      char cell[64];
      std::snprintf(cell, sizeof cell, "%6.2fs %5.3f*%4.2f", db.snapshots.time[static_cast<size_t>(h.snapshot)],
                    h.score, h.weight);
      std::printf("  %-22s", cell);
    }
    for (const engine::CurveHit& h : m.curves) {
      char cell[80];
      std::snprintf(cell, sizeof cell, "%5.3f %s %.2f-%.2fs", h.score, joint_name(h.joint).c_str(), h.start, h.end);
      std::printf("  %-24s", cell);
    }
    std::printf("  %s\n", db.motion.clips[static_cast<size_t>(m.clip)].description.c_str());
  }
}

// The query of `--image`: the strokes traced from the drawing (engine/sketch/image_strokes.h),
// drawn over it into --image-debug when asked, before the stroke reader can fail, so a
// user sees what was read either way.
engine::Query read_image_query(const QueryArgs& a) {
  const engine::ImageReading read = engine::image_functions().read_file(a.image, a.image_debug);
  const engine::ImageStrokes& traced = read.traced;
  const engine::Query& query = read.query;
  if (!a.json) {
    std::printf("%s: %d x %d pixels, lines %.1f pixels wide, %zu strokes:", a.image.c_str(), traced.width,
                traced.height, traced.line_width, query.poses[0].strokes.size());
    for (const engine::Stroke& s : query.poses[0].strokes)
      std::printf(" %s (%zu points)", engine::to_string(s.part), s.canvas_points.size());
    std::printf("\n");
  }
  return query;
}

int run_query(QueryArgs& a) {
  // CLI11 gives every positional to the first (a list): the sketch is the last, unless
  // the query is a drawing on paper (--image; a JSON file last is then a sketch too many).
  const auto is_json = [](const std::string& f) { return f.size() > 5 && f.compare(f.size() - 5, 5, ".json") == 0; };
  if (a.sketch.empty() && a.databases.size() >= 2 && (a.image.empty() || is_json(a.databases.back()))) {
    a.sketch = a.databases.back();
    a.databases.pop_back();
  }
  if (a.image.empty() && a.sketch.empty())
    throw core::UsageError("query",
                           "a sketch is required: SKETCH.json, or --image DRAWING for a drawing on paper (query "
                           "DB... SKETCH.json)");
  if (!a.image.empty() && !a.sketch.empty())
    throw core::UsageError("query", "give a sketch JSON or --image DRAWING, not both");
  if (!a.image_debug.empty() && a.image.empty()) throw core::UsageError("query", "--image-debug needs --image");
  if ((a.engine.ann || !a.engine.ann_index.empty()) && a.databases.size() > 1)
    throw core::UsageError("query", "--ann searches one database; give one database file");
  if (a.sketch.empty()) a.sketch = a.image;  // what the tables and JSON call the query
  const engine::Query query = a.image.empty() ? engine::read_query(a.sketch) : read_image_query(a);
  a.request.top = a.top;
  a.request.all_snapshots = a.all_snapshots;
  a.request.check(query, a.sketch);
  // Every file opened as one collection (engine/search/collection.h). A query reads the
  // snapshots; the motion sections are mapped and checked only if curves need them.
  std::vector<std::unique_ptr<core::Database>> dbs;
  std::vector<engine::Collection::Member> members;
  for (const std::string& path : a.databases) {
    dbs.push_back(std::make_unique<core::Database>(core::open_database(path, core::Sections::kSnapshots)));
    engine::SearcherOptions options = searcher_options(a.engine, a.top, dbs.back().get(), path);
    options.ann = open_ann(a.engine, path, dbs.back()->snapshots);
    members.push_back({dbs.back().get(), path, std::move(options)});
  }
  const engine::Collection collection(std::move(members), stderr_notes(a.json));
  const engine::SearchResult result = collection.search(query, a.request);
  for (const auto& db : dbs) db->check_file();
  if (!a.request.text.empty() && !a.json) {
    std::string by;
    for (const engine::TextWord& w : result.text_words)
      by += std::string(by.empty() ? "" : "; ") + std::to_string(w.described) + " described as " + w.word + ", " +
            std::to_string(w.labelled) + " labelled " + w.word;
    std::printf("clips matching \"%s\": %d of %zu (%s)\n", a.request.text.c_str(), result.clips_searched,
                collection.clip_count(), by.c_str());
  }
  if (a.json) {
    json out = {{"database", a.databases.size() == 1 ? json(a.databases[0]) : json(a.databases)}, {"sketch", a.sketch}};
    out.update(search_json(collection, query, a.request, result, false));
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  if (result.combined)
    print_combined_table(a, collection, query, result);
  else
    print_pose_table(a, collection, query, result);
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
  query
      ->add_option("database", qa->databases,
                   "Database files written by `index`: several are searched as one collection, their best results "
                   "merged (each result names its file)")
      ->required();
  query->add_option("sketch", qa->sketch,
                    "Query JSON (strokes or joints per pose; README.md gives the format), after the databases");
  query->add_option("--image", qa->image,
                    "A drawing on paper instead of the JSON: a photo or scan of a stick figure (PNG, JPEG, ...), "
                    "read into strokes whose parts are recognised from the figure (docs/drawing-on-paper.md)");
  query->add_option("--image-debug", qa->image_debug,
                    "With --image: write the strokes read (coloured by part) and the joints over the drawing to "
                    "this PNG");
  query->add_option("-k,--top", qa->top, "How many results")
      ->check(CLI::Range(1, engine::SearchRequest::kMaxTop))
      ->capture_default_str();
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
  query
      ->add_option(
          "--vary-actions", qa->request.vary_actions,
          "Places 2 to N of a one-pose query's results go, each, to the best of the first 32 clips whose action "
          "(read from its description: engine/rank/action_labels.h) none above it has, so the first results show "
          "the drawing's different actions (engine/rank/consensus.h, action variety); 0: off")
      ->check(CLI::Range(0, engine::kVaryPool))
      ->capture_default_str();
  add_curve_weight_flags(query, qa->request.curve_weight, qa->request.curve_window);
  add_engine_flags(query, qa->engine, true);
  out.push_back({query, [qa] { return run_query(*qa); }});
}

}  // namespace s2m::app
