#include "engine/match/matcher.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "engine/match/pose_math.h"
#include "engine/match/scored.h"

namespace s2m::engine {

const char* to_string(Cost c) { return c == Cost::kAngle ? "angle" : "points"; }

bool parse_cost(const std::string& name, Cost& out) {
  if (name == "angle")
    out = Cost::kAngle;
  else if (name == "points")
    out = Cost::kPoints;
  else
    return false;
  return true;
}

bool parse_backend(const std::string& name, Backend& out) {
  if (name == "reference")
    out = Backend::kReference;
  else if (name == "cpu")
    out = Backend::kCpu;
  else if (name == "vulkan")
    out = Backend::kVulkan;
  else if (name == "auto")
    out = Backend::kAuto;
  else
    return false;
  return true;
}

void MatchResults::resize(size_t k) {
  snapshot.resize(k, -1);
  score.resize(k, 0.0f);
  yaw.resize(k, 0.0f);
  pitch.resize(k, 0.0f);
  labelling.resize(k, 0);
}

namespace {

// select_top_k over entries 0..count of `s` (a ScoredSnapshots, or a SparseScores with
// its list of snapshots): snapshot(i) names entry i's snapshot, in ascending order.
template <typename Scores, typename SnapshotOf, typename Skip>
MatchResults top_k_of(const Scores& s, size_t count, const SnapshotOf& snapshot, const Skip& skip,
                      const core::SnapshotDb& db, size_t clip_count, int k, bool per_clip) {
  std::vector<int32_t> candidates;  // entries
  if (per_clip) {
    std::vector<int32_t> best(clip_count, -1);
    for (size_t i = 0; i < count; ++i) {
      const size_t snap = snapshot(i);
      if (skip(snap)) continue;
      int32_t& b = best[static_cast<size_t>(db.clip[snap])];
      if (b < 0 || s.score[i] > s.score[static_cast<size_t>(b)]) b = static_cast<int32_t>(i);
    }
    for (int32_t b : best)
      if (b >= 0) candidates.push_back(b);
  } else {
    candidates.reserve(count);
    for (size_t i = 0; i < count; ++i)
      if (!skip(snapshot(i))) candidates.push_back(static_cast<int32_t>(i));
  }
  // Entries are in snapshot order, so ties still go to the lower snapshot.
  const auto better = [&](int32_t a, int32_t b) {
    if (s.score[static_cast<size_t>(a)] != s.score[static_cast<size_t>(b)])
      return s.score[static_cast<size_t>(a)] > s.score[static_cast<size_t>(b)];
    return a < b;
  };
  const size_t n = std::min<size_t>(static_cast<size_t>(std::max(k, 0)), candidates.size());
  std::partial_sort(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(n), candidates.end(), better);
  MatchResults r;
  r.resize(static_cast<size_t>(std::max(k, 0)));
  for (size_t i = 0; i < n; ++i) {
    const size_t c = static_cast<size_t>(candidates[i]);
    r.snapshot[i] = static_cast<int32_t>(snapshot(c));
    r.score[i] = s.score[c];
    r.yaw[i] = wrap_yaw(s.yaw[c]);
    r.pitch[i] = s.pitch[c];
    r.labelling[i] = s.labelling[c];
  }
  return r;
}

}  // namespace

void check_clip_mask(const std::vector<uint8_t>* excluded_clips, size_t clip_count) {
  if (excluded_clips && excluded_clips->size() != clip_count)
    throw std::invalid_argument("the mask of excluded clips has " + std::to_string(excluded_clips->size()) +
                                " entries, the database " + std::to_string(clip_count) + " clips");
}

MatchResults select_top_k(const ScoredSnapshots& s, const core::SnapshotDb& db, size_t clip_count, int k, bool per_clip,
                          const std::vector<uint8_t>* excluded_clip) {
  check_clip_mask(excluded_clip, clip_count);
  const auto excluded = [&](size_t i) {
    return excluded_clip && (*excluded_clip)[static_cast<size_t>(db.clip[i])] != 0;
  };
  return top_k_of(
      s, db.size(), [](size_t i) { return i; }, excluded, db, clip_count, k, per_clip);
}

MatchResults select_top_k(const SparseScores& s, const core::SnapshotDb& db, size_t clip_count, int k, bool per_clip) {
  return top_k_of(
      s, s.snapshot.size(), [&](size_t i) { return static_cast<size_t>(s.snapshot[i]); }, [](size_t) { return false; },
      db, clip_count, k, per_clip);
}

}  // namespace s2m::engine
