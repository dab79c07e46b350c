#pragma once
// Helpers shared by the tests: where the shared CMU corpus is, temporary folders,
// and running the command-line program.

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "core/database.h"

namespace s2m::testing {

// ../shared/mocap, or an empty path when it is absent (tests then GTEST_SKIP()).
std::filesystem::path shared_mocap();

// The repository root (for data/sample and data/sketches).
std::filesystem::path source_dir();

// A fresh, empty folder under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// data/sample indexed in-process once, with its descriptions (eight clips, each its own subject).
const core::Database& sample_database();

// data/sample indexed by the program (`sketch2mocap index`) into a temporary file, once
// per test process: the database the command-line and server tests run on.
const std::filesystem::path& sample_database_file();

// Writes `text` to `path` byte for byte.
void write_text(const std::filesystem::path& path, const std::string& text);

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};
// Runs the sketch2mocap binary with the given arguments (a shell-quoted string).
CommandResult run_app(const std::string& args);
// The same with environment assignments ("NAME=value ...") in front.
CommandResult run_app_env(const std::string& env, const std::string& args);
// The shared libraries the sketch2mocap binary names as NEEDED (`readelf -d`), one
// "[libname.so.N]" a line; adds a test failure and returns "" when readelf fails.
std::string needed_libraries();

// Runs Blender's Python `script` (written into `dir`) with `args`, headless; the JSON the
// script prints on a line after "S2M_BLENDER ", or null (and a test failure) when Blender
// fails or prints none.
nlohmann::json run_blender(const TempDir& dir, const std::string& script, const std::string& args);
// Whether `blender` is on the PATH; when it is not and S2M_REQUIRE_BLENDER is set (CI), a
// test failure saying so (the caller then skips).
bool blender_on_path();

}  // namespace s2m::testing

#define S2M_REQUIRE_SHARED_MOCAP()                                                                   \
  do {                                                                                               \
    if (::s2m::testing::shared_mocap().empty())                                                      \
      GTEST_SKIP() << "skipped: the CMU corpus ../shared/mocap is not there (set S2M_SHARED_MOCAP)"; \
  } while (0)
