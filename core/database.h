#pragma once
// The database the indexer writes and everything else reads: one file holding the
// motion sequence database (clips ready to replay and blend) and the snapshot
// database (resampled key poses as flat arrays, ready to upload to a GPU).
//
// File layout (little endian), version 3:
//   "S2MOCAP\0"            8-byte magic tag
//   u32 version            kDatabaseVersion; any other number is rejected
//   u32 section_count
//   section table          section_count x { char tag[4]; u32 zero; u64 offset; u64 size; u64 xxh3 }
//   u64 table hash         XXH3-64 of every byte before it
//   zero bytes             up to the first section
//   section payloads       each at an offset that is a multiple of 4096, zero bytes between
// Sections: META (JSON: parameters, clip table), REST, ROTS, ROOT, MEAN (motion
// database), each a flat array of float32 as described at the fields below (vec3 as
// x, y, z; quaternions as x, y, z, w); SPOS, the snapshots' joint positions as int16
// steps of kPositionStep metres without the pelvis (120 bytes a snapshot), and SIDX,
// each snapshot's frame (int32). A snapshot's clip follows from the clips' snapshot
// ranges and its time from the frame and the clip's rate, so neither is stored.
// Every payload carries its XXH3-64 hash (xxHash; version 1 had zlib's CRC-32, which
// took 3.5 times as long to check: docs/speed-and-scale.md). Version 2
// stored float32 positions of all 21 joints and the clip, frame and time of every
// snapshot: 264 bytes a snapshot, against 124 now (docs/speed-and-scale.md).
//
// Reading maps the file (core/mapped_file.h): the float arrays are views of the mapping,
// not copies, each checked (hash, then finite values and unit quaternions) when it is
// first used, or at once for the sections a command asks for. META and SIDX are small
// and are always checked and copied when the file is opened.

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/skeleton.h"

namespace s2m::core {

inline constexpr uint32_t kDatabaseVersion = 3;

// Snapshot positions are stored as signed 16-bit steps of kPositionStep metres from the
// pelvis, which is left out (it is the origin): 60 values, 120 bytes a snapshot. A
// coordinate is off by at most half a step, 0.06 mm, and a joint may lie at most
// kPositionReach (4 m) from the pelvis on each axis; the indexer refuses a clip that
// goes farther (no human does; a rig in the wrong unit does).
inline constexpr float kPositionStep = 1.0f / 8192.0f;
inline constexpr float kPositionReach = 32767 * kPositionStep;
inline constexpr int kStoredPerSnapshot = (kJoints - 1) * 3;
static_assert(kPelvis == 0, "the stored positions leave out joint 0, the pelvis");

// A snapshot's time in seconds from its clip's start, as every writer computes it and
// the reader derives it (version 3 does not store it).
inline float snapshot_time(int32_t frame, double fps) { return static_cast<float>(frame / fps); }

// A snapshot's pose decoded: [joint * 3 + axis], metres, the pelvis at the origin.
using SnapshotPose = std::array<float, kJoints * 3>;

class MappedFile;

// Runs a check once, the first time `ensure` is called; until it has passed, every
// call runs it again (and throws what it throws).
class LazyCheck {
 public:
  explicit LazyCheck(std::function<void()> check) : check_(std::move(check)) {}
  void ensure() {
    if (done_.load(std::memory_order_acquire)) return;
    std::lock_guard<std::mutex> lock(mutex_);
    if (done_.load(std::memory_order_relaxed)) return;
    check_();
    done_.store(true, std::memory_order_release);
  }
  bool done() const { return done_.load(std::memory_order_acquire); }

 private:
  std::function<void()> check_;
  std::mutex mutex_;
  std::atomic<bool> done_{false};
};

// An array that either owns its elements (as a std::vector, when built by the indexer
// or a test) or is a read-only view of a section of a mapped database file, checked on
// first access to its elements (size() does not count). Any non-const access to a view
// first copies it into owned memory, so views are never written.
template <typename T>
class Column {
 public:
  using value_type = T;
  using const_iterator = const T*;
  using iterator = T*;
  using size_type = size_t;

  Column() = default;
  Column(std::initializer_list<T> v) : own_(v) {}
  Column(std::vector<T> v) : own_(std::move(v)) {}  // NOLINT: implicit, as a vector
  static Column view(const T* data, size_t n, std::shared_ptr<LazyCheck> check) {
    Column c;
    c.view_ = data;
    c.n_ = n;
    c.check_ = std::move(check);
    return c;
  }

  bool is_view() const { return check_ != nullptr; }
  size_t size() const { return check_ ? n_ : own_.size(); }
  bool empty() const { return size() == 0; }
  const T* data() const {
    if (!check_) return own_.data();
    check_->ensure();
    return view_;
  }
  const T& operator[](size_t i) const { return data()[i]; }
  const T* begin() const { return data(); }
  const T* end() const { return data() + size(); }
  const T& front() const { return data()[0]; }
  const T& back() const { return data()[size() - 1]; }
  operator std::span<const T>() const { return {data(), size()}; }  // NOLINT: implicit, as a vector
  std::span<const T> span() const { return {data(), size()}; }
  std::vector<T> to_vector() const { return std::vector<T>(begin(), end()); }

  // Owned access; a view is copied first.
  T* data() { return detach().data(); }
  T& operator[](size_t i) { return detach()[i]; }
  T* begin() { return detach().data(); }
  T* end() { return detach().data() + own_.size(); }
  T& back() { return detach().back(); }
  void pop_back() { detach().pop_back(); }
  void push_back(const T& v) { detach().push_back(v); }
  template <typename... A>
  T& emplace_back(A&&... a) {
    return detach().emplace_back(std::forward<A>(a)...);
  }
  void reserve(size_t n) { detach().reserve(n); }
  void resize(size_t n) { detach().resize(n); }
  void resize(size_t n, const T& v) { detach().resize(n, v); }
  void assign(size_t n, const T& v) { detach().assign(n, v); }
  void clear() { *this = Column(); }
  template <typename It>
  void insert(const T* pos, It first, It last) {
    const size_t at = static_cast<size_t>(pos - std::as_const(*this).data());  // before a view is copied
    detach().insert(own_.begin() + static_cast<std::ptrdiff_t>(at), first, last);
  }
  void insert(const T* pos, std::initializer_list<T> v) { insert(pos, v.begin(), v.end()); }

  friend bool operator==(const Column& a, const Column& b) { return std::equal(a.begin(), a.end(), b.begin(), b.end()); }
  friend bool operator==(const Column& a, const std::vector<T>& b) { return std::equal(a.begin(), a.end(), b.begin(), b.end()); }

 private:
  std::vector<T>& detach() {
    if (check_) {
      check_->ensure();
      own_.assign(view_, view_ + n_);
      check_.reset();
      view_ = nullptr;
      n_ = 0;
    }
    return own_;
  }
  std::vector<T> own_;
  const T* view_ = nullptr;
  size_t n_ = 0;
  std::shared_ptr<LazyCheck> check_;  // non-null for a view; keeps the mapping alive
};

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
  Column<glm::vec3> rest_offsets;
  // [(clip.first_frame + frame) * kJoints + joint]: rotation of the joint's bone relative
  // to its parent's bone; for the pelvis, its world rotation. Unit quaternions.
  Column<glm::quat> rotations;
  // [clip.first_frame + frame], metres, world, y up: position of the pelvis.
  Column<glm::vec3> root_positions;
  // [clip * kJoints + joint]: per-joint quaternion average of `rotations` over the clip,
  // offered as a performance-guided bind pose (Pena 2011).
  Column<glm::quat> mean_pose;

  int64_t total_frames() const { return static_cast<int64_t>(root_positions.size()); }
  // The world joints of frame `frame` of clip `clip`, by forward kinematics.
  JointPositions frame_joints(int32_t clip, int32_t frame) const;
};

struct SnapshotDb {
  // [(snapshot * (kJoints - 1) + joint - 1) * 3 + axis]: steps of kPositionStep metres,
  // y up, from the pelvis (which is left out), the clip's world heading kept (cameras
  // are searched around the vertical axis). Read them through pose() and joint().
  Column<int16_t> positions;
  std::vector<int32_t> clip;   // [snapshot]: index into MotionDb::clips
  std::vector<int32_t> frame;  // [snapshot]: frame of the clip
  std::vector<float> time;     // [snapshot]: seconds from the clip's start, frame / fps

  size_t size() const { return clip.size(); }
  // The kJoints * 3 coordinates of snapshot `s` in metres, and one joint of it.
  SnapshotPose pose(size_t s) const {
    SnapshotPose p;
    const int16_t* q = positions.data() + s * kStoredPerSnapshot;
    p[0] = p[1] = p[2] = 0.0f;
    for (int i = 0; i < kStoredPerSnapshot; ++i) p[3 + i] = q[i] * kPositionStep;
    return p;
  }
  // Every joint of snapshot `s`, pelvis at the origin.
  JointPositions joints(size_t s) const {
    JointPositions p;
    for (int j = 0; j < kJoints; ++j) p[static_cast<size_t>(j)] = joint(s, j);
    return p;
  }
  glm::vec3 joint(size_t s, int j) const {
    const int16_t* q = positions.data();
    return glm::vec3(step(q, s, j, 0), step(q, s, j, 1), step(q, s, j, 2)) * kPositionStep;
  }
  // One stored coordinate of joint `j` of snapshot `s` in steps (0 for the pelvis), from
  // `stored` = positions.data() (fetched once by a caller reading many).
  static int step(const int16_t* stored, size_t s, int j, int axis) {
    return j == kPelvis ? 0 : stored[s * kStoredPerSnapshot + static_cast<size_t>((j - 1) * 3 + axis)];
  }
  // Appends a snapshot given as world positions of its joints (stored less the pelvis).
  // Returns false, appending nothing, when a joint lies farther than kPositionReach from
  // the pelvis on some axis; `far_joint` then names it.
  bool add(int32_t clip_index, int32_t frame_index, float seconds, const JointPositions& world,
           int* far_joint = nullptr);
};

// The stored steps of one pose given as world positions (kStoredPerSnapshot values).
// Returns -1, or the first joint that lies farther than kPositionReach from the pelvis
// (then `out` is incomplete).
int quantise_pose(const JointPositions& world, int16_t* out);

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
  // The mapped file the views point into (held by the views too); null when the
  // database was built in memory.
  std::shared_ptr<const MappedFile> file;

  // Throws InputError when the mapped file was truncated or damaged while in use, so a
  // long-running command can say so instead of answering from zeros. Does nothing for
  // a database built in memory.
  void check_file() const;
};

// Which sections `open_database` checks when it opens the file; the others are checked
// when first used (META and SIDX always at once).
enum class Sections : unsigned {
  kIndex = 0,      // META, SIDX: clips, parameters, which clip and frame each snapshot is
  kSnapshots = 1,  // + SPOS: what a query searches
  kAll = 3,        // + REST, ROTS, ROOT, MEAN: the motion database (blend, render, curves)
};

// Checks the invariants a reader relies on (array sizes, clip ranges, finite values).
// Reads every element (of a view too).
// Throws InputError naming `file` and the field at fault.
void validate(const Database& db, const std::string& file);

// Writes to "<path>.tmp-<pid>", flushes it to the disk and renames it into place, so an
// interrupted write (the program killed, the machine down) never leaves a half file at
// `path`; then removes the temporaries of earlier writes whose process is gone. Throws
// InputError when the file cannot be written.
void write_database(const Database& db, const std::filesystem::path& path);

// Maps and validates a database, checking the sections `check_now` names at once and
// the others on first use. Throws InputError for a missing file, a wrong magic tag, an
// unknown version (naming the number found), a truncated file, a section whose hash
// does not match or whose values are not valid (a checked-late section throws the same
// from the first access to its elements).
Database open_database(const std::filesystem::path& path, Sections check_now = Sections::kAll);
// open_database(path, Sections::kAll).
Database read_database(const std::filesystem::path& path);
// The same from the file's bytes in memory (copied first); `file` names it in messages.
Database parse_database(std::span<const char> bytes, const std::string& file);

// Size in bytes of each section's payload as it would be written, for `info` (reads
// no array element).
struct SectionSize {
  std::string tag;
  uint64_t bytes;
};
std::vector<SectionSize> section_sizes(const Database& db);

const char* to_string(ResampleMethod m);

}  // namespace s2m::core
