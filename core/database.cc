#include "core/database.h"

#include "core/pose.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>
#define XXH_INLINE_ALL  // header-only: no library to load at start-up
#include <xxhash.h>

#include <cerrno>

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <span>
#include <thread>

#include "core/error.h"
#include "core/mapped_file.h"

namespace s2m::core {

static_assert(std::endian::native == std::endian::little, "the database format is little endian");

namespace {

constexpr char kMagic[8] = {'S', '2', 'M', 'O', 'C', 'A', 'P', '\0'};
constexpr size_t kHeaderBytes = 16;
constexpr size_t kEntryBytes = 32;
constexpr uint64_t kAlignment = 4096;  // sections start on a page: views of them touch only their own pages

uint64_t align_up(uint64_t v) { return (v + kAlignment - 1) / kAlignment * kAlignment; }

// A section as written: its payload is the concatenation of `parts`, which point into
// the database (or into `owned`), so writing copies nothing.
struct Section {
  std::string tag;
  std::vector<std::span<const char>> parts;
  std::string owned;
  uint64_t size() const {
    uint64_t n = 0;
    for (const auto& p : parts) n += p.size();
    return n;
  }
};

template <typename T>
std::span<const char> bytes_of(const std::vector<T>& v) {
  return {reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T)};
}
template <typename T>
std::span<const char> bytes_of(const Column<T>& v) {
  return {reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T)};
}

template <typename T>
void append(std::vector<char>& out, const T& value) {
  const char* p = reinterpret_cast<const char*>(&value);
  out.insert(out.end(), p, p + sizeof(T));
}

// Arrays go to disk as they lie in memory: glm::vec3 is three floats, glm::quat four in
// the order x, y, z, w.
static_assert(sizeof(glm::vec3) == 12 && sizeof(glm::quat) == 16);
static_assert(offsetof(glm::quat, x) == 0 && offsetof(glm::quat, w) == 12, "GLM quaternions must be stored x, y, z, w");

uint64_t hash_of(const Section& s) {
  XXH3_state_t state;
  XXH3_64bits_reset(&state);
  for (const auto& p : s.parts) XXH3_64bits_update(&state, p.data(), p.size());
  return XXH3_64bits_digest(&state);
}

uint64_t hash_of(const char* data, size_t size) { return XXH3_64bits(data, size); }

nlohmann::json meta_json(const Database& db) {
  nlohmann::json clips = nlohmann::json::array();
  for (const ClipInfo& c : db.motion.clips) {
    clips.push_back({{"name", c.name},
                     {"source", c.source},
                     {"description", c.description},
                     {"fps", c.fps},
                     {"frame_count", c.frame_count},
                     {"first_frame", c.first_frame},
                     {"first_snapshot", c.first_snapshot},
                     {"snapshot_count", c.snapshot_count}});
  }
  return {{"generator", db.generator},
          {"resample",
           {{"method", to_string(db.params.method)},
            {"snapshot_rate", db.params.snapshot_rate},
            {"angle_threshold", db.params.angle_threshold},
            {"time_threshold", db.params.time_threshold}}},
          {"clip_count", db.motion.clips.size()},
          {"frame_count", db.motion.total_frames()},
          {"snapshot_count", db.snapshots.size()},
          {"clips", clips}};
}

std::vector<Section> build_sections(const Database& db) {
  std::vector<Section> s(7);
  s[0].tag = "META";
  // Names come from file names, which need not be UTF-8: invalid bytes become U+FFFD.
  s[0].owned = meta_json(db).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  s[0].parts = {std::span<const char>(s[0].owned.data(), s[0].owned.size())};
  s[1] = {"REST", {bytes_of(db.motion.rest_offsets)}, {}};
  s[2] = {"ROTS", {bytes_of(db.motion.rotations)}, {}};
  s[3] = {"ROOT", {bytes_of(db.motion.root_positions)}, {}};
  s[4] = {"MEAN", {bytes_of(db.motion.mean_pose)}, {}};
  s[5] = {"SPOS", {bytes_of(db.snapshots.positions)}, {}};
  // SIDX: frame[n] (i32); the clip and the time follow from the clip table (validate
  // checks that they do before anything is written).
  s[6] = {"SIDX", {bytes_of(db.snapshots.frame)}, {}};
  return s;
}

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
bool unit(const glm::quat& q) {
  const float n = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
  return std::isfinite(n) && std::abs(n - 1.0f) < 1e-3f;
}

}  // namespace

int quantise_pose(const JointPositions& world, int16_t* out) {
  for (int j = 1; j < kJoints; ++j)
    for (int a = 0; a < 3; ++a) {
      const float steps = (world[j][a] - world[kPelvis][a]) / kPositionStep;
      if (!(std::abs(steps) <= 32767.0f)) return j;  // NaN too
      out[(j - 1) * 3 + a] = static_cast<int16_t>(std::lrint(steps));
    }
  return -1;
}

bool SnapshotDb::add(int32_t clip_index, int32_t frame_index, float seconds, const JointPositions& world,
                     int* far_joint) {
  std::array<int16_t, kStoredPerSnapshot> q;
  const int far = quantise_pose(world, q.data());
  if (far_joint) *far_joint = far;
  if (far >= 0) return false;
  positions.insert(positions.end(), q.begin(), q.end());
  clip.push_back(clip_index);
  frame.push_back(frame_index);
  time.push_back(seconds);
  return true;
}

const char* to_string(ResampleMethod m) { return m == ResampleMethod::kTime ? "time" : "angle"; }

namespace {

// The checks of one array's values, run when the array is first used (every int16 of
// SPOS is a valid position, so it has no such check).
void check_finite(std::span<const glm::vec3> v, const std::string& file, const std::string& what) {
  for (size_t i = 0; i < v.size(); ++i)
    if (!finite(v[i])) throw InputError(file, what + " " + std::to_string(i) + " is not finite");
}
void check_unit(std::span<const glm::quat> v, const std::string& file, const std::string& what) {
  for (size_t i = 0; i < v.size(); ++i)
    if (!unit(v[i])) throw InputError(file, what + " " + std::to_string(i) + " is not a unit quaternion");
}

// Array sizes, clip ranges and the snapshot index: everything but the float arrays'
// values, so it reads no element of a view.
void validate_structure(const Database& db, const std::string& file) {
  const MotionDb& m = db.motion;
  const size_t clips = m.clips.size();
  const int64_t frames = m.total_frames();
  auto fail = [&](const std::string& what) { throw InputError(file, what); };
  if (m.rest_offsets.size() != clips * kJoints)
    fail("rest offsets hold " + std::to_string(m.rest_offsets.size()) + " entries, " + std::to_string(clips) +
         " clips need " + std::to_string(clips * kJoints));
  if (m.mean_pose.size() != clips * kJoints)
    fail("mean poses hold " + std::to_string(m.mean_pose.size()) + " entries, " + std::to_string(clips) +
         " clips need " + std::to_string(clips * kJoints));
  if (m.rotations.size() != static_cast<size_t>(frames) * kJoints)
    fail("rotations hold " + std::to_string(m.rotations.size()) + " entries, " + std::to_string(frames) +
         " frames need " + std::to_string(frames * kJoints));
  const SnapshotDb& s = db.snapshots;
  const size_t n = s.size();
  if (s.frame.size() != n || s.time.size() != n || s.positions.size() != n * kStoredPerSnapshot)
    fail("snapshot arrays disagree in length (clip " + std::to_string(n) + ", frame " + std::to_string(s.frame.size()) +
         ", time " + std::to_string(s.time.size()) + ", positions " + std::to_string(s.positions.size()) + " values, " +
         std::to_string(kStoredPerSnapshot) + " a snapshot)");
  int64_t next_frame = 0;
  int64_t next_snapshot = 0;
  for (size_t c = 0; c < clips; ++c) {
    const ClipInfo& ci = m.clips[c];
    const std::string where = "clip " + std::to_string(c) + " (" + ci.name + ")";
    if (ci.name.empty()) fail("clip " + std::to_string(c) + " has no name");
    if (!(ci.fps > 0 && std::isfinite(ci.fps))) fail(where + ": frame rate " + std::to_string(ci.fps) + " is not positive");
    if (ci.frame_count <= 0) fail(where + ": frame count " + std::to_string(ci.frame_count) + " is not positive");
    if (ci.first_frame != next_frame)
      fail(where + ": frames start at " + std::to_string(ci.first_frame) + ", expected " + std::to_string(next_frame));
    next_frame += ci.frame_count;
    if (ci.first_snapshot != next_snapshot || ci.snapshot_count < 0)
      fail(where + ": snapshots start at " + std::to_string(ci.first_snapshot) + ", expected " +
           std::to_string(next_snapshot));
    next_snapshot += ci.snapshot_count;
  }
  if (next_frame != frames)
    fail("clips cover " + std::to_string(next_frame) + " frames, the file holds " + std::to_string(frames));
  if (next_snapshot != static_cast<int64_t>(n))
    fail("clips cover " + std::to_string(next_snapshot) + " snapshots, the file holds " + std::to_string(n));
  for (size_t i = 0; i < n; ++i) {
    const int32_t c = s.clip[i];
    if (c < 0 || static_cast<size_t>(c) >= clips) fail("snapshot " + std::to_string(i) + " names clip " + std::to_string(c));
    const ClipInfo& ci = m.clips[c];
    if (static_cast<int64_t>(i) < ci.first_snapshot || static_cast<int64_t>(i) >= ci.first_snapshot + ci.snapshot_count)
      fail("snapshot " + std::to_string(i) + " lies outside the snapshot range of clip " + ci.name);
    if (s.frame[i] < 0 || s.frame[i] >= ci.frame_count)
      fail("snapshot " + std::to_string(i) + " names frame " + std::to_string(s.frame[i]) + " of clip " + ci.name +
           ", which has " + std::to_string(ci.frame_count));
    // The file stores neither the time nor the clip: both must be what it derives.
    if (s.time[i] != snapshot_time(s.frame[i], ci.fps))
      fail("snapshot " + std::to_string(i) + " has time " + std::to_string(s.time[i]) + " s, not frame " +
           std::to_string(s.frame[i]) + " / " + std::to_string(ci.fps) + " fps");
  }
}

}  // namespace

void validate(const Database& db, const std::string& file) {
  validate_structure(db, file);
  check_finite(db.motion.rest_offsets, file, "rest offset");
  check_finite(db.motion.root_positions, file, "root position of frame");
  check_unit(db.motion.rotations, file, "rotation");
  check_unit(db.motion.mean_pose, file, "mean pose rotation");
}

std::vector<SectionSize> section_sizes(const Database& db) {
  const size_t n = db.snapshots.size();
  const std::string meta = meta_json(db).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return {{"META", meta.size()},
          {"REST", db.motion.rest_offsets.size() * sizeof(glm::vec3)},
          {"ROTS", db.motion.rotations.size() * sizeof(glm::quat)},
          {"ROOT", db.motion.root_positions.size() * sizeof(glm::vec3)},
          {"MEAN", db.motion.mean_pose.size() * sizeof(glm::quat)},
          {"SPOS", db.snapshots.positions.size() * sizeof(int16_t)},
          {"SIDX", n * sizeof(int32_t)}};
}

namespace {

std::filesystem::path temporary_name(const std::filesystem::path& path, pid_t pid) {
  return path.string() + ".tmp-" + std::to_string(pid);
}

bool write_all(int fd, std::span<const char> bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    bytes = bytes.subspan(static_cast<size_t>(n));
  }
  return true;
}

// The temporaries "<path>.tmp-<pid>" of earlier writes that were killed: their process
// is gone. A temporary of a process still running (another write of the same path) stays.
void remove_stale_temporaries(const std::filesystem::path& path) {
  const std::string prefix = path.filename().string() + ".tmp-";
  const std::filesystem::path folder = path.has_parent_path() ? path.parent_path() : ".";
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(folder, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() <= prefix.size() || name.size() > prefix.size() + 9 || name.rfind(prefix, 0) != 0) continue;
    const std::string digits = name.substr(prefix.size());
    if (digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid <= 0 || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::filesystem::remove(e.path(), ec);
  }
}

}  // namespace

void write_database(const Database& db, const std::filesystem::path& path) {
  validate(db, path.string());
  const std::vector<Section> sections = build_sections(db);
  // The sections are hashed on another thread while they are written; the header, which
  // holds the hashes, is written last, over the zeros that kept its place.
  std::vector<uint64_t> hashes(sections.size());
  std::jthread hashing([&] {  // joined on every way out
    for (size_t i = 0; i < sections.size(); ++i) hashes[i] = hash_of(sections[i]);
  });
  const size_t header_bytes = kHeaderBytes + kEntryBytes * sections.size() + 8;
  uint64_t offset = align_up(header_bytes);
  std::vector<uint64_t> offsets;
  for (const Section& s : sections) {
    offsets.push_back(offset);
    offset = align_up(offset + s.size());
  }
  const std::vector<char> zeros(kAlignment, 0);
  const std::filesystem::path tmp = temporary_name(path, ::getpid());
  {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
      const int error = errno;
      throw InputError(path.string(), "cannot open " + tmp.string() + " for writing: " + std::strerror(error));
    }
    bool ok = true;
    for (size_t left = header_bytes; left > 0; left -= std::min(left, zeros.size()))
      ok = ok && write_all(fd, std::span<const char>(zeros.data(), std::min(left, zeros.size())));
    uint64_t at = header_bytes;
    for (size_t i = 0; i < sections.size(); ++i) {
      ok = ok && write_all(fd, std::span<const char>(zeros.data(), offsets[i] - at));
      for (const auto& p : sections[i].parts) ok = ok && write_all(fd, p);
      at = offsets[i] + sections[i].size();
    }
    hashing.join();
    std::vector<char> header;
    header.insert(header.end(), kMagic, kMagic + 8);
    append(header, kDatabaseVersion);
    append(header, static_cast<uint32_t>(sections.size()));
    for (size_t i = 0; i < sections.size(); ++i) {
      header.insert(header.end(), sections[i].tag.begin(), sections[i].tag.end());
      append(header, uint32_t{0});
      append(header, offsets[i]);
      append(header, sections[i].size());
      append(header, hashes[i]);
    }
    append(header, hash_of(header.data(), header.size()));
    ok = ok && ::lseek(fd, 0, SEEK_SET) == 0 && write_all(fd, header);
    // On the disk before the rename makes it the database: a crash of the machine, not
    // only of the program, leaves the old file or the whole new one.
    ok = ok && ::fsync(fd) == 0;
    const int error = errno;
    ok = ::close(fd) == 0 && ok;
    if (!ok) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw InputError(path.string(), "writing " + tmp.string() + " failed: " + std::strerror(error));
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw InputError(path.string(), "cannot rename " + tmp.string() + " into place: " + ec.message());
  }
  remove_stale_temporaries(path);
}

namespace {

struct SectionView {
  uint64_t offset = 0;
  uint64_t size = 0;
  uint64_t hash = 0;
};

template <typename T>
T read_at(std::span<const char> buf, size_t offset) {
  T v;
  std::memcpy(&v, buf.data() + offset, sizeof(T));
  return v;
}

// What a reader holds on to: the mapping (or the bytes copied from memory) the views
// point into.
struct Backing {
  std::span<const char> bytes;
  std::shared_ptr<const MappedFile> file;        // mapped
  std::shared_ptr<const std::vector<char>> copy;  // read from memory
};

// Hashes a section and checks that the file still holds it: the first time its bytes
// are read, the pages come from the file, and a truncation since it was opened is
// caught here (by size, or by the SIGBUS handler's zero pages).
void check_section(const Backing& b, const std::string& file, const std::string& tag, const SectionView& v) {
  auto truncated = [&] {
    return InputError(file, "the file was truncated or changed while in use (section " + tag +
                                "); open it again (`sketch2mocap index` replaces a database without changing "
                                "the old file)");
  };
  if (b.file && b.file->current_size() < b.bytes.size()) throw truncated();
  const uint64_t h = hash_of(b.bytes.data() + v.offset, v.size);
  if (b.file && b.file->damaged()) throw truncated();
  if (h != v.hash) throw InputError(file, "corrupted: checksum of section " + tag + " does not match");
}

// A view of section `tag` as an array of T, checked by `content` after its hash, at
// once when `now`, else on first use.
template <typename T>
Column<T> view_of(const Backing& b, const std::string& file, const char* tag, const SectionView& v, bool now,
                  std::function<void(std::span<const T>)> content) {
  const T* data = reinterpret_cast<const T*>(b.bytes.data() + v.offset);
  const size_t n = v.size / sizeof(T);
  auto check = std::make_shared<LazyCheck>([b, file, tag = std::string(tag), v, data, n, content] {
    check_section(b, file, tag, v);
    content(std::span<const T>(data, n));
  });
  if (now) check->ensure();
  return Column<T>::view(data, n, std::move(check));
}

Database parse(const Backing& b, const std::string& file, Sections check_now) {
  const std::span<const char> buf = b.bytes;
  if (buf.size() < kHeaderBytes)
    throw InputError(file, "truncated: " + std::to_string(buf.size()) + " bytes, shorter than the header");
  if (std::memcmp(buf.data(), kMagic, 8) != 0) throw InputError(file, "not a sketch2mocap database (wrong magic tag)");
  const uint32_t version = read_at<uint32_t>(buf, 8);
  if (version != kDatabaseVersion)
    throw InputError(file, "unsupported database version " + std::to_string(version) + " (this program reads version " +
                               std::to_string(kDatabaseVersion) + "); rebuild it with `sketch2mocap index`");
  const uint32_t count = read_at<uint32_t>(buf, 12);
  if (count > 64) throw InputError(file, "corrupted header: " + std::to_string(count) + " sections");
  const size_t table_end = kHeaderBytes + kEntryBytes * count;
  if (buf.size() < table_end + 8)
    throw InputError(file, "truncated: the section table needs " + std::to_string(table_end + 8) +
                               " bytes, the file has " + std::to_string(buf.size()));
  if (hash_of(buf.data(), table_end) != read_at<uint64_t>(buf, table_end))
    throw InputError(file, "corrupted: checksum of the section table does not match");
  std::map<std::string, SectionView> sections;
  std::vector<std::pair<uint64_t, uint64_t>> ranges = {{0, table_end + 8}};
  for (uint32_t i = 0; i < count; ++i) {
    const size_t e = kHeaderBytes + kEntryBytes * i;
    const std::string tag(buf.data() + e, 4);
    SectionView v{read_at<uint64_t>(buf, e + 8), read_at<uint64_t>(buf, e + 16), read_at<uint64_t>(buf, e + 24)};
    if (read_at<uint32_t>(buf, e + 4) != 0 || v.offset % kAlignment != 0 || sections.count(tag))
      throw InputError(file, "corrupted header: section " + std::to_string(i) + " (" + tag + ")");
    if (v.offset > buf.size() || v.size > buf.size() - v.offset)
      throw InputError(file, "truncated: section " + tag + " needs bytes " + std::to_string(v.offset) + ".." +
                                 std::to_string(v.offset + v.size) + ", the file has " + std::to_string(buf.size()));
    sections[tag] = v;
    ranges.push_back({v.offset, v.offset + v.size});
  }
  // Every byte outside the table and the sections is a zero: a flipped byte anywhere in
  // the file is found.
  std::sort(ranges.begin(), ranges.end());
  for (size_t i = 0; i < ranges.size(); ++i) {
    const uint64_t gap_end = i + 1 < ranges.size() ? ranges[i + 1].first : buf.size();
    if (gap_end < ranges[i].second) throw InputError(file, "corrupted header: sections overlap");
    for (uint64_t p = ranges[i].second; p < gap_end; ++p)
      if (buf[p] != 0) throw InputError(file, "corrupted: byte " + std::to_string(p) + " between sections is not zero");
  }
  auto need = [&](const char* tag, uint64_t record) -> const SectionView& {
    auto it = sections.find(tag);
    if (it == sections.end()) throw InputError(file, std::string("section ") + tag + " is missing");
    if (it->second.size % record != 0)
      throw InputError(file, std::string("section ") + tag + " holds " + std::to_string(it->second.size) +
                                 " bytes, not a multiple of " + std::to_string(record));
    return it->second;
  };

  Database db;
  db.file = b.file;
  const SectionView& meta_s = need("META", 1);
  check_section(b, file, "META", meta_s);
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(buf.data() + meta_s.offset, buf.data() + meta_s.offset + meta_s.size);
    db.generator = meta.at("generator").get<std::string>();
    const auto& r = meta.at("resample");
    const std::string method = r.at("method").get<std::string>();
    if (method != "time" && method != "angle") throw InputError(file, "META: unknown resampling method \"" + method + "\"");
    db.params.method = method == "time" ? ResampleMethod::kTime : ResampleMethod::kAngle;
    db.params.snapshot_rate = r.at("snapshot_rate").get<double>();
    db.params.angle_threshold = r.at("angle_threshold").get<double>();
    db.params.time_threshold = r.at("time_threshold").get<double>();
    const auto& clips = meta.at("clips");
    db.motion.clips.reserve(clips.size());
    for (const auto& c : clips) {
      ClipInfo ci;
      ci.name = c.at("name").get<std::string>();
      ci.source = c.at("source").get<std::string>();
      ci.description = c.at("description").get<std::string>();
      ci.fps = c.at("fps").get<double>();
      ci.frame_count = c.at("frame_count").get<int32_t>();
      ci.first_frame = c.at("first_frame").get<int64_t>();
      ci.first_snapshot = c.at("first_snapshot").get<int32_t>();
      ci.snapshot_count = c.at("snapshot_count").get<int32_t>();
      db.motion.clips.push_back(std::move(ci));
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file, std::string("META section: ") + e.what());
  }
  // SIDX is copied, and the clip and time of every snapshot derived from it and the
  // clip table: indices used to address other arrays must not change under us.
  const SectionView& idx = need("SIDX", 4);
  check_section(b, file, "SIDX", idx);
  const size_t n = idx.size / 4;
  db.snapshots.frame.resize(n);
  std::memcpy(db.snapshots.frame.data(), buf.data() + idx.offset, n * 4);
  db.snapshots.clip.resize(n);
  db.snapshots.time.resize(n);
  for (size_t c = 0; c < db.motion.clips.size(); ++c) {
    const ClipInfo& ci = db.motion.clips[c];
    // validate_structure reports a range that does not fit; here it is only not followed.
    if (ci.first_snapshot < 0 || ci.snapshot_count < 0 ||
        static_cast<int64_t>(ci.first_snapshot) + ci.snapshot_count > static_cast<int64_t>(n))
      continue;
    for (int32_t k = 0; k < ci.snapshot_count; ++k) {
      const size_t s = static_cast<size_t>(ci.first_snapshot + k);
      db.snapshots.clip[s] = static_cast<int32_t>(c);
      db.snapshots.time[s] = snapshot_time(db.snapshots.frame[s], ci.fps);
    }
  }

  const bool snapshots_now = (static_cast<unsigned>(check_now) & static_cast<unsigned>(Sections::kSnapshots)) != 0;
  const bool motion_now = check_now == Sections::kAll;
  db.snapshots.positions = view_of<int16_t>(b, file, "SPOS", need("SPOS", kStoredPerSnapshot * 2), snapshots_now,
                                            [](std::span<const int16_t>) {});
  db.motion.rest_offsets = view_of<glm::vec3>(b, file, "REST", need("REST", 12), motion_now,
                                              [file](std::span<const glm::vec3> v) { check_finite(v, file, "rest offset"); });
  db.motion.rotations = view_of<glm::quat>(b, file, "ROTS", need("ROTS", 16), motion_now,
                                           [file](std::span<const glm::quat> v) { check_unit(v, file, "rotation"); });
  db.motion.root_positions =
      view_of<glm::vec3>(b, file, "ROOT", need("ROOT", 12), motion_now,
                         [file](std::span<const glm::vec3> v) { check_finite(v, file, "root position of frame"); });
  db.motion.mean_pose = view_of<glm::quat>(b, file, "MEAN", need("MEAN", 16), motion_now,
                                           [file](std::span<const glm::quat> v) { check_unit(v, file, "mean pose rotation"); });
  validate_structure(db, file);
  return db;
}

}  // namespace

void Database::check_file() const {
  if (file && (file->damaged() || file->current_size() < file->bytes().size()))
    throw InputError(file->name(), "the file was truncated or changed while in use; open it again");
}

Database open_database(const std::filesystem::path& path, Sections check_now) {
  Backing b;
  b.file = MappedFile::open(path);
  b.bytes = b.file->bytes();
  return parse(b, path.string(), check_now);
}

Database read_database(const std::filesystem::path& path) { return open_database(path, Sections::kAll); }

Database parse_database(std::span<const char> bytes, const std::string& file) {
  Backing b;
  b.copy = std::make_shared<const std::vector<char>>(bytes.begin(), bytes.end());
  b.bytes = std::span<const char>(b.copy->data(), b.copy->size());
  return parse(b, file, Sections::kAll);
}

int find_clip(const core::MotionDb& db, const std::string& name, const std::string& origin) {
  for (size_t i = 0; i < db.clips.size(); ++i)
    if (db.clips[i].name == name) return static_cast<int>(i);
  std::string list;
  for (size_t i = 0; i < db.clips.size() && i < 12; ++i) list += (i ? ", " : "") + db.clips[i].name;
  if (db.clips.size() > 12) list += ", ...";
  throw UnknownClipError(origin, "unknown clip \"" + name + "\" (the database has " + std::to_string(db.clips.size()) +
                                     (db.clips.size() == 1 ? " clip: " : " clips: ") + list + ")");
}

JointPositions MotionDb::frame_joints(int32_t clip, int32_t frame) const {
  const size_t c = static_cast<size_t>(clip);
  const int64_t g = clips[c].first_frame + frame;
  JointPositions out;
  forward_kinematics(std::span<const glm::vec3, kJoints>(rest_offsets.data() + c * kJoints, kJoints),
                     std::span<const glm::quat, kJoints>(rotations.data() + g * kJoints, kJoints),
                     root_positions[static_cast<size_t>(g)], out);
  return out;
}

}  // namespace s2m::core
