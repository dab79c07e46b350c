// sketch2mocap: the command line. Each subcommand parses its flags here and calls
// into the libraries; bad input is reported as "file:line: message" with exit code 1.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/database.h"
#include "core/error.h"
#include "engine/eval.h"
#include "engine/matcher.h"
#include "engine/query.h"
#include "indexer/collection.h"
#include "indexer/name_map.h"

namespace fs = std::filesystem;
using namespace s2m;

namespace {

// ---- index ---------------------------------------------------------------------

struct IndexArgs {
  std::vector<std::string> paths;
  std::string output;
  std::string resample = "angle";
  double snapshot_rate = 30.0;
  double angle_threshold = 30.0;
  double time_threshold = 0.5;
  double fps = 120.0;
  std::string map;
  std::string bvh_units = "auto";
  std::string skeleton;
  std::string descriptions;
  int jobs = 0;
  bool strict = false;
  bool quiet = false;
};

void print_progress(const indexer::Progress& p, std::chrono::steady_clock::time_point start) {
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const int width = 30;
  const int filled = p.files_total ? width * p.files_done / p.files_total : width;
  std::string bar(static_cast<size_t>(filled), '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "\r[%s] %d/%d files  %.0f files/s  %.0f frames/s ", bar.c_str(), p.files_done, p.files_total,
               secs > 0 ? p.files_done / secs : 0.0, secs > 0 ? p.frames_done / secs : 0.0);
  std::fflush(stderr);
}

int run_index(const IndexArgs& a) {
  indexer::IndexOptions opt;
  opt.resample.method = a.resample == "time" ? core::ResampleMethod::kTime : core::ResampleMethod::kAngle;
  opt.resample.snapshot_rate = a.snapshot_rate;
  opt.resample.angle_threshold = a.angle_threshold;
  opt.resample.time_threshold = a.time_threshold;
  opt.amc_fps = a.fps;
  opt.jobs = a.jobs;
  opt.skeleton = a.skeleton;
  static const std::map<std::string, indexer::BvhUnits> units = {
      {"auto", indexer::BvhUnits::kAuto},        {"m", indexer::BvhUnits::kMetres},
      {"cm", indexer::BvhUnits::kCentimetres},   {"mm", indexer::BvhUnits::kMillimetres},
      {"inch", indexer::BvhUnits::kInches},      {"cmu", indexer::BvhUnits::kCmu}};
  opt.build.bvh_units = units.at(a.bvh_units);
  indexer::NameMap user_map;
  if (!a.map.empty()) {
    user_map = indexer::read_name_map(a.map);
    opt.build.user_map = &user_map;
  }
  std::vector<fs::path> paths(a.paths.begin(), a.paths.end());
  if (!a.descriptions.empty()) opt.descriptions = indexer::read_descriptions(a.descriptions);
  // A collection folder may describe its clips itself.
  for (const fs::path& p : paths)
    for (const char* name : {"descriptions.txt", "cmu-mocap-index.txt"})
      if (std::error_code ec; fs::is_regular_file(p / name, ec))
        for (auto& [k, v] : indexer::read_descriptions(p / name)) opt.descriptions.emplace(k, v);

  std::vector<indexer::Rejected> rejected;
  const std::vector<indexer::MotionFile> files = indexer::find_motion_files(paths, opt, rejected);
  const bool tty = !a.quiet && ::isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();
  auto last = start - std::chrono::seconds(1);
  indexer::IndexResult r = indexer::index_files(files, opt, [&](const indexer::Progress& p) {
    const auto now = std::chrono::steady_clock::now();
    if (tty && (now - last > std::chrono::milliseconds(100) || p.files_done == p.files_total)) {
      print_progress(p, start);
      last = now;
    }
  });
  if (tty) std::fprintf(stderr, "\n");
  rejected.insert(rejected.end(), r.rejected.begin(), r.rejected.end());
  for (const indexer::Rejected& x : rejected) std::fprintf(stderr, "rejected %s\n", x.reason.c_str());

  const size_t clips = r.database.motion.clips.size();
  std::printf("indexed %zu clips, %lld frames, %zu snapshots in %.2f s (%.0f frames/s, %d jobs); rejected %zu files\n",
              clips, static_cast<long long>(r.frames_read), r.database.snapshots.size(), r.seconds,
              r.seconds > 0 ? r.frames_read / r.seconds : 0.0,
              a.jobs > 0 ? a.jobs : static_cast<int>(std::thread::hardware_concurrency()), rejected.size());
  if (clips == 0) {
    std::fprintf(stderr, "error: nothing could be indexed; no database written\n");
    return 1;
  }
  if (a.strict && !rejected.empty()) {
    std::fprintf(stderr, "error: --strict: %zu files were rejected; no database written\n", rejected.size());
    return 1;
  }
  core::write_database(r.database, a.output);
  std::printf("wrote %s\n", a.output.c_str());
  return 0;
}

// ---- info ----------------------------------------------------------------------

int run_info(const std::string& path, bool json, bool clips_table) {
  const core::Database db = core::read_database(path);
  const auto sizes = core::section_sizes(db);
  uint64_t snapshot_bytes = 0;
  for (const auto& s : sizes)
    if (s.tag == "SPOS" || s.tag == "SIDX") snapshot_bytes += s.bytes;
  std::error_code ec;
  const uint64_t file_bytes = fs::file_size(path, ec);
  double duration = 0;
  for (const core::ClipInfo& c : db.motion.clips) duration += c.frame_count / c.fps;
  const size_t n = db.snapshots.size();
  if (json) {
    nlohmann::json j;
    j["file"] = path;
    j["generator"] = db.generator;
    j["version"] = core::kDatabaseVersion;
    j["bytes"] = file_bytes;
    j["clip_count"] = db.motion.clips.size();
    j["frame_count"] = db.motion.total_frames();
    j["snapshot_count"] = n;
    j["duration_s"] = duration;
    j["snapshot_bytes"] = snapshot_bytes;
    j["bytes_per_snapshot"] = n ? static_cast<double>(snapshot_bytes) / n : 0.0;
    j["resample"] = {{"method", core::to_string(db.params.method)},
                     {"snapshot_rate", db.params.snapshot_rate},
                     {"angle_threshold", db.params.angle_threshold},
                     {"time_threshold", db.params.time_threshold}};
    for (const auto& s : sizes) j["sections"][s.tag] = s.bytes;
    j["clips"] = nlohmann::json::array();
    for (const core::ClipInfo& c : db.motion.clips)
      j["clips"].push_back({{"name", c.name},
                            {"source", c.source},
                            {"description", c.description},
                            {"fps", c.fps},
                            {"frames", c.frame_count},
                            {"duration_s", c.frame_count / c.fps},
                            {"snapshots", c.snapshot_count}});
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("%s (%s, format version %u)\n", path.c_str(), db.generator.c_str(), core::kDatabaseVersion);
  std::printf("  clips       %zu\n", db.motion.clips.size());
  std::printf("  frames      %lld\n", static_cast<long long>(db.motion.total_frames()));
  std::printf("  duration    %.1f s (%.1f min)\n", duration, duration / 60);
  std::printf("  snapshots   %zu (%.2f per second of motion)\n", n, duration > 0 ? n / duration : 0.0);
  std::printf("  resampling  %s, %g candidates/s", core::to_string(db.params.method), db.params.snapshot_rate);
  if (db.params.method == core::ResampleMethod::kAngle)
    std::printf(", angle threshold %g deg, time threshold %g s", db.params.angle_threshold, db.params.time_threshold);
  std::printf("\n  size        %.2f MB on disk; snapshots %.2f MB (%.0f bytes each)\n", file_bytes / 1e6,
              snapshot_bytes / 1e6, n ? static_cast<double>(snapshot_bytes) / n : 0.0);
  std::printf("  sections   ");
  for (const auto& s : sizes) std::printf(" %s %.2f MB", s.tag.c_str(), s.bytes / 1e6);
  std::printf("\n");
  if (clips_table) {
    std::printf("\n  %-16s %8s %6s %9s %9s  %s\n", "clip", "frames", "fps", "seconds", "snapshots", "description");
    for (const core::ClipInfo& c : db.motion.clips)
      std::printf("  %-16s %8d %6g %9.2f %9d  %s\n", c.name.c_str(), c.frame_count, c.fps, c.frame_count / c.fps,
                  c.snapshot_count, c.description.c_str());
  }
  return 0;
}

// ---- query / eval: shared engine flags ------------------------------------------------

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

std::unique_ptr<engine::Matcher> open_matcher(const core::Database& db, const EngineArgs& e, bool quiet) {
  engine::Backend backend;
  engine::parse_backend(e.backend, backend);
  std::string note;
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
  const auto matcher = open_matcher(db, a.engine, a.json);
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
  const auto matcher = open_matcher(db, a.engine, a.json);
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

int main(int argc, char** argv) {
  CLI::App app{"sketch2mocap: find motion capture by drawing a stick figure"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "sketch2mocap 0.1.0");

  IndexArgs ia;
  CLI::App* index = app.add_subcommand(
      "index", "Read ASF/AMC and BVH files into one database (motion sequences and snapshots)");
  index->add_option("paths", ia.paths, "Motion files (.amc, .bvh) and folders, searched recursively")->required();
  index->add_option("-o,--output", ia.output, "Database file to write")->required();
  index->add_option("--resample", ia.resample, "Snapshot resampling: time (Algorithm 1) or angle (Algorithm 2)")
      ->check(CLI::IsMember({"time", "angle"}))
      ->capture_default_str();
  index->add_option("--snapshot-rate", ia.snapshot_rate,
                    "Poses per second: snapshots for --resample time, candidates for angle")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  index->add_option("--angle-threshold", ia.angle_threshold,
                    "Degrees any weighted bone must turn before a new pose is kept (angle)")
      ->check(CLI::Range(0.1, 180.0))
      ->capture_default_str();
  index->add_option("--time-threshold", ia.time_threshold,
                    "Seconds after which a pose that moved at least a sixth of the angle threshold is kept (angle)")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  index->add_option("--fps", ia.fps, "Frame rate of AMC files, which do not state it (CMU: 120)")
      ->check(CLI::Range(1.0, 10000.0))
      ->capture_default_str();
  index->add_option("--map", ia.map,
                    "JSON name map from standard joints to your skeleton's names (default: the builtin maps "
                    "cmu-asf, cmu-bvh-cgspeed, cmu-bvh-3dsmax, mixamo, chosen by the names found)")
      ->check(CLI::ExistingFile);
  index->add_option("--bvh-units", ia.bvh_units,
                    "Length unit of BVH files: auto (CMU unit for CMU conversions, else guessed from the "
                    "figure's height), m, cm, mm, inch, cmu")
      ->check(CLI::IsMember({"auto", "m", "cm", "mm", "inch", "cmu"}))
      ->capture_default_str();
  index->add_option("--skeleton", ia.skeleton, "ASF skeleton for AMC files whose folder has none to pair with")
      ->check(CLI::ExistingFile);
  index->add_option("--descriptions", ia.descriptions,
                    "Text file of \"<clip> <description>\" lines (a folder's descriptions.txt or "
                    "cmu-mocap-index.txt is read by itself)")
      ->check(CLI::ExistingFile);
  index->add_option("-j,--jobs", ia.jobs, "Worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
  index->add_flag("--strict", ia.strict, "Fail, writing nothing, when any file is rejected");
  index->add_flag("-q,--quiet", ia.quiet, "No progress bar");

  std::string info_path;
  bool info_json = false, info_clips = false;
  CLI::App* info = app.add_subcommand("info", "Summarise a database: clips, frames, snapshots, sizes, parameters");
  info->add_option("database", info_path, "Database file written by `index`")->required();
  info->add_flag("--json", info_json, "Print the same as JSON, with every clip");
  info->add_flag("--clips", info_clips, "Also list every clip");

  QueryArgs qa;
  CLI::App* query = app.add_subcommand("query", "Find the clips whose poses look like a sketch");
  query->add_option("database", qa.database, "Database file written by `index`")->required()->check(CLI::ExistingFile);
  query->add_option("sketch", qa.sketch, "Query JSON (strokes or joints per pose; see README)")
      ->required()
      ->check(CLI::ExistingFile);
  query->add_option("-k,--top", qa.top, "How many results")->check(CLI::Range(1, 100000))->capture_default_str();
  query->add_flag("--all-snapshots", qa.all_snapshots, "List every snapshot, not only the best one of each clip");
  query->add_flag("--json", qa.json, "Print JSON instead of a table");
  add_engine_flags(query, qa.engine, true);

  EvalArgs ea;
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

  CLI11_PARSE(app, argc, argv);
  try {
    if (*index) return run_index(ia);
    if (*info) return run_info(info_path, info_json, info_clips);
    if (*query) return run_query(qa);
    if (*eval) return run_eval(ea);
  } catch (const core::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
