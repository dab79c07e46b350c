// Database files: round trip, and every kind of damage a reader must name.

#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "core/database.h"
#include "core/error.h"
#include "tests/test_util.h"

namespace s2m::core {
namespace {

Database make_database(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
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
      db.snapshots.time.push_back(s * 3 / 120.0f);
      for (int k = 0; k < kJoints * 3; ++k) db.snapshots.positions.push_back(u(rng));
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

TEST(DatabaseTest, RejectsAFlippedByteInAnySection) {
  testing::TempDir dir;
  write_database(make_database(3), dir / "a.s2m");
  const std::string bytes = slurp(dir / "a.s2m");
  std::mt19937 rng(3);
  // Past the header and the section table (16 + 7 * 24 bytes).
  std::uniform_int_distribution<size_t> pos(16 + 7 * 24, bytes.size() - 1);
  for (int trial = 0; trial < 40; ++trial) {
    std::string bad = bytes;
    const size_t at = pos(rng);
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    testing::write_text(dir / "f.s2m", bad);
    const std::string err = read_error(dir / "f.s2m");
    EXPECT_NE(err.find("checksum of section"), std::string::npos) << "byte " << at << ": " << err;
  }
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
