#pragma once
// A synthetic scale corpus: every clip of a database copied `factor` times, each copy
// but the first changed the way a larger real collection differs from ours (mirrored,
// played faster or slower, on another subject's bones, with small joint noise), and
// resampled into snapshots with the database's own parameters. It measures cost,
// memory and candidate recall at sizes we have no real data for; it says nothing about
// retrieval accuracy (the copies are our own clips again).

#include <cstdint>
#include <string>

#include "core/database.h"

namespace s2m::indexer {

struct AugmentOptions {
  int factor = 2;              // copies of each clip, the unchanged original included
  double noise_degrees = 1.0;  // standard deviation of the per-joint, per-frame rotation noise
  uint64_t seed = 1;
  int jobs = 0;  // worker threads; 0 = all cores
};

// What copy `copy` (>= 1) of a clip becomes; copy 0 is the clip unchanged.
struct Variant {
  bool mirrored = false;  // left and right exchanged (x -> -x)
  double speed = 1.0;     // played this many times faster (frames resampled, fps kept)
  int bones_of = -1;      // clip whose rest offsets (another subject's bone lengths) it takes; -1: its own
  double noise_degrees = 0;
};
// The variant of copy `copy` of clip `clip`: mirrored on odd copies, speeds cycling
// through 1, 0.8, 1.25, 0.9, 1.12, bones of a clip of another subject (the name's part
// before '_' differs; none when every clip is one subject's) from the second copy on,
// noise on every copy. Deterministic in (seed, clip, copy).
Variant augment_variant(const core::MotionDb& motion, int clip, int copy, const AugmentOptions& options);

struct AugmentResult {
  core::Database database;
  int64_t frames = 0;  // frames written
  double seconds = 0;  // wall time of transforming and resampling
};

// Throws InputError naming `file` when the options are out of range (factor < 1,
// negative noise) or the database has no clips.
AugmentResult augment(const core::Database& base, const AugmentOptions& options, const std::string& file);

}  // namespace s2m::indexer
