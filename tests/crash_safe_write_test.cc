// `index` killed (SIGKILL) at random points while it writes over an existing database:
// the file at the path is always one whole database, the old one or the new one, and
// reads back; never a half file. The kills land both anywhere in the run and inside the
// write itself (from the moment the temporary file appears until it is renamed).

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "core/database.h"
#include "tests/test_util.h"

extern char** environ;

namespace s2m::testing {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// `sketch2mocap index SOURCE -o DB -q -j 1`, output discarded.
pid_t spawn_index(const fs::path& source, const fs::path& db) {
  std::vector<std::string> args = {S2M_APP, "index", source.string(), "-o", db.string(), "-q", "-j", "1"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, S2M_APP, &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

// What one kill found.
struct Killed {
  bool saw_temporary = false;  // the kill came after the write had started
  bool exited = false;         // the run ended before the kill
};

// Starts `index`, waits until the write starts when `in_write` (else until `delay`
// after the start), waits `delay` more in the first case, and kills it.
Killed run_and_kill(const fs::path& source, const fs::path& db, bool in_write, std::chrono::microseconds delay) {
  Killed k;
  const pid_t pid = spawn_index(source, db);
  EXPECT_GT(pid, 0);
  if (pid <= 0) return k;
  const fs::path temporary = db.string() + ".tmp-" + std::to_string(pid);
  int status = 0;
  if (in_write) {
    // Bounded: the whole run takes a few seconds.
    for (auto deadline = Clock::now() + std::chrono::seconds(120); Clock::now() < deadline;) {
      std::error_code ec;
      if (fs::exists(temporary, ec)) {
        k.saw_temporary = true;
        break;
      }
      if (waitpid(pid, &status, WNOHANG) == pid) {
        k.exited = true;
        return k;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(20));
    }
  }
  std::this_thread::sleep_for(delay);
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  k.exited = WIFEXITED(status);
  return k;
}

TEST(CrashSafeWriteTest, KilledIndexLeavesTheOldOrTheNewDatabaseWhole) {
  TempDir dir;
  // The new database: the sample three times over (24 clips, a few MB to write); the old
  // one: two clips. Both made by uninterrupted runs first.
  const fs::path sample = source_dir() / "data" / "sample";
  for (int copy = 0; copy < 3; ++copy) {
    const fs::path d = dir / "big" / ("copy" + std::to_string(copy));
    fs::create_directories(d);
    for (const auto& e : fs::directory_iterator(sample))
      if (e.path().extension() != ".txt") {
        const std::string name = e.path().extension() == ".amc"
                                     ? e.path().stem().string() + "_" + std::to_string(copy) + ".amc"
                                     : e.path().filename().string();
        fs::copy_file(e.path(), d / name);
      }
  }
  fs::create_directories(dir / "small");
  for (const char* f : {"sample.asf", "walk.amc", "run.amc"}) fs::copy_file(sample / f, dir / "small" / f);

  const fs::path db = dir / "db.s2m", fresh = dir / "fresh.s2m";
  auto index = [&](const fs::path& source, const fs::path& out) {
    const CommandResult r = run_app("index '" + source.string() + "' -o '" + out.string() + "' -q -j 1");
    ASSERT_EQ(r.exit_code, 0) << r.output;
  };
  index(dir / "big", fresh);
  index(dir / "small", dir / "old.s2m");
  const std::string new_bytes = bytes_of(fresh), old_bytes = bytes_of(dir / "old.s2m");
  ASSERT_NE(new_bytes, old_bytes);
  const size_t new_clips = core::read_database(fresh).motion.clips.size();
  const size_t old_clips = core::read_database(dir / "old.s2m").motion.clips.size();
  EXPECT_EQ(new_clips, 24u);
  EXPECT_EQ(old_clips, 2u);

  const unsigned seed =
      std::getenv("S2M_TEST_SEED") ? static_cast<unsigned>(std::atoi(std::getenv("S2M_TEST_SEED"))) : 20261215u;
  std::printf("seed %u (S2M_TEST_SEED)\n", seed);
  std::mt19937 rng(seed);
  // How long the write takes here: from the temporary's appearance to its rename. The
  // fastest of three runs, since polling under load only ever makes it look longer (a
  // CI run measured 36 ms and then saw 14 of 16 kills land after the rename).
  int write_us = 0;
  for (int run = 0; run < 3; ++run) {
    fs::copy_file(dir / "old.s2m", db, fs::copy_options::overwrite_existing);
    const pid_t pid = spawn_index(dir / "big", db);
    ASSERT_GT(pid, 0);
    const fs::path temporary = db.string() + ".tmp-" + std::to_string(pid);
    std::error_code ec;
    Clock::time_point appeared{};
    int status = 0, took_us = 0;
    while (waitpid(pid, &status, WNOHANG) == 0) {
      const bool there = fs::exists(temporary, ec);
      if (there && appeared == Clock::time_point{}) appeared = Clock::now();
      if (!there && appeared != Clock::time_point{}) {
        took_us =
            static_cast<int>(std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - appeared).count());
        break;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(20));
    }
    waitpid(pid, &status, 0);
    ASSERT_EQ(bytes_of(db), new_bytes);
    if (took_us > 0 && (write_us == 0 || took_us < write_us)) write_us = took_us;
  }
  std::printf("the write took %d us\n", write_us);
  // Kills anywhere in the first two seconds, and inside the write: half of those in its
  // first eighth, so that some land before the rename however the write's speed varies.
  std::uniform_int_distribution<int> anywhere_us(0, 2'000'000), in_write_us(0, std::max(write_us, 100)),
      early_in_write_us(0, std::max(write_us / 8, 10));
  int in_write_kills = 0, mid_write = 0, old_kept = 0, new_found = 0;
  for (int i = 0; i < 24; ++i) {
    fs::copy_file(dir / "old.s2m", db, fs::copy_options::overwrite_existing);
    const bool in_write = i % 3 != 0;
    const auto delay = std::chrono::microseconds(!in_write    ? anywhere_us(rng)
                                                 : i % 3 == 1 ? early_in_write_us(rng)
                                                              : in_write_us(rng));
    const Killed k = run_and_kill(dir / "big", db, in_write, delay);
    SCOPED_TRACE("kill " + std::to_string(i) + (in_write ? " in the write" : " anywhere") + ", " +
                 std::to_string(delay.count()) + " us");
    in_write_kills += k.saw_temporary && !k.exited;
    const std::string now = bytes_of(db);
    mid_write += k.saw_temporary && !k.exited && now == old_bytes;
    ASSERT_TRUE(now == old_bytes || now == new_bytes)
        << "the database is neither the old nor the new one (" << now.size() << " bytes; old " << old_bytes.size()
        << ", new " << new_bytes.size() << ")";
    const core::Database read = core::read_database(db);
    EXPECT_EQ(read.motion.clips.size(), now == old_bytes ? old_clips : new_clips);
    (now == old_bytes ? old_kept : new_found)++;
  }
  std::printf(
      "%d kills after the write started, %d of them before its rename; %d left the old database, %d the new one\n",
      in_write_kills, mid_write, old_kept, new_found);
  // The test must have hit the write itself, not only the reading before it.
  EXPECT_GE(mid_write, 3);
  // A killed run's half-written temporary stays until the next write of that path
  // completes, which removes it: one more kill as soon as the temporary appears.
  auto temporaries = [&] {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir.path()))
      n += e.path().filename().string().rfind("db.s2m.tmp-", 0) == 0;
    return n;
  };
  // Under load the poll can miss a write of a few milliseconds altogether (the run then
  // ends whole): up to ten tries for one kill inside it.
  bool killed_in_write = false;
  for (int attempt = 0; attempt < 10 && !killed_in_write; ++attempt) {
    fs::copy_file(dir / "old.s2m", db, fs::copy_options::overwrite_existing);
    const Killed last = run_and_kill(dir / "big", db, true, std::chrono::microseconds(0));
    killed_in_write = last.saw_temporary && !last.exited && bytes_of(db) == old_bytes;
  }
  ASSERT_TRUE(killed_in_write) << "no kill of ten landed between the temporary's appearance and its rename";
  EXPECT_GE(temporaries(), 1);
  index(dir / "big", db);
  EXPECT_EQ(bytes_of(db), new_bytes);
  EXPECT_EQ(temporaries(), 0);
}

}  // namespace
}  // namespace s2m::testing
