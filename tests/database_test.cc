// Database files: round trip, and every kind of damage a reader must name.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>

#define XXH_INLINE_ALL
#include <xxhash.h>

#include "core/database.h"
#include "core/error.h"
#include "core/mapped_file.h"
#include "tests/test_util.h"

namespace s2m::core {
namespace {

Database make_database(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  std::uniform_int_distribution<int> steps(-32768, 32767);
  Database db;
  db.generator = "test";
  db.params.method = ResampleMethod::kTime;
  db.params.snapshot_rate = 12.5;
  int64_t frame = 0;
  int32_t snap = 0;
  for (int c = 0; c < 3; ++c) {
    ClipInfo ci;
    ci.name = "clip_" + std::to_string(c);
    ci.source = "/data/clip_" + std::to_string(c) + ".amc";
    ci.description = c == 1 ? "walk, \"quoted\"" : "";
    ci.fps = 120;
    ci.frame_count = 5 + c;
    ci.first_frame = frame;
    ci.first_snapshot = snap;
    ci.snapshot_count = 2;
    frame += ci.frame_count;
    snap += 2;
    db.motion.clips.push_back(ci);
    for (int j = 0; j < kJoints; ++j) {
      db.motion.rest_offsets.push_back({u(rng), u(rng), u(rng)});
      db.motion.mean_pose.push_back(glm::normalize(glm::quat(u(rng), u(rng), u(rng), u(rng))));
    }
    for (int f = 0; f < ci.frame_count; ++f) {
      db.motion.root_positions.push_back({u(rng), u(rng), u(rng)});
      for (int j = 0; j < kJoints; ++j)
        db.motion.rotations.push_back(glm::normalize(glm::quat(u(rng), u(rng), u(rng), u(rng))));
    }
    for (int s = 0; s < 2; ++s) {
      db.snapshots.clip.push_back(c);
      db.snapshots.frame.push_back(s * 3);
      db.snapshots.time.push_back(snapshot_time(s * 3, ci.fps));
      for (int k = 0; k < kStoredPerSnapshot; ++k) db.snapshots.positions.push_back(static_cast<int16_t>(steps(rng)));
    }
  }
  return db;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string read_error(const std::filesystem::path& p) {
  try {
    read_database(p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

// A clip named after a file whose name is not UTF-8 (Latin-1 "café") is written, the
// bad byte replaced, instead of failing the whole index at the end.
TEST(DatabaseTest, NamesThatAreNotUtf8AreWrittenWithAReplacementCharacter) {
  s2m::testing::TempDir dir;
  Database db = make_database(3);
  db.motion.clips[0].name = "caf\xe9";
  db.motion.clips[0].source = "/data/caf\xe9.amc";
  write_database(db, dir / "latin1.s2m");
  const Database back = read_database(dir / "latin1.s2m");
  EXPECT_EQ(back.motion.clips[0].name, "caf\xef\xbf\xbd");
  EXPECT_EQ(back.motion.clips[0].source, "/data/caf\xef\xbf\xbd.amc");
  EXPECT_EQ(back.motion.clips[1].name, db.motion.clips[1].name);
}

TEST(DatabaseTest, RoundTripKeepsEveryField) {
  testing::TempDir dir;
  const Database db = make_database(7);
  write_database(db, dir / "a.s2m");
  const Database back = read_database(dir / "a.s2m");
  EXPECT_EQ(back.generator, "test");
  EXPECT_EQ(back.params.method, ResampleMethod::kTime);
  EXPECT_EQ(back.params.snapshot_rate, 12.5);
  ASSERT_EQ(back.motion.clips.size(), 3u);
  for (size_t c = 0; c < 3; ++c) {
    EXPECT_EQ(back.motion.clips[c].name, db.motion.clips[c].name);
    EXPECT_EQ(back.motion.clips[c].source, db.motion.clips[c].source);
    EXPECT_EQ(back.motion.clips[c].description, db.motion.clips[c].description);
    EXPECT_EQ(back.motion.clips[c].frame_count, db.motion.clips[c].frame_count);
    EXPECT_EQ(back.motion.clips[c].first_frame, db.motion.clips[c].first_frame);
  }
  EXPECT_EQ(back.motion.rest_offsets, db.motion.rest_offsets);
  EXPECT_EQ(back.motion.root_positions, db.motion.root_positions);
  ASSERT_EQ(back.motion.rotations.size(), db.motion.rotations.size());
  for (size_t i = 0; i < db.motion.rotations.size(); ++i) EXPECT_EQ(back.motion.rotations[i], db.motion.rotations[i]);
  for (size_t i = 0; i < db.motion.mean_pose.size(); ++i) EXPECT_EQ(back.motion.mean_pose[i], db.motion.mean_pose[i]);
  EXPECT_EQ(back.snapshots.positions, db.snapshots.positions);
  EXPECT_EQ(back.snapshots.clip, db.snapshots.clip);
  EXPECT_EQ(back.snapshots.frame, db.snapshots.frame);
  EXPECT_EQ(back.snapshots.time, db.snapshots.time);
  // No temporary file is left behind.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(DatabaseTest, RejectsMissingFileAndWrongMagic) {
  testing::TempDir dir;
  EXPECT_NE(read_error(dir / "none.s2m").find("cannot open"), std::string::npos);
  testing::write_text(dir / "text.s2m", "hello, this is not a database at all");
  EXPECT_NE(read_error(dir / "text.s2m").find("not a sketch2mocap database"), std::string::npos);
}

TEST(DatabaseTest, RejectsUnknownVersionNamingIt) {
  testing::TempDir dir;
  write_database(make_database(1), dir / "a.s2m");
  std::string bytes = slurp(dir / "a.s2m");
  bytes[8] = 9;  // version field
  testing::write_text(dir / "v9.s2m", bytes);
  const std::string err = read_error(dir / "v9.s2m");
  EXPECT_NE(err.find("unsupported database version 9"), std::string::npos) << err;
  EXPECT_NE(err.find("v9.s2m"), std::string::npos) << err;
}

TEST(DatabaseTest, RejectsTruncatedFileAtEveryLength) {
  testing::TempDir dir;
  write_database(make_database(2), dir / "a.s2m");
  const std::string bytes = slurp(dir / "a.s2m");
  for (size_t len : {size_t{0}, size_t{10}, size_t{20}, size_t{100}, bytes.size() / 2, bytes.size() - 1}) {
    testing::write_text(dir / "t.s2m", bytes.substr(0, len));
    const std::string err = read_error(dir / "t.s2m");
    EXPECT_TRUE(err.find("truncated") != std::string::npos || err.find("not a sketch2mocap") != std::string::npos)
        << "length " << len << ": " << err;
  }
}

// Where each section lies in a file (the section table, core/database.h).
struct Placed {
  std::string tag;
  size_t offset, size;
};
std::vector<Placed> section_table(const std::string& bytes) {
  uint32_t count;
  std::memcpy(&count, bytes.data() + 12, 4);
  std::vector<Placed> out;
  for (uint32_t i = 0; i < count; ++i) {
    const char* e = bytes.data() + 16 + 32 * i;
    uint64_t offset, size;
    std::memcpy(&offset, e + 8, 8);
    std::memcpy(&size, e + 16, 8);
    out.push_back({std::string(e, 4), offset, size});
  }
  return out;
}

// Touches every element of every array, as a command using all of them would.
void touch_all(const Database& db) {
  float sum = 0;
  for (int16_t x : db.snapshots.positions) sum += x;
  for (const glm::vec3& v : db.motion.rest_offsets) sum += v.x;
  for (const glm::quat& q : db.motion.rotations) sum += q.w;
  for (const glm::vec3& v : db.motion.root_positions) sum += v.y;
  for (const glm::quat& q : db.motion.mean_pose) sum += q.x;
  [[maybe_unused]] static volatile float sink;
  sink = sum;  // the reads are the point: kept, whatever the optimiser sees
}

TEST(DatabaseTest, RejectsAFlippedByteAnywhere) {
  testing::TempDir dir;
  write_database(make_database(3), dir / "a.s2m");
  const std::string bytes = slurp(dir / "a.s2m");
  std::mt19937 rng(3);
  std::uniform_int_distribution<size_t> pos(0, bytes.size() - 1);
  for (int trial = 0; trial < 60; ++trial) {
    std::string bad = bytes;
    const size_t at = pos(rng);
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    testing::write_text(dir / "f.s2m", bad);
    const std::string err = read_error(dir / "f.s2m");
    EXPECT_TRUE(err.find("corrupted") != std::string::npos || err.find("not a sketch2mocap") != std::string::npos ||
                err.find("unsupported database version") != std::string::npos)
        << "byte " << at << ": " << err;
  }
}

// Reading one section checks that section: a flipped byte in each is found by the
// first access to it, whichever sections were checked when the file was opened, and
// a damaged section a command does not use does not stop it.
TEST(DatabaseTest, AFlippedByteInEachSectionIsFoundWhenThatSectionIsRead) {
  testing::TempDir dir;
  write_database(make_database(5), dir / "a.s2m");
  const std::string bytes = slurp(dir / "a.s2m");
  const std::vector<Placed> table = section_table(bytes);
  ASSERT_EQ(table.size(), 7u);
  for (const Placed& p : table) {
    std::string bad = bytes;
    bad[p.offset + p.size / 2] = static_cast<char>(bad[p.offset + p.size / 2] ^ 0x01);
    testing::write_text(dir / "f.s2m", bad);
    const std::string expected = "checksum of section " + p.tag + " does not match";
    if (p.tag == "META" || p.tag == "SIDX") {  // checked when the file is opened
      try {
        open_database(dir / "f.s2m", Sections::kIndex);
        ADD_FAILURE() << p.tag << ": no error";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
      }
      continue;
    }
    const Database db = open_database(dir / "f.s2m", Sections::kIndex);
    const auto read_section = [&]() -> float {
      if (p.tag == "SPOS") return db.snapshots.positions[0] * kPositionStep;
      if (p.tag == "REST") return db.motion.rest_offsets[0].x;
      if (p.tag == "ROTS") return db.motion.rotations[0].w;
      if (p.tag == "ROOT") return db.motion.root_positions[0].y;
      return db.motion.mean_pose[0].z;
    };
    try {
      read_section();
      ADD_FAILURE() << p.tag << ": no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("f.s2m"), std::string::npos) << e.what();
    }
    // The other sections read fine.
    if (p.tag != "SPOS") {
      EXPECT_NO_THROW(db.snapshots.positions[0]) << p.tag;
    }
    if (p.tag != "ROTS") {
      EXPECT_NO_THROW(db.motion.rotations[0]) << p.tag;
    }
    // Asked for at open, the damaged section fails the open.
    const Sections now = p.tag == "SPOS" ? Sections::kSnapshots : Sections::kAll;
    EXPECT_THROW(open_database(dir / "f.s2m", now), InputError) << p.tag;
  }
}

// A value that hashes right but is not valid (a non-unit quaternion written by another
// program) is found on first use too, naming the entry.
TEST(DatabaseTest, ValuesOfALateSectionAreCheckedOnFirstUse) {
  testing::TempDir dir;
  Database db = make_database(6);
  write_database(db, dir / "a.s2m");
  std::string bytes = slurp(dir / "a.s2m");
  const std::vector<Placed> table = section_table(bytes);
  const uint32_t count = static_cast<uint32_t>(table.size());
  for (uint32_t i = 0; i < count; ++i) {
    const Placed& p = table[i];
    if (p.tag != "ROTS") continue;
    const float two = 2.0f;
    std::memcpy(bytes.data() + p.offset + 3 * 16 + 12, &two, 4);  // w of rotation 3
    // Hashed again, as a writer that does not check values would.
    const uint64_t h = XXH3_64bits(bytes.data() + p.offset, p.size);
    std::memcpy(bytes.data() + 16 + 32 * i + 24, &h, 8);
  }
  const uint64_t table_hash = XXH3_64bits(bytes.data(), 16 + 32 * count);
  std::memcpy(bytes.data() + 16 + 32 * count, &table_hash, 8);
  testing::write_text(dir / "b.s2m", bytes);
  const Database back = open_database(dir / "b.s2m", Sections::kSnapshots);
  EXPECT_NO_THROW(back.snapshots.positions[0]);
  try {
    back.motion.rotations[0];
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rotation 3 is not a unit quaternion"), std::string::npos) << e.what();
  }
}

TEST(DatabaseTest, ViewsPointIntoTheMappedFile) {
  testing::TempDir dir;
  write_database(make_database(7), dir / "a.s2m");
  const Database db = open_database(dir / "a.s2m", Sections::kIndex);
  ASSERT_NE(db.file, nullptr);
  EXPECT_TRUE(db.snapshots.positions.is_view());
  EXPECT_TRUE(db.motion.rotations.is_view());
  const char* begin = db.file->bytes().data();
  const char* end = begin + db.file->bytes().size();
  const char* p = reinterpret_cast<const char*>(db.motion.rotations.data());
  EXPECT_TRUE(p >= begin && p < end);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % 4096, 0u);
  // A copy shares the view; a write to a copy copies it first and leaves the file alone.
  Database copy = db;
  copy.snapshots.positions[0] = static_cast<int16_t>(db.snapshots.positions[0] + 1);
  EXPECT_FALSE(copy.snapshots.positions.is_view());
  EXPECT_NE(db.snapshots.positions[0], copy.snapshots.positions[0]);
  EXPECT_EQ(db.snapshots.positions.size(), copy.snapshots.positions.size());
}

// The file truncated under a mapping: a section read for the first time after it says
// so; one read before (whose pages are gone now) reads zeros instead of raising SIGBUS,
// and check_file() says the file changed.
TEST(DatabaseTest, ATruncatedMappedFileIsAnErrorNotACrash) {
  testing::TempDir dir;
  write_database(make_database(8), dir / "a.s2m");
  const auto size = std::filesystem::file_size(dir / "a.s2m");
  {
    const Database db = open_database(dir / "a.s2m", Sections::kIndex);
    std::filesystem::resize_file(dir / "a.s2m", size / 3);
    try {
      db.motion.mean_pose[0];
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("truncated or changed while in use"), std::string::npos) << e.what();
    }
    EXPECT_THROW(db.check_file(), InputError);
  }
  write_database(make_database(8), dir / "a.s2m");
  {
    const Database db = open_database(dir / "a.s2m", Sections::kAll);
    EXPECT_NO_THROW(db.check_file());
    std::filesystem::resize_file(dir / "a.s2m", 100);
    touch_all(db);  // pages past the end: SIGBUS, answered with zeros
    EXPECT_TRUE(db.file->damaged());
    EXPECT_THROW(db.check_file(), InputError);
  }
  // A later mapping of a healthy file is not damaged.
  write_database(make_database(8), dir / "a.s2m");
  const Database db = open_database(dir / "a.s2m", Sections::kAll);
  touch_all(db);
  EXPECT_FALSE(db.file->damaged());
}

// Another program rewriting the file in place (not by rename, as `index` does): the
// first read of a section after the change finds it by its hash.
TEST(DatabaseTest, AFileChangedInPlaceWhileMappedIsAnErrorNotACrash) {
  testing::TempDir dir;
  write_database(make_database(9), dir / "a.s2m");
  const std::string bytes = slurp(dir / "a.s2m");
  const Database db = open_database(dir / "a.s2m", Sections::kIndex);
  {
    std::string other = bytes;
    for (const Placed& p : section_table(bytes))
      for (size_t i = 0; i < p.size; ++i) other[p.offset + i] = static_cast<char>(0x7f);
    std::fstream f(dir / "a.s2m", std::ios::in | std::ios::out | std::ios::binary);
    f.write(other.data(), static_cast<std::streamsize>(other.size()));
  }
  EXPECT_THROW(db.snapshots.positions[0], InputError);
  EXPECT_THROW(db.motion.rotations[0], InputError);
}

TEST(DatabaseTest, RefusesEarlierVersionsNamingThem) {
  testing::TempDir dir;
  write_database(make_database(1), dir / "a.s2m");
  for (char v : {1, 2}) {
    std::string bytes = slurp(dir / "a.s2m");
    bytes[8] = v;
    testing::write_text(dir / "old.s2m", bytes);
    const std::string err = read_error(dir / "old.s2m");
    EXPECT_NE(err.find("unsupported database version " + std::to_string(v) + " (this program reads version 3)"),
              std::string::npos)
        << err;
    EXPECT_NE(err.find("rebuild it"), std::string::npos) << err;
  }
}

// Version 3 stores neither a snapshot's clip nor its time: both are derived from the
// clip table, and a database whose arrays say otherwise is not written (it would come
// back different).
TEST(DatabaseTest, TheClipAndTimeOfASnapshotAreDerivedAndCheckedBeforeWriting) {
  testing::TempDir dir;
  Database db = make_database(2);
  db.snapshots.time[3] += 0.5f;
  try {
    write_database(db, dir / "a.s2m");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("snapshot 3 has time"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "a.s2m"));
  db = make_database(2);
  db.snapshots.clip[2] = 0;  // snapshot 2 lies in clip 1's range
  EXPECT_THROW(write_database(db, dir / "a.s2m"), InputError);
  db = make_database(2);
  write_database(db, dir / "a.s2m");
  // The SIDX section is the frames alone: 4 bytes a snapshot; SPOS 120.
  for (const SectionSize& s : section_sizes(db)) {
    if (s.tag == "SIDX") {
      EXPECT_EQ(s.bytes, db.snapshots.size() * 4);
    }
    if (s.tag == "SPOS") {
      EXPECT_EQ(s.bytes, db.snapshots.size() * 120);
    }
  }
  const Database back = read_database(dir / "a.s2m");
  EXPECT_EQ(back.snapshots.clip, db.snapshots.clip);
  EXPECT_EQ(back.snapshots.time, db.snapshots.time);
}

// Positions are stored in steps of kPositionStep from the pelvis: within half a step of
// the pose given, and a joint beyond kPositionReach is refused, not wrapped.
TEST(DatabaseTest, StoredPositionsAreWithinHalfAStepAndOutOfReachIsRefused) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  SnapshotDb s;
  double worst = 0;
  for (int n = 0; n < 200; ++n) {
    std::array<glm::vec3, kJoints> world;
    const glm::vec3 root(3 * u(rng), 1 + u(rng), 100 * u(rng));  // far from the origin: only the difference is stored
    for (int j = 0; j < kJoints; ++j)
      world[j] = root + (j == kPelvis ? glm::vec3(0) : glm::vec3(u(rng), u(rng), u(rng)));
    ASSERT_TRUE(s.add(0, n, 0.0f, world));
    for (int j = 0; j < kJoints; ++j)
      for (int a = 0; a < 3; ++a)
        worst = std::max<double>(worst, std::abs(s.joint(static_cast<size_t>(n), j)[a] - (world[j][a] - root[a])));
  }
  // Half a step, plus float rounding of the differences of coordinates near 100 m.
  EXPECT_LE(worst, 0.5 * kPositionStep + 1e-5);
  EXPECT_GT(worst, 0.25 * kPositionStep);  // the positions really are quantised
  std::array<glm::vec3, kJoints> far{};
  far[kHead] = glm::vec3(0, 4.5f, 0);
  int joint = -1;
  EXPECT_FALSE(s.add(0, 0, 0.0f, far, &joint));
  EXPECT_EQ(joint, kHead);
  EXPECT_EQ(s.size(), 200u);
  far[kHead] = glm::vec3(0, NAN, 0);
  EXPECT_FALSE(s.add(0, 0, 0.0f, far, &joint));
}

TEST(DatabaseTest, ValidateNamesInconsistentArrays) {
  Database db = make_database(4);
  db.snapshots.frame[1] = 99;
  try {
    validate(db, "x.s2m");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("snapshot 1 names frame 99 of clip clip_0"), std::string::npos) << e.what();
  }
  Database db2 = make_database(4);
  db2.motion.rotations.pop_back();
  EXPECT_THROW(validate(db2, "x.s2m"), InputError);
}

TEST(DatabaseTest, UnwritableFolderGivesAMessage) {
  EXPECT_THROW(write_database(make_database(5), "/nonexistent-folder/a.s2m"), InputError);
}

}  // namespace
}  // namespace s2m::core
