#include "fuzz/fixtures.h"

#include <fstream>
#include <sstream>

#include "indexer/collection.h"
#include "indexer/readers.h"

namespace s2m::fuzz {

std::filesystem::path sample_dir() { return std::filesystem::path(S2M_SOURCE_DIR) / "data" / "sample"; }

std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string first_frames(std::string_view amc, int frames) {
  // Frames start at a line holding only their number (some sample files end lines with
  // CR LF); cut before frame `frames + 1`.
  const std::string stop = std::to_string(frames + 1);
  for (size_t start = 0; start < amc.size();) {
    size_t end = amc.find('\n', start);
    if (end == std::string_view::npos) end = amc.size();
    std::string_view line = amc.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line == stop) return std::string(amc.substr(0, start));
    start = end + 1;
  }
  return std::string(amc);
}

const indexer::RawSkeleton& sample_skeleton() {
  static const indexer::RawSkeleton s = indexer::read_asf(sample_dir() / "sample.asf");
  return s;
}

const indexer::RawClip& short_walk() {
  static const indexer::RawClip c = indexer::parse_amc(first_frames(read_bytes(sample_dir() / "walk.amc"), 4),
                                                       "walk.amc", sample_skeleton(), "sample.asf", 120);
  return c;
}

const core::Database& sample_database() {
  static const core::Database db = [] {
    indexer::IndexOptions options;
    std::vector<indexer::Rejected> rejected;
    const auto files = indexer::find_motion_files({sample_dir()}, options, rejected);
    return indexer::index_files(files, options, {}).database;
  }();
  return db;
}

}  // namespace s2m::fuzz
