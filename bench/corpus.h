#pragma once
// What the benchmarks run on: ../shared/mocap when it is there, else data/sample (said
// on stderr), and a database indexed from it.

#include <cstdio>
#include <filesystem>

#include "indexer/collection.h"

namespace s2m::bench {

inline std::filesystem::path corpus() {
  const std::filesystem::path shared = std::filesystem::path(S2M_SHARED_MOCAP);
  std::error_code ec;
  if (std::filesystem::is_directory(shared / "cmu", ec)) return shared;
  std::fprintf(stderr, "note: %s is absent; benchmarking data/sample instead\n", shared.c_str());
  return std::filesystem::path(S2M_SOURCE_DIR) / "data" / "sample";
}

// Whether corpus() is ../shared/mocap (not the data/sample fallback).
inline bool corpus_is_shared() {
  std::error_code ec;
  return std::filesystem::is_directory(std::filesystem::path(S2M_SHARED_MOCAP) / "cmu", ec);
}

// `dir` indexed with `options` (files that fail are left out, as `index` does).
inline core::Database index_folder(const std::filesystem::path& dir, const indexer::IndexOptions& options) {
  std::vector<indexer::Rejected> rejected;
  const auto files = indexer::find_motion_files({dir}, options, rejected);
  indexer::IndexResult r = indexer::index_files(files, options, {});
  std::fprintf(stderr, "database: %zu snapshots of %zu clips, %lld frames of %s\n", r.database.snapshots.size(),
               r.database.motion.clips.size(), static_cast<long long>(r.database.motion.total_frames()), dir.c_str());
  return std::move(r.database);
}

inline core::Database index_corpus(const indexer::IndexOptions& options) { return index_folder(corpus(), options); }

}  // namespace s2m::bench
