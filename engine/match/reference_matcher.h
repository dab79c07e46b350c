#pragma once
// The literal implementation of Algorithm 3: for every snapshot, for every left/right
// labelling, for every camera of the adaptive search, project the 21 joints, form the
// bone vectors and compare them with the sketch. Single-threaded and unoptimised on
// purpose: it is the definition the fast backends are tested and benchmarked against.

#include <memory>

#include "engine/match/matcher.h"

namespace s2m::engine {

std::unique_ptr<Matcher> make_reference_matcher(const core::SnapshotDb& db, size_t clip_count);

}  // namespace s2m::engine
