#pragma once
// The CPU backend: every core, snapshots in blocks of 16 laid out so the compiler
// vectorises across snapshots (AVX2 where the processor has it, chosen at run time).
// For the default cost the camera search needs no per-bone work: see kernel_impl.inc;
// and match() searches only the snapshots whose upper bound (kernel.h, BlockBound) can
// reach the k-th best score, returning exactly the exhaustive top k.

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "engine/match/matcher.h"

namespace s2m::engine {

// `threads` = 0 uses every core.
std::unique_ptr<Matcher> make_cpu_matcher(const core::SnapshotDb& db, size_t clip_count, int threads = 0);

// For a matcher make_cpu_matcher made: how many snapshots its last match() searched in
// full (the default cost skips those whose bound cannot reach the top k); else 0.
size_t cpu_last_searched(const Matcher& m);

}  // namespace s2m::engine
