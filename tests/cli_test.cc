// Every command once on tiny data and once on bad input that must fail cleanly.

#include <gtest/gtest.h>

#include <fstream>

#include "tests/test_util.h"

namespace s2m::testing {
namespace {

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// The sample database, built once for the tests that need one.
const std::filesystem::path& sample_db() {
  static TempDir dir;
  static const std::filesystem::path db = [] {
    const std::filesystem::path p = dir / "sample.s2m";
    const CommandResult r = run_app("index " + q(source_dir() / "data" / "sample") + " -o " + q(p) + " -q");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return p;
  }();
  return db;
}

TEST(CliTest, IndexAndInfoOnTheSample) {
  const CommandResult info = run_app("info " + q(sample_db()) + " --clips");
  ASSERT_EQ(info.exit_code, 0) << info.output;
  EXPECT_NE(info.output.find("clips       8"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("walk forward"), std::string::npos) << info.output;
  const CommandResult json = run_app("info " + q(sample_db()) + " --json");
  ASSERT_EQ(json.exit_code, 0);
  EXPECT_NE(json.output.find("\"snapshot_count\""), std::string::npos);
}

TEST(CliTest, IndexReportsRejectedFilesAndHonoursStrict) {
  TempDir dir;
  std::filesystem::copy(source_dir() / "data" / "sample", dir / "c");
  write_text(dir / "c" / "broken.amc", ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 zero 0 0 0\n");
  const CommandResult r = run_app("index " + q(dir / "c") + " -o " + q(dir / "out.s2m") + " -q");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("rejected " + (dir / "c" / "broken.amc").string() + ":4:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("indexed 8 clips"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("rejected 1 files"), std::string::npos) << r.output;
  const CommandResult strict = run_app("index " + q(dir / "c") + " -o " + q(dir / "strict.s2m") + " -q --strict");
  EXPECT_EQ(strict.exit_code, 1) << strict.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "strict.s2m"));
}

TEST(CliTest, IndexFailsWhenNothingCanBeIndexed) {
  TempDir dir;
  write_text(dir / "x.bvh", "HIERARCHY\nROOT\n");
  const CommandResult r = run_app("index " + q(dir / "x.bvh") + " " + q(dir / "missing") + " -o " + q(dir / "o.s2m"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("nothing could be indexed"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("no such file or folder"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "o.s2m"));
}

TEST(CliTest, InfoRejectsACorruptedDatabase) {
  TempDir dir;
  std::ifstream in(sample_db(), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  bytes[bytes.size() / 2] ^= 0x40;
  write_text(dir / "bad.s2m", bytes);
  const CommandResult r = run_app("info " + q(dir / "bad.s2m"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("bad.s2m: corrupted: checksum of section"), std::string::npos) << r.output;
}

TEST(CliTest, QueryFindsTheSampleWalk) {
  const CommandResult r =
      run_app("query " + q(sample_db()) + " " + q(source_dir() / "data" / "sketches" / "walk.json") + " --backend cpu");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("     1  walk "), std::string::npos) << r.output;
  const CommandResult json = run_app("query " + q(sample_db()) + " " +
                                     q(source_dir() / "data" / "sketches" / "wave.json") + " --backend cpu --json -k 3");
  ASSERT_EQ(json.exit_code, 0) << json.output;
  EXPECT_NE(json.output.find("\"clip\": \"wave\""), std::string::npos) << json.output;
}

TEST(CliTest, QueryRejectsABadSketch) {
  TempDir dir;
  write_text(dir / "bad.json", R"({"poses": [{"strokes": [{"part": "tail", "points": [[0,0],[1,1]]}]}]})");
  const CommandResult r = run_app("query " + q(sample_db()) + " " + q(dir / "bad.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("poses[0].strokes[0]: unknown part \"tail\""), std::string::npos) << r.output;
}

TEST(CliTest, WithoutAVulkanDeviceAutoFallsBackAndVulkanFails) {
  // A loader pointed at no driver sees no device.
  const std::string env = "VK_ICD_FILENAMES=/nonexistent.json VK_DRIVER_FILES=/nonexistent.json ";
  const std::string args = "query " + q(sample_db()) + " " + q(source_dir() / "data" / "sketches" / "walk.json");
  const CommandResult vk = run_app_env(env, args + " --backend vulkan");
  EXPECT_EQ(vk.exit_code, 1) << vk.output;
  EXPECT_NE(vk.output.find("error: "), std::string::npos) << vk.output;
  const CommandResult automatic = run_app_env(env, args + " --backend auto");
  EXPECT_EQ(automatic.exit_code, 0) << automatic.output;
  EXPECT_NE(automatic.output.find("using the CPU backend"), std::string::npos) << automatic.output;
  EXPECT_NE(automatic.output.find("     1  walk "), std::string::npos) << automatic.output;
}

TEST(CliTest, EvalRunsOnTheSample) {
  const CommandResult r = run_app("eval " + q(sample_db()) + " --queries 20 --jitter 0.01 --backend cpu --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"median_pose_error_deg\""), std::string::npos) << r.output;
  const CommandResult bad = run_app("eval " + q(sample_db()) + " --jitter 2");
  EXPECT_NE(bad.exit_code, 0);
  const CommandResult missing = run_app("eval /nonexistent.s2m");
  EXPECT_NE(missing.exit_code, 0);
}

TEST(CliTest, HelpExplainsEveryCommand) {
  for (const char* cmd : {"index", "info", "query", "eval"}) {
    const CommandResult r = run_app(std::string(cmd) + " --help");
    EXPECT_EQ(r.exit_code, 0) << cmd;
    EXPECT_NE(r.output.find("Options:"), std::string::npos) << cmd << ": " << r.output;
  }
}

}  // namespace
}  // namespace s2m::testing
