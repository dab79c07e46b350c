// `info`: a database summarised (clips, frames, snapshots, sizes, parameters), and with
// --check every section's hash and value.

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "core/database.h"

namespace fs = std::filesystem;

namespace s2m::app {

namespace {

int run_info(const std::string& path, bool json, bool clips_table, bool check) {
  // The clip table and the snapshot index only: info reads no pose (the other sections
  // are mapped, not read, and not checked), unless --check asks for every section's hash
  // and every value (core::validate).
  const core::Database db = core::open_database(path, check ? core::Sections::kAll : core::Sections::kIndex);
  if (check) core::validate(db, path);
  const auto sizes = core::section_sizes(db);
  uint64_t snapshot_bytes = 0;
  for (const auto& s : sizes)
    if (s.tag == "SPOS" || s.tag == "SIDX") snapshot_bytes += s.bytes;
  std::error_code ec;
  const uint64_t file_bytes = fs::file_size(path, ec);
  double duration = 0;
  for (const core::ClipInfo& c : db.motion.clips) duration += c.span();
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
    j["checked"] = check ? "every section's hash and values" : "the clip table and snapshot index";
    j["clips"] = nlohmann::json::array();
    for (const core::ClipInfo& c : db.motion.clips)
      j["clips"].push_back({{"name", c.name},
                            {"source", c.source},
                            {"description", c.description},
                            {"fps", c.fps},
                            {"frames", c.frame_count},
                            {"duration_s", c.span()},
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
  std::printf("\n  checked     %s\n", check ? "every section's hash and every value (--check)"
                                            : "the clip table and snapshot index (--check: every section)");
  if (clips_table) {
    std::printf("\n  %-16s %8s %6s %9s %9s  %s\n", "clip", "frames", "fps", "seconds", "snapshots", "description");
    for (const core::ClipInfo& c : db.motion.clips)
      std::printf("  %-16s %8d %6g %9.2f %9d  %s\n", c.name.c_str(), c.frame_count, c.fps, c.span(), c.snapshot_count,
                  c.description.c_str());
  }
  return 0;
}

}  // namespace

void add_info_command(CLI::App& app, std::vector<Command>& out) {
  struct InfoArgs {
    std::string path;
    bool json = false, clips = false, check = false;
  };
  auto info_args = std::make_shared<InfoArgs>();
  std::string& info_path = info_args->path;
  bool& info_json = info_args->json;
  bool& info_clips = info_args->clips;
  CLI::App* info = app.add_subcommand("info", "Summarise a database: clips, frames, snapshots, sizes, parameters");
  info->add_option("database", info_path, "Database file written by `index`")->required();
  info->add_flag("--json", info_json, "Print the same as JSON, with every clip");
  info->add_flag("--clips", info_clips, "Also list every clip");
  info->add_flag("--check", info_args->check,
                 "Check every section's hash and every value, not only the clip table and snapshot index "
                 "(reads the whole file)");

  out.push_back(
      {info, [info_args] { return run_info(info_args->path, info_args->json, info_args->clips, info_args->check); }});
}

}  // namespace s2m::app
