// Every command once on tiny data and once on bad input that must fail cleanly.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <fstream>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace s2m::testing {
namespace {

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

const std::filesystem::path& sample_db() { return sample_database_file(); }

TEST(CliTest, IndexAndInfoOnTheSample) {
  const CommandResult info = run_app("info " + q(sample_db()) + " --clips");
  ASSERT_EQ(info.exit_code, 0) << info.output;
  EXPECT_NE(info.output.find("clips       8"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("walk forward"), std::string::npos) << info.output;
  const CommandResult json = run_app("info " + q(sample_db()) + " --json");
  ASSERT_EQ(json.exit_code, 0);
  EXPECT_NE(json.output.find("\"snapshot_count\""), std::string::npos);
}

// --explain names, for every clip, the source point of each standard joint and why.
TEST(CliTest, IndexExplainsWhichSourcePointBecameEachJoint) {
  TempDir dir;
  const CommandResult r =
      run_app("index " + q(source_dir() / "data" / "sample") + " -o " + q(dir / "s.s2m") + " -q --explain");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("clip walk ("), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("pelvis            <- root (builtin map cmu-asf)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("right_hand        <- rwrist (builtin map cmu-asf)"), std::string::npos) << r.output;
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

// info reads the clip table and the snapshot index only: a flipped byte in the clip
// table (META, the first section, at 4096) fails it; one in the rotations (the middle of
// the file) does not, and fails the commands that read them, and info --check.
TEST(CliTest, InfoRejectsACorruptedDatabase) {
  TempDir dir;
  std::ifstream in(sample_db(), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string meta = bytes, rots = bytes;
  meta[4096 + 10] ^= 0x40;
  rots[bytes.size() / 2] ^= 0x40;
  write_text(dir / "bad.s2m", meta);
  write_text(dir / "rots.s2m", rots);
  const CommandResult r = run_app("info " + q(dir / "bad.s2m"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("bad.s2m: corrupted: checksum of section META"), std::string::npos) << r.output;
  EXPECT_EQ(run_app("info " + q(dir / "rots.s2m")).exit_code, 0);
  // --check reads every section: the flipped rotation is found there too.
  const CommandResult checked = run_app("info " + q(dir / "rots.s2m") + " --check");
  EXPECT_EQ(checked.exit_code, 1) << checked.output;
  EXPECT_NE(checked.output.find("rots.s2m: corrupted: checksum of section ROTS"), std::string::npos) << checked.output;
  const CommandResult good = run_app("info " + q(sample_db()) + " --check");
  EXPECT_EQ(good.exit_code, 0) << good.output;
  EXPECT_NE(good.output.find("every section's hash and every value"), std::string::npos) << good.output;
  const CommandResult b = run_app("blend " + q(dir / "rots.s2m") + " --clip walk:0-1 -o " + q(dir / "w.bvh"));
  EXPECT_EQ(b.exit_code, 1) << b.output;
  EXPECT_NE(b.output.find("rots.s2m: corrupted: checksum of section ROTS"), std::string::npos) << b.output;
}

TEST(CliTest, QueryFindsTheSampleWalk) {
  const CommandResult r =
      run_app("query " + q(sample_db()) + " " + q(source_dir() / "data" / "sketches" / "walk.json") + " --backend cpu");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("     1  walk "), std::string::npos) << r.output;
  const CommandResult json =
      run_app("query " + q(sample_db()) + " " + q(source_dir() / "data" / "sketches" / "wave.json") +
              " --backend cpu --json -k 3");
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

// Every command that prints JSON, with its common flag combinations and the default
// backend (auto: a note about the device is dropped under --json, never called empty),
// prints only JSON that parses: `eval --json` once died of a bad_function_call here.
TEST(CliTest, EveryJsonOutputParsesOnTheSample) {
  const std::string db = q(sample_db());
  const std::string walk = q(source_dir() / "data" / "sketches" / "walk.json");
  const std::string two = q(source_dir() / "data" / "sketches" / "two_poses.json");
  const std::string curve = q(source_dir() / "data" / "sketches" / "walk_with_hand_curve.json");
  const std::vector<std::string> commands = {
      "info " + db + " --json",
      "info " + db + " --json --check",
      "query " + db + " " + walk + " --json",
      "query " + db + " " + walk + " --json --top 3 --vary-actions 4",
      "query " + db + " " + walk + " --json --backend cpu --cost angle",
      "query " + db + " " + two + " --json",
      "query " + db + " " + curve + " --json",
      "query " + db + " " + db + " " + walk + " --json",
      "eval " + db + " --json --queries 5",
      "eval " + db + " --json --queries 5 --cost both",
      "eval " + db + " --json --queries 4 --leave-out each",
      "eval " + db + " --json --queries 4 --leave-out each --input strokes --poses random,characteristic",
      "eval " + db + " --json --queries 4 --leave-out each --vary-actions 4",
      "eval " + db + " --json --queries 5 --with-curve right_hand",
  };
  for (const std::string& c : commands) {
    SCOPED_TRACE(c);
    const CommandResult r = run_app(c);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    nlohmann::json j;
    EXPECT_NO_THROW(j = nlohmann::json::parse(r.output)) << r.output.substr(0, 2000);
    EXPECT_TRUE(j.is_object() || j.is_array()) << r.output.substr(0, 2000);
  }
}

TEST(CliTest, EvalLeavesSubjectsOutAndDrawsStrokes) {
  const CommandResult r = run_app("eval " + q(sample_db()) +
                                  " --queries 4 --leave-out each --input strokes --wobble 0.01,0.03 --distort 0.2"
                                  " --drop head --poses random,characteristic --cost points --iterations 3"
                                  " --backend cpu --seed 9 --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["seed"], 9);
  EXPECT_EQ(j["protocol"], "leave-out");
  EXPECT_EQ(j["stroke_model"]["drop"], nlohmann::json::array({"head"}));
  ASSERT_EQ(j["rows"].size(), 4u);  // two pose kinds x two wobble levels
  for (const auto& row : j["rows"]) {
    EXPECT_TRUE(row["success"].is_null()) << "the own clip is not searched";
    EXPECT_LE(row["floor"]["median_deg"].get<double>(), row["top1"]["median_deg"].get<double>());
    EXPECT_TRUE(row["action"].contains("per_label"));
  }
  EXPECT_EQ(j["rows"][2]["poses"], "characteristic");
  const CommandResult table = run_app("eval " + q(sample_db()) +
                                      " --queries 3 --leave-out walk,run --cost points --iterations 3 --backend cpu");
  ASSERT_EQ(table.exit_code, 0) << table.output;
  EXPECT_NE(table.output.find("seed 1"), std::string::npos) << table.output;
  EXPECT_NE(table.output.find("floor"), std::string::npos) << table.output;
  EXPECT_NE(table.output.find("action retrieval"), std::string::npos) << table.output;
}

TEST(CliTest, EvalRefusesBadProtocolFlags) {
  const std::string db = q(sample_db()) + " --queries 2 --backend cpu";
  const CommandResult unknown = run_app("eval " + db + " --leave-out walk,118");
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_NE(unknown.output.find("\"118\""), std::string::npos) << unknown.output;
  EXPECT_NE(unknown.output.find("jump, kick, punch, run, sit, squat, walk, wave"), std::string::npos) << unknown.output;
  const std::pair<const char*, const char*> bad[] = {
      {" --leave-out each,walk", "stands alone"},
      {" --subject-of '^(.*)$'", "give --leave-out too"},
      {" --input strokes --drop spine", "the spine is always drawn"},
      {" --input strokes --drop tail", "--drop tail: not a part"},
      {" --wobble 0.02", "--wobble applies to --input strokes"},
      {" --input strokes --jitter 0.02", "--jitter applies to --input joints"},
      {" --leave-out each --subject-of '^[a-z]+'", "no capture group"},
      {" --with-curve left_foot --leave-out walk", "cannot be combined"},
  };
  for (const auto& [flags, message] : bad) {
    const CommandResult r = run_app("eval " + db + flags);
    EXPECT_EQ(r.exit_code, 1) << flags << ": " << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << flags << ": " << r.output;
  }
  EXPECT_NE(run_app("eval " + db + " --poses sometimes").exit_code, 0);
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
