#pragma once
// The selection of the best k from a scoring pass's per-snapshot results
// (ScoredSnapshots, engine/match/matcher.h) that the CPU backends share.

#include <cstdint>
#include <vector>

#include "core/database.h"
#include "engine/match/matcher.h"

namespace s2m::engine {

// Throws std::invalid_argument unless the mask is null or has one entry per clip.
void check_clip_mask(const std::vector<uint8_t>* excluded_clips, size_t clip_count);

// The best k (per clip or per snapshot), best first, ties to the lower snapshot index,
// among the snapshots whose clip is not excluded (excluded_clip[clip] != 0; null: none is).
MatchResults select_top_k(const ScoredSnapshots& s, const core::SnapshotDb& db, size_t clip_count, int k, bool per_clip,
                          const std::vector<uint8_t>* excluded_clip = nullptr);

// The results of some snapshots only, in ascending snapshot order.
struct SparseScores {
  std::vector<int32_t> snapshot;
  std::vector<float> score, yaw, pitch;
  std::vector<uint8_t> labelling;
};

// The same selection among the listed snapshots; the others are never chosen.
MatchResults select_top_k(const SparseScores& s, const core::SnapshotDb& db, size_t clip_count, int k, bool per_clip);

}  // namespace s2m::engine
