#include "tests/test_util.h"

#include <gtest/gtest.h>

#include "indexer/collection.h"

#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace s2m::testing {

std::filesystem::path shared_mocap() {
  std::filesystem::path p = S2M_SHARED_MOCAP;
  if (const char* env = std::getenv("S2M_SHARED_MOCAP")) p = env;
  std::error_code ec;
  if (std::filesystem::is_directory(p / "cmu", ec)) return std::filesystem::weakly_canonical(p);
  return {};
}

std::filesystem::path source_dir() { return S2M_SOURCE_DIR; }

TempDir::TempDir() {
  std::random_device rd;
  path_ =
      std::filesystem::temp_directory_path() / ("s2m-test-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

CommandResult run_app(const std::string& args) { return run_app_env("", args); }

CommandResult run_app_env(const std::string& env, const std::string& args) {
  CommandResult r;
  const std::string cmd = env + "'" + S2M_APP + "' " + args + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.output.append(buf.data(), n);
  const int status = ::pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string needed_libraries() {
  FILE* pipe = ::popen(("readelf -d '" + std::string(S2M_APP) + "' 2>&1").c_str(), "r");
  if (!pipe) {
    ADD_FAILURE() << "cannot run readelf";
    return "";
  }
  std::string dynamic;
  std::array<char, 4096> buf;
  for (size_t n; (n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0;) dynamic.append(buf.data(), n);
  if (::pclose(pipe) != 0) {
    ADD_FAILURE() << "readelf -d failed: " << dynamic;
    return "";
  }
  std::string needed;
  std::istringstream lines(dynamic);
  for (std::string line; std::getline(lines, line);)
    if (line.find("(NEEDED)") != std::string::npos) needed += line.substr(line.find('[')) + "\n";
  EXPECT_FALSE(needed.empty()) << dynamic;
  return needed;
}

const std::filesystem::path& sample_database_file() {
  static TempDir dir;
  static const std::filesystem::path db = [] {
    const std::filesystem::path p = dir / "sample.s2m";
    const CommandResult r =
        run_app("index '" + (source_dir() / "data" / "sample").string() + "' -o '" + p.string() + "' -q");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return p;
  }();
  return db;
}

const core::Database& sample_database() {
  static const core::Database db = [] {
    indexer::IndexOptions opt;
    opt.jobs = 2;
    opt.descriptions = indexer::read_descriptions(source_dir() / "data" / "sample" / "descriptions.txt");
    std::vector<indexer::Rejected> rejected;
    const auto files = indexer::find_motion_files({source_dir() / "data" / "sample"}, opt, rejected);
    indexer::IndexResult r = indexer::index_files(files, opt, {});
    EXPECT_TRUE(r.rejected.empty());
    return std::move(r.database);
  }();
  return db;
}

nlohmann::json run_blender(const TempDir& dir, const std::string& script, const std::string& args) {
  write_text(dir / "script.py", script);
  const std::string cmd = "blender --background --factory-startup --python-exit-code 1 --python '" +
                          (dir / "script.py").string() + "' -- " + args + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (!pipe) return nullptr;
  std::string output;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) output.append(buf, n);
  const int rc = ::pclose(pipe);
  const size_t at = output.find("S2M_BLENDER ");
  if (rc != 0 || at == std::string::npos) {
    ADD_FAILURE() << "blender failed:\n" << output;
    return nullptr;
  }
  return nlohmann::json::parse(output.substr(at + 12, output.find('\n', at) - at - 12));
}

bool blender_on_path() {
  if (std::system("command -v blender >/dev/null 2>&1") == 0) return true;
  if (std::getenv("S2M_REQUIRE_BLENDER"))
    ADD_FAILURE() << "blender is not on PATH (scripts/install-deps.sh installs it)";
  return false;
}

}  // namespace s2m::testing
