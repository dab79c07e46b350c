#pragma once
// Per-snapshot results of a scoring pass, and the selection of the best k from them
// that the CPU backends share.

#include <cstdint>
#include <vector>

#include "core/database.h"
#include "engine/matcher.h"

namespace s2m::engine {

struct ScoredSnapshots {
  std::vector<float> score;      // [snapshot]
  std::vector<float> yaw;        // [snapshot], radians
  std::vector<float> pitch;      // [snapshot], radians
  std::vector<uint8_t> combo;    // [snapshot], left/right labelling

  void resize(size_t n) {
    score.resize(n);
    yaw.resize(n);
    pitch.resize(n);
    combo.resize(n);
  }
};

// The best k (per clip or per snapshot), best first, ties to the lower snapshot index.
MatchResults select_top_k(const ScoredSnapshots& s, const core::SnapshotDb& db, size_t clip_count, int k,
                          bool per_clip);

}  // namespace s2m::engine
