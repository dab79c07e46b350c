#pragma once
// The candidate stage for large databases (FLANN). Consecutive snapshots of a clip that
// stay within `run_metres` of the first (every joint, pelvis-relative) form a run of at
// most `max_run`: densely sampled clips (every frame at 120 fps) repeat a pose many
// times, and indexing each copy would fill the nearest neighbours with one clip. The
// middle snapshot of each run is projected under a few sampled cameras and each projection described as the default
// cost sees it (the pelvis and the 18 joints ending a compared bone, centred and scaled to unit size), so that the
// squared distance between a drawn figure's descriptor and a projection's is 2 - 2 x their points-cost cosine. A query
// fetches the nearest descriptors for each of its four left/right labellings; every snapshot of their runs is rescored
// by the exact adaptive camera search of the CPU backend (make_ann_matcher), so every score returned is the exhaustive
// search's own score of that snapshot and only what is missed differs.
//
// File "<database>.ann" beside the database (little endian):
//   "S2MANN\0\0"  8-byte tag, u32 kAnnVersion,
//   u64 snapshots, u32 crc32 of the snapshot positions (the database it belongs to),
//   u32 algorithm, u32 yaws, u32 pitches, f32 pitch_min, f32 pitch_max (radians),
//   u32 trees, u32 branching, u32 k-means iterations, f32 run_metres, u32 max_run,
//   u64 payload bytes, u32 payload crc32, payload: the FLANN
//   index as FLANN serialises it (without the descriptors, recomputed on load).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/database.h"
#include "engine/match/matcher.h"

namespace s2m::engine {

inline constexpr uint32_t kAnnVersion = 1;
inline constexpr int kAnnPoints = 19;  // pelvis + kBones joints
inline constexpr int kAnnDims = kAnnPoints * 2;

enum class AnnAlgorithm : uint32_t { kKdForest = 1, kKMeans = 2 };
const char* to_string(AnnAlgorithm a);

struct AnnParams {
  AnnAlgorithm algorithm = AnnAlgorithm::kKdForest;
  int yaws = 8;            // cameras around the vertical axis, 360 / yaws apart, from 0
  int pitches = 2;         // pitches evenly over [pitch_min, pitch_max], ends included (one: the middle)
  float pitch_min = 0.0f;  // radians above the horizon
  float pitch_max = 40.0f * static_cast<float>(M_PI / 180.0);
  int trees = 4;       // kd-tree forest
  int branching = 32;  // hierarchical k-means
  int kmeans_iterations = 7;
  float run_metres = 0.03f;  // a run's snapshots stay this close to its first (every joint)
  int max_run = 16;          // 1: every snapshot its own run
  int views() const { return yaws * pitches; }
};

// How much a query asks of the index.
struct AnnSearch {
  int neighbours = 1000;  // nearest descriptors per labelling
  int checks = 4000;      // leaves FLANN visits per labelling (its precision knob)
};

class AnnIndex {
 public:
  ~AnnIndex();
  AnnIndex(AnnIndex&&) noexcept;
  AnnIndex& operator=(AnnIndex&&) noexcept;

  // Descriptors of every snapshot of `db` and the FLANN index over them.
  static AnnIndex build(const core::SnapshotDb& db, const AnnParams& params);
  // Writes to a temporary name and renames it into place; InputError when it cannot.
  void save(const std::filesystem::path& path) const;
  // Reads the index built for `db`. InputError naming `path` for a missing, truncated
  // or corrupted file, another version, or an index of another database (a stale one:
  // the snapshots changed since, or a foreign one).
  static AnnIndex load(const std::filesystem::path& path, const core::SnapshotDb& db);

  // The snapshots whose descriptors are nearest the sketch's under any labelling,
  // ascending and unique. Empty, with `why` set, when the sketch lacks a compared point
  // (the descriptor needs all 19); the caller then searches exhaustively.
  std::vector<int32_t> candidates(const Sketch2D& sketch, const AnnSearch& search, std::string* why = nullptr) const;

  const AnnParams& params() const;
  size_t snapshots() const;
  size_t memory_bytes() const;  // descriptors and FLANN's structures (FLANN counts its own in an int: wrong past 2 GB)
  size_t runs() const;          // indexed runs (each views() descriptors)

 private:
  struct Impl;
  explicit AnnIndex(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Where the ANN index of a database lives: "<database>.ann".
std::filesystem::path ann_path(const std::filesystem::path& database);

// A matcher that scores only the ANN candidates, with the exact camera search of the
// CPU backend, and falls back to `exhaustive` for sketches the index cannot describe.
// score_all() (several key poses, text filters) gives every non-candidate score 0.
// `db` and the fallback's database must outlive it.
std::unique_ptr<Matcher> make_ann_matcher(const core::SnapshotDb& db, size_t clip_count,
                                          std::shared_ptr<const AnnIndex> index, const AnnSearch& search,
                                          std::unique_ptr<Matcher> exhaustive);

}  // namespace s2m::engine
