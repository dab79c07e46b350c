#pragma once
// Seeded synthetic databases for backend tests: a human-proportioned standard skeleton
// in random but plausible poses (every joint turned by up to a limit), smooth within
// a clip so neighbouring snapshots look alike, as in real data.

#include <cstdint>

#include "core/database.h"

namespace s2m::testing {

core::Database make_synthetic_database(uint32_t seed, int clips, int snapshots_per_clip);

}  // namespace s2m::testing
