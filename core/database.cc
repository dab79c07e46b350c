#include "core/database.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <span>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace s2m::core {

static_assert(std::endian::native == std::endian::little, "the database format is little endian");

namespace {

constexpr char kMagic[8] = {'S', '2', 'M', 'O', 'C', 'A', 'P', '\0'};
constexpr size_t kHeaderBytes = 16;
constexpr size_t kEntryBytes = 24;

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
void append(std::vector<char>& out, const T& value) {
  const char* p = reinterpret_cast<const char*>(&value);
  out.insert(out.end(), p, p + sizeof(T));
}

// Arrays go to disk as they lie in memory: glm::vec3 is three floats, glm::quat four in
// the order x, y, z, w.
static_assert(sizeof(glm::vec3) == 12 && sizeof(glm::quat) == 16);
static_assert(offsetof(glm::quat, x) == 0 && offsetof(glm::quat, w) == 12, "GLM quaternions must be stored x, y, z, w");

uint32_t crc_of(uint32_t crc, const char* data, size_t size) {
  // zlib takes uInt lengths; feed large sections in chunks.
  while (size > 0) {
    const uInt chunk = static_cast<uInt>(std::min<size_t>(size, 1u << 30));
    crc = static_cast<uint32_t>(crc32(crc, reinterpret_cast<const Bytef*>(data), chunk));
    data += chunk;
    size -= chunk;
  }
  return crc;
}

uint32_t crc_of(const Section& s) {
  uint32_t crc = static_cast<uint32_t>(crc32(0L, Z_NULL, 0));
  for (const auto& p : s.parts) crc = crc_of(crc, p.data(), p.size());
  return crc;
}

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
  // SIDX: clip[n] (i32), frame[n] (i32), time[n] (f32), one array after the other.
  s[6] = {"SIDX", {bytes_of(db.snapshots.clip), bytes_of(db.snapshots.frame), bytes_of(db.snapshots.time)}, {}};
  return s;
}

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
bool unit(const glm::quat& q) {
  const float n = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
  return std::isfinite(n) && std::abs(n - 1.0f) < 1e-3f;
}

}  // namespace

const char* to_string(ResampleMethod m) { return m == ResampleMethod::kTime ? "time" : "angle"; }

void validate(const Database& db, const std::string& file) {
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
  if (s.frame.size() != n || s.time.size() != n || s.positions.size() != n * kJoints * 3)
    fail("snapshot arrays disagree in length (clip " + std::to_string(n) + ", frame " +
         std::to_string(s.frame.size()) + ", time " + std::to_string(s.time.size()) + ", positions " +
         std::to_string(s.positions.size()) + " floats)");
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
    if (!std::isfinite(s.time[i])) fail("snapshot " + std::to_string(i) + " has a time that is not finite");
  }
  for (size_t i = 0; i < s.positions.size(); ++i)
    if (!std::isfinite(s.positions[i])) fail("snapshot " + std::to_string(i / (kJoints * 3)) + " has a joint position that is not finite");
  for (size_t i = 0; i < m.rest_offsets.size(); ++i)
    if (!finite(m.rest_offsets[i])) fail("rest offset " + std::to_string(i) + " is not finite");
  for (size_t i = 0; i < m.root_positions.size(); ++i)
    if (!finite(m.root_positions[i])) fail("root position of frame " + std::to_string(i) + " is not finite");
  for (size_t i = 0; i < m.rotations.size(); ++i)
    if (!unit(m.rotations[i])) fail("rotation " + std::to_string(i) + " is not a unit quaternion");
  for (size_t i = 0; i < m.mean_pose.size(); ++i)
    if (!unit(m.mean_pose[i])) fail("mean pose rotation " + std::to_string(i) + " is not a unit quaternion");
}

std::vector<SectionSize> section_sizes(const Database& db) {
  std::vector<SectionSize> out;
  for (const Section& s : build_sections(db)) out.push_back({s.tag, s.size()});
  return out;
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
  std::vector<char> header;
  header.insert(header.end(), kMagic, kMagic + 8);
  append(header, kDatabaseVersion);
  append(header, static_cast<uint32_t>(sections.size()));
  uint64_t offset = kHeaderBytes + kEntryBytes * sections.size();
  for (const Section& s : sections) {
    header.insert(header.end(), s.tag.begin(), s.tag.end());
    append(header, crc_of(s));
    append(header, offset);
    append(header, s.size());
    offset += s.size();
  }
  const std::filesystem::path tmp = temporary_name(path, ::getpid());
  {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0)
      throw InputError(path.string(), "cannot open " + tmp.string() + " for writing: " + std::strerror(errno));
    bool ok = write_all(fd, header);
    for (const Section& s : sections)
      for (const auto& p : s.parts) ok = ok && write_all(fd, p);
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
  const char* data = nullptr;
  uint64_t size = 0;
  bool found = false;
};

template <typename T>
T read_at(std::span<const char> buf, size_t offset) {
  T v;
  std::memcpy(&v, buf.data() + offset, sizeof(T));
  return v;
}

// Arrays lie on disk as in memory (see the static_asserts above): one copy each.
template <typename T>
std::vector<T> read_array(const SectionView& s) {
  std::vector<T> out(s.size / sizeof(T));
  std::memcpy(out.data(), s.data, out.size() * sizeof(T));
  return out;
}

}  // namespace

Database read_database(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(file, "cannot open the database (does the file exist?)");
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_database(bytes, file);
}

Database parse_database(std::span<const char> buf, const std::string& file) {
  if (buf.size() < kHeaderBytes)
    throw InputError(file, "truncated: " + std::to_string(buf.size()) + " bytes, shorter than the header");
  if (std::memcmp(buf.data(), kMagic, 8) != 0) throw InputError(file, "not a sketch2mocap database (wrong magic tag)");
  const uint32_t version = read_at<uint32_t>(buf, 8);
  if (version != kDatabaseVersion)
    throw InputError(file, "unsupported database version " + std::to_string(version) + " (this program reads version " +
                               std::to_string(kDatabaseVersion) + "); rebuild it with `sketch2mocap index`");
  const uint32_t count = read_at<uint32_t>(buf, 12);
  if (count > 64) throw InputError(file, "corrupted header: " + std::to_string(count) + " sections");
  if (buf.size() < kHeaderBytes + kEntryBytes * count)
    throw InputError(file, "truncated: the section table needs " + std::to_string(kHeaderBytes + kEntryBytes * count) +
                               " bytes, the file has " + std::to_string(buf.size()));
  std::map<std::string, SectionView> sections;
  for (uint32_t i = 0; i < count; ++i) {
    const size_t e = kHeaderBytes + kEntryBytes * i;
    const std::string tag(buf.data() + e, 4);
    const uint32_t crc = read_at<uint32_t>(buf, e + 4);
    const uint64_t offset = read_at<uint64_t>(buf, e + 8);
    const uint64_t size = read_at<uint64_t>(buf, e + 16);
    if (offset > buf.size() || size > buf.size() - offset)
      throw InputError(file, "truncated: section " + tag + " needs bytes " + std::to_string(offset) + ".." +
                                 std::to_string(offset + size) + ", the file has " + std::to_string(buf.size()));
    if (crc_of(static_cast<uint32_t>(crc32(0L, Z_NULL, 0)), buf.data() + offset, size) != crc)
      throw InputError(file, "corrupted: checksum of section " + tag + " does not match");
    sections[tag] = {buf.data() + offset, size, true};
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
  const SectionView& meta_s = need("META", 1);
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(meta_s.data, meta_s.data + meta_s.size);
    db.generator = meta.at("generator").get<std::string>();
    const auto& r = meta.at("resample");
    const std::string method = r.at("method").get<std::string>();
    if (method != "time" && method != "angle") throw InputError(file, "META: unknown resampling method \"" + method + "\"");
    db.params.method = method == "time" ? ResampleMethod::kTime : ResampleMethod::kAngle;
    db.params.snapshot_rate = r.at("snapshot_rate").get<double>();
    db.params.angle_threshold = r.at("angle_threshold").get<double>();
    db.params.time_threshold = r.at("time_threshold").get<double>();
    for (const auto& c : meta.at("clips")) {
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
  db.motion.rest_offsets = read_array<glm::vec3>(need("REST", 12));
  db.motion.rotations = read_array<glm::quat>(need("ROTS", 16));
  db.motion.root_positions = read_array<glm::vec3>(need("ROOT", 12));
  db.motion.mean_pose = read_array<glm::quat>(need("MEAN", 16));
  db.snapshots.positions = read_array<float>(need("SPOS", kJoints * 3 * 4));
  const SectionView& idx = need("SIDX", 12);
  const size_t n = idx.size / 12;
  db.snapshots.clip.resize(n);
  db.snapshots.frame.resize(n);
  db.snapshots.time.resize(n);
  std::memcpy(db.snapshots.clip.data(), idx.data, n * 4);
  std::memcpy(db.snapshots.frame.data(), idx.data + n * 4, n * 4);
  std::memcpy(db.snapshots.time.data(), idx.data + n * 8, n * 4);
  validate(db, file);
  return db;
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

}  // namespace s2m::core
