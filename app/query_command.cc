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
#include "app/shards.h"
#include "core/database.h"
#include "core/error.h"
#include "engine/sketch/image_library.h"
#include "engine/sketch/query.h"
#include "engine/search/search.h"

namespace s2m::app {

namespace {

using nlohmann::json;

struct QueryArgs {
  std::vector<std::string> databases;
  std::string sketch;
  std::string image, image_debug;  // --image: a drawing on paper instead of a sketch JSON
  int top = 10;
  bool json = false, all_snapshots = false;
  engine::SearchRequest request;
  EngineArgs engine;
};

// A result's clip; with several files "FILE_INDEX:CLIP" (the files numbered from 0 as
// given), since two files may hold clips of the same name.
std::string clip_label(const json& x) {
  const std::string name = x["clip"].get<std::string>();
  return x.contains("database_index") ? std::to_string(x["database_index"].get<int>()) + ":" + name : name;
}

// What was searched, for the tables' headings: all files together.
struct Searched {
  size_t snapshots = 0, clips = 0;
};

void print_pose_table(const QueryArgs& a, const engine::Searcher& s, const Searched& db, const json& out) {
  for (const json& pose : out["poses"]) {
    std::printf("pose %d of %s: %zu snapshots of %zu clips, %s backend, %s cost, %.1f ms\n", pose["pose"].get<int>(),
                a.sketch.c_str(), db.snapshots, db.clips, s.matcher().name().c_str(),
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
                  clip_label(x).c_str(), x["frame"].get<int>(), x["time"].get<double>(),
                  x["score"].get<double>(), estimate, x["yaw"].get<double>(), x["pitch"].get<double>(),
                  swapped.empty() ? "-" : swapped.c_str(), x["description"].get<std::string>().c_str());
    }
  }
}

void print_combined_table(const QueryArgs& a, const engine::Searcher& s, const Searched& db, const engine::Query& query,
                          const json& out) {
  const bool any_curve = !query.curves.empty();
  std::printf("query %s: %zu key pose%s, %zu curve%s; %zu snapshots of %zu clips, %s backend, %s cost",
              a.sketch.c_str(), query.poses.size(), query.poses.size() == 1 ? "" : "s", query.curves.size(),
              query.curves.size() == 1 ? "" : "s", db.snapshots, db.clips,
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
    std::printf("  %4d  %-14s %6.3f %6.3f ", x["rank"].get<int>(), clip_label(x).c_str(),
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
      std::printf(" %s (%zu points)", engine::to_string(s.part), s.points.size());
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
  const bool combined = query.poses.size() > 1 || !query.curves.empty();
  if (combined && a.all_snapshots)
    throw std::invalid_argument("--all-snapshots lists one key pose's snapshots; this query has " +
                                std::to_string(query.poses.size()) + " key poses and " +
                                std::to_string(query.curves.size()) + " curves");
  // Each file on its own, one after the other: only one is searched (its matcher's
  // copy of the snapshots held) at a time. A query reads the snapshots; the motion
  // sections are mapped and checked only if curves need them.
  std::vector<json> answers;
  std::vector<FileRerank> rerank;  // several files, one pose: re-ranked after the merge (app/shards.h)
  engine::SearchRequest request = a.request;
  const bool merged_rerank = a.databases.size() > 1 && !combined && !a.all_snapshots;
  if (merged_rerank) request.rerank = false;
  engine::ConsensusOptions consensus;
  Searched searched;
  std::string backend;
  std::unique_ptr<core::Database> last_db;
  std::unique_ptr<engine::Searcher> last;
  for (const std::string& path : a.databases) {
    last.reset();
    last_db = std::make_unique<core::Database>(core::open_database(path, core::Sections::kSnapshots));
    engine::SearcherOptions options = searcher_options(a.engine, a.top, last_db.get(), path);
    options.ann = open_ann(a.engine, path, last_db->snapshots);
    last = std::make_unique<engine::Searcher>(*last_db, options, stderr_notes(a.json));
    const engine::SearchResult result = last->search(query, request);
    last_db->check_file();
    searched.snapshots += last_db->snapshots.size();
    searched.clips += last_db->motion.clips.size();
    answers.push_back(search_json(*last, query, request, result, false));
    consensus = options.consensus;
    if (merged_rerank) rerank.push_back(file_rerank(result, options));
  }
  json merged = merge_search_json(answers, a.databases, a.top, merged_rerank ? &rerank : nullptr, consensus,
                                  a.request.vary_actions);
  if (!a.request.text.empty() && !a.json) {
    std::string by;
    for (const json& w : merged.value("text_words", json::array()))
      by += std::string(by.empty() ? "" : "; ") + std::to_string(w.at("described").get<int>()) + " described as " +
            w.at("word").get<std::string>() + ", " + std::to_string(w.at("labelled").get<int>()) + " labelled " +
            w.at("word").get<std::string>();
    std::printf("clips matching \"%s\": %d of %zu (%s)\n", a.request.text.c_str(), merged["clips_searched"].get<int>(),
                searched.clips, by.c_str());
  }
  json out = {{"database", a.databases.size() == 1 ? json(a.databases[0]) : json(a.databases)}, {"sketch", a.sketch}};
  out.update(merged);
  if (a.json) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  if (combined) print_combined_table(a, *last, searched, query, out);
  else print_pose_table(a, *last, searched, out);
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
  query->add_option("sketch", qa->sketch, "Query JSON (strokes or joints per pose; see README), after the databases");
  query->add_option("--image", qa->image,
                    "A drawing on paper instead of the JSON: a photo or scan of a stick figure (PNG, JPEG, ...), "
                    "read into strokes whose parts are recognised from the figure (README: Drawing on paper)");
  query->add_option("--image-debug", qa->image_debug,
                    "With --image: write the strokes read (coloured by part) and the joints over the drawing to "
                    "this PNG");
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
