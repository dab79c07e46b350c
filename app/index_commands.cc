// `index` and `augment`: building a database, and a synthetic scale corpus from one.

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "app/commands.h"
#include "core/database.h"
#include "engine/match/ann.h"
#include "indexer/augment.h"
#include "indexer/collection.h"
#include "indexer/name_map.h"

namespace fs = std::filesystem;

namespace s2m::app {

namespace {

// --ann and its parameters, shared by `index` and `augment`.
struct AnnArgs {
  bool build = false;
  std::string algorithm = "kdtree";
  int yaws = 8, pitches = 2;
  int trees = 4, branching = 32;
  float run_metres = 0.03f;
  int max_run = 16;
};

void add_ann_flags(CLI::App* cmd, AnnArgs& a) {
  cmd->add_flag("--ann", a.build,
                "Also build the FLANN candidate index <output>.ann (query/serve/eval --ann): descriptors of every "
                "snapshot's projection under --ann-yaws x --ann-pitches cameras");
  cmd->add_option("--ann-algorithm", a.algorithm, "kdtree (randomised kd-tree forest) or kmeans (hierarchical k-means)")
      ->check(CLI::IsMember({"kdtree", "kmeans"}))
      ->capture_default_str();
  cmd->add_option("--ann-yaws", a.yaws, "ANN cameras around the vertical axis")
      ->check(CLI::Range(1, 72))
      ->capture_default_str();
  cmd->add_option("--ann-pitches", a.pitches, "ANN camera pitches between 0 and 40 degrees")
      ->check(CLI::Range(1, 9))
      ->capture_default_str();
  cmd->add_option("--ann-run", a.run_metres,
                  "Consecutive snapshots of a clip within this many metres of the first (every joint) share one "
                  "descriptor, at most --ann-max-run of them")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--ann-max-run", a.max_run, "Longest run of snapshots sharing a descriptor (1: none share)")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  cmd->add_option("--ann-trees", a.trees, "kd-trees in the forest")->check(CLI::Range(1, 64))->capture_default_str();
  cmd->add_option("--ann-branching", a.branching, "k-means branching factor")
      ->check(CLI::Range(2, 4096))
      ->capture_default_str();
}

void write_ann(const core::Database& db, const std::string& database, const AnnArgs& a) {
  if (!a.build) return;
  engine::AnnParams p;
  p.algorithm = a.algorithm == "kmeans" ? engine::AnnAlgorithm::kKMeans : engine::AnnAlgorithm::kKdForest;
  p.yaws = a.yaws, p.pitches = a.pitches, p.trees = a.trees, p.branching = a.branching;
  p.run_metres = a.run_metres, p.max_run = a.max_run;
  const auto start = std::chrono::steady_clock::now();
  const engine::AnnIndex index = engine::AnnIndex::build(db.snapshots, p);
  const fs::path path = engine::ann_path(database);
  index.save(path);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::error_code ec;
  std::printf(
      "built the ANN index (%s, %zu runs of %zu snapshots x %d views = %zu descriptors, %.0f MB in memory) in %.2f s; "
      "wrote %s (%.1f MB)\n",
      engine::to_string(p.algorithm), index.runs(), db.snapshots.size(), p.views(),
      index.runs() * static_cast<size_t>(p.views()), index.memory_bytes() / 1e6, secs, path.c_str(),
      fs::file_size(path, ec) / 1e6);
}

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
  bool explain = false;
  AnnArgs ann;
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
  opt.explain = a.explain;
  static const std::map<std::string, indexer::BvhUnits> units = {
      {"auto", indexer::BvhUnits::kAuto},      {"m", indexer::BvhUnits::kMetres},
      {"dm", indexer::BvhUnits::kDecimetres},  {"cm", indexer::BvhUnits::kCentimetres},
      {"mm", indexer::BvhUnits::kMillimetres}, {"inch", indexer::BvhUnits::kInches},
      {"cmu", indexer::BvhUnits::kCmu}};
  opt.build.bvh_units = units.at(a.bvh_units);
  indexer::NameMap user_map;
  if (!a.map.empty()) {
    user_map = indexer::read_name_map(a.map);
    opt.build.user_map = &user_map;
  }
  std::vector<fs::path> paths(a.paths.begin(), a.paths.end());
  // Folders describe their clips themselves (indexer::DescriptionFinder); --descriptions wins.
  if (!a.descriptions.empty()) opt.descriptions = indexer::read_descriptions(a.descriptions);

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
  for (const auto& [how, n] : r.maps) std::printf("name map: %s: %d clips\n", how.c_str(), n);
  // A file's takes share their notes: each is said once.
  std::set<std::pair<std::string, std::string>> said;
  for (const auto& n : r.notes)
    if (said.insert({n.file, n.text}).second) std::fprintf(stderr, "note: %s: %s\n", n.file.c_str(), n.text.c_str());
  for (const auto& e : r.explained) {
    std::printf("clip %s (%s): %s\n", e.clip.c_str(), e.file.c_str(), e.map_how.c_str());
    for (int j = 0; j < core::kJoints; ++j)
      std::printf("  %-17s <- %s\n", core::kJointName[j].data(), e.joints[j].c_str());
  }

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
  write_ann(r.database, a.output, a.ann);
  return 0;
}

struct AugmentArgs {
  std::string input, output;
  indexer::AugmentOptions options;
  AnnArgs ann;
};

int run_augment(const AugmentArgs& a) {
  const core::Database base = core::read_database(a.input);
  const indexer::AugmentResult r = indexer::augment(base, a.options, a.input);
  std::printf("augmented %zu clips x %d: %zu clips, %lld frames, %zu snapshots in %.2f s (%.0f frames/s)\n",
              base.motion.clips.size(), a.options.factor, r.database.motion.clips.size(),
              static_cast<long long>(r.frames), r.database.snapshots.size(), r.seconds,
              r.seconds > 0 ? r.frames / r.seconds : 0.0);
  core::write_database(r.database, a.output);
  std::printf("wrote %s\n", a.output.c_str());
  write_ann(r.database, a.output, a.ann);
  return 0;
}

}  // namespace

void add_index_commands(CLI::App& app, std::vector<Command>& out) {
  auto ia_ptr = std::make_shared<IndexArgs>();
  IndexArgs& ia = *ia_ptr;
  CLI::App* index =
      app.add_subcommand("index", "Read ASF/AMC and BVH files into one database (motion sequences and snapshots)");
  index
      ->add_option("paths", ia.paths,
                   "Motion files (.amc, .bvh, .fbx, .gltf, .glb, .dae) and folders, searched recursively")
      ->required();
  index->add_option("-o,--output", ia.output, "Database file to write")->required();
  index->add_option("--resample", ia.resample, "Snapshot resampling: time (Algorithm 1) or angle (Algorithm 2)")
      ->check(CLI::IsMember({"time", "angle"}))
      ->capture_default_str();
  index
      ->add_option("--snapshot-rate", ia.snapshot_rate,
                   "Poses per second: snapshots for --resample time, candidates for angle")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  index
      ->add_option("--angle-threshold", ia.angle_threshold,
                   "Degrees any weighted bone must turn before a new pose is kept (angle)")
      ->check(CLI::Range(0.1, 180.0))
      ->capture_default_str();
  index
      ->add_option("--time-threshold", ia.time_threshold,
                   "Seconds after which a pose that moved at least a sixth of the angle threshold is kept (angle)")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  index->add_option("--fps", ia.fps, "Frame rate of AMC files, which do not state it (CMU: 120)")
      ->check(CLI::Range(1.0, 10000.0))
      ->capture_default_str();
  index->add_option("--map", ia.map,
                    "JSON name map from standard joints to your skeleton's names (default: the builtin maps "
                    "cmu-asf, cmu-bvh-cgspeed, cmu-bvh-3dsmax, mixamo, chosen by the names found)");
  index
      ->add_option("--units,--bvh-units", ia.bvh_units,
                   "Length unit of the files' numbers, whatever they state: auto (the unit an ASF, FBX or glTF "
                   "states; for BVH, CMU's unit for CMU conversions, else guessed from the figure's height; then a "
                   "figure not 1.2-2.5 m tall is rescaled to the unit that makes it closest to 1.7 m, or to 1.7 m when "
                   "none does, with a note), "
                   "m, dm, cm, mm, inch, cmu")
      ->check(CLI::IsMember({"auto", "m", "dm", "cm", "mm", "inch", "cmu"}))
      ->capture_default_str();
  index->add_option("--skeleton", ia.skeleton, "ASF skeleton for AMC files whose folder has none to pair with");
  index->add_option("--descriptions", ia.descriptions,
                    "Text file of \"<clip> <description>\" lines; it wins over the descriptions.txt or "
                    "cmu-mocap-index.txt found in a motion file's folder or any folder above it, which are read "
                    "by themselves");
  index->add_option("-j,--jobs", ia.jobs, "Worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
  index->add_flag("--strict", ia.strict, "Fail, writing nothing, when any file is rejected");
  index->add_flag("-q,--quiet", ia.quiet, "No progress bar");
  index->add_flag("--explain", ia.explain,
                  "Print, per clip, which source point became each standard joint and why (name, a shipped map, "
                  "geometry, between two points, added)");

  add_ann_flags(index, ia.ann);
  out.push_back({index, [ia_ptr] { return run_index(*ia_ptr); }});

  auto aa = std::make_shared<AugmentArgs>();
  CLI::App* augment = app.add_subcommand(
      "augment",
      "A synthetic scale corpus: every clip of DB copied --factor times (mirrored, time-warped, on other subjects' "
      "bones, with joint noise) and resampled; for measuring cost, memory and ANN recall, not accuracy");
  augment->add_option("database", aa->input, "Database file written by `index`")->required();
  augment->add_option("-o,--output", aa->output, "Database file to write")->required();
  augment->add_option("--factor", aa->options.factor, "Copies of each clip, the original included")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  augment->add_option("--noise", aa->options.noise_degrees, "Per-joint rotation noise of the copies, degrees (s.d.)")
      ->check(CLI::Range(0.0, 30.0))
      ->capture_default_str();
  augment->add_option("--seed", aa->options.seed, "Seed of the copies' choices and noise")->capture_default_str();
  augment->add_option("-j,--jobs", aa->options.jobs, "Worker threads (default: all cores)")
      ->check(CLI::NonNegativeNumber);
  add_ann_flags(augment, aa->ann);
  out.push_back({augment, [aa] { return run_augment(*aa); }});
}

}  // namespace s2m::app
