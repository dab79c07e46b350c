#pragma once
// The database the indexer writes and everything else reads: one file holding the
// motion sequence database (clips ready to replay and blend) and the snapshot
// database (resampled key poses as flat arrays, ready to upload to a GPU).
//
// File layout (little endian):
//   "S2MOCAP\0"            8-byte magic tag
//   u32 version            kDatabaseVersion; any other number is rejected
//   u32 section_count
//   section table          section_count x { char tag[4]; u32 crc32; u64 offset; u64 size }
//   section payloads
// Sections: META (JSON: parameters, clip table), REST, ROTS, ROOT, MEAN (motion
// database), SPOS, SIDX (snapshot database), each a flat array of float32 or int32
// as described at the fields below (vec3 as x, y, z; quaternions as x, y, z, w).
// Every payload carries a CRC-32 (zlib's).

#include <cstdint>
#include <filesystem>
#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <span>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/skeleton.h"

namespace s2m::core {

inline constexpr uint32_t kDatabaseVersion = 1;

enum class ResampleMethod { kTime, kAngle };

// How the snapshot database was resampled from the clips.
struct ResampleParams {
  ResampleMethod method = ResampleMethod::kAngle;
  double snapshot_rate = 30.0;     // candidate poses per second (Algorithm 1's rate; Algorithm 2's unit time)
  double angle_threshold = 30.0;   // degrees, Algorithm 2
  double time_threshold = 0.5;     // seconds, Algorithm 2: longest gap between two kept poses
};

struct ClipInfo {
  std::string name;         // e.g. "131_01"
  std::string source;       // file the clip was read from, as given to the indexer
  std::string description;  // free text, may be empty
  double fps = 120.0;       // frames per second of the stored frames
  int32_t frame_count = 0;
  int64_t first_frame = 0;     // index of frame 0 in MotionDb::rotations / root_positions
  int32_t first_snapshot = 0;  // snapshots of a clip are contiguous in SnapshotDb
  int32_t snapshot_count = 0;

  // Seconds from the first frame to the last: the time of the last frame.
  double duration() const { return frame_count > 1 ? (frame_count - 1) / fps : 0.0; }
  // Seconds the frames cover, each held 1 / fps: a 360-frame clip at 120 fps spans 3 s.
  double span() const { return frame_count / fps; }
};

struct MotionDb {
  std::vector<ClipInfo> clips;
  // [clip * kJoints + joint], metres, y up: bone vector from the parent joint in the
  // clip's rest pose. The pelvis entry is zero.
  std::vector<glm::vec3> rest_offsets;
  // [(clip.first_frame + frame) * kJoints + joint]: rotation of the joint's bone relative
  // to its parent's bone; for the pelvis, its world rotation. Unit quaternions.
  std::vector<glm::quat> rotations;
  // [clip.first_frame + frame], metres, world, y up: position of the pelvis.
  std::vector<glm::vec3> root_positions;
  // [clip * kJoints + joint]: per-joint quaternion average of `rotations` over the clip,
  // offered as a performance-guided bind pose (Pena 2011).
  std::vector<glm::quat> mean_pose;

  int64_t total_frames() const { return static_cast<int64_t>(root_positions.size()); }
};

struct SnapshotDb {
  // [(snapshot * kJoints + joint) * 3 + axis], metres, y up, pelvis at the origin,
  // the clip's world heading kept (cameras are searched around the vertical axis).
  std::vector<float> positions;
  std::vector<int32_t> clip;   // [snapshot]: index into MotionDb::clips
  std::vector<int32_t> frame;  // [snapshot]: frame of the clip
  std::vector<float> time;     // [snapshot]: seconds from the clip's start

  size_t size() const { return clip.size(); }
  // The kJoints * 3 floats of snapshot `s`, and one joint of it.
  const float* pose(size_t s) const { return positions.data() + s * kJoints * 3; }
  glm::vec3 joint(size_t s, int j) const {
    const float* p = pose(s) + j * 3;
    return glm::vec3(p[0], p[1], p[2]);
  }
};

// A clip name that is not in the database: an InputError the server answers with 404.
class UnknownClipError : public InputError {
 public:
  using InputError::InputError;
};

// Index of the clip named `name`, or throws UnknownClipError naming `origin` ("--clip
// walk_9:0-1", "timeline.json: ranges[2]") and listing the database's first clips.
int find_clip(const MotionDb& db, const std::string& name, const std::string& origin);

struct Database {
  ResampleParams params;
  std::string generator;  // program and version that wrote the file
  MotionDb motion;
  SnapshotDb snapshots;
};

// Checks the invariants a reader relies on (array sizes, clip ranges, finite values).
// Throws InputError naming `file` and the field at fault.
void validate(const Database& db, const std::string& file);

// Writes to "<path>.tmp-<pid>", flushes it to the disk and renames it into place, so an
// interrupted write (the program killed, the machine down) never leaves a half file at
// `path`; then removes the temporaries of earlier writes whose process is gone. Throws
// InputError when the file cannot be written.
void write_database(const Database& db, const std::filesystem::path& path);

// Reads and validates a database. Throws InputError for a missing file, a wrong magic
// tag, an unknown version (naming the number found), a truncated file or a section
// whose checksum does not match.
Database read_database(const std::filesystem::path& path);
// The same from the file's bytes in memory; `file` names it in messages.
Database parse_database(std::span<const char> bytes, const std::string& file);

// Size in bytes of each section as it would be written, for `info`.
struct SectionSize {
  std::string tag;
  uint64_t bytes;
};
std::vector<SectionSize> section_sizes(const Database& db);

const char* to_string(ResampleMethod m);

}  // namespace s2m::core
