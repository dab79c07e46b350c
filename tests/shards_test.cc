// Several database files searched as one collection (`query DB1 DB2 ... SKETCH`): the
// merge of their answers equals the answer of one database holding them all.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>

#include "tests/test_util.h"

namespace s2m::testing {
namespace {

using nlohmann::json;

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// data/sample split in two files, and whole in a third.
struct Split {
  TempDir dir;
  std::filesystem::path a, b, all;
  Split() : a(dir / "a.s2m"), b(dir / "b.s2m"), all(dir / "all.s2m") {
    const std::filesystem::path s = source_dir() / "data" / "sample";
    auto files = [&](std::initializer_list<const char*> names) {
      std::string out;
      for (const char* n : names) out += " " + q(s / n);
      return out;
    };
    for (const auto& [path, list] : {std::pair{a, files({"walk.amc", "run.amc", "jump.amc", "kick.amc"})},
                                     std::pair{b, files({"punch.amc", "sit.amc", "squat.amc", "wave.amc"})},
                                     std::pair{all, " " + q(s)}}) {
      const CommandResult r = run_app("index" + list + " -o " + q(path) + " -q");
      EXPECT_EQ(r.exit_code, 0) << r.output;
    }
  }
};

const Split& split() {
  static const Split s;
  return s;
}

json query_json(const std::string& databases, const std::string& sketch, const std::string& flags) {
  const CommandResult r =
      run_app("query " + databases + " " + q(source_dir() / "data" / "sketches" / sketch) + " --json " + flags + " 2>/dev/null");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return json::parse(r.output, nullptr, false);
}

// The same clips, in the same order, with the same scores; each result from the file
// that holds its clip.
void expect_same_results(const json& merged, const json& whole, const std::string& what) {
  ASSERT_TRUE(merged.is_array() && whole.is_array()) << what;
  ASSERT_EQ(merged.size(), whole.size()) << what;
  ASSERT_FALSE(whole.empty()) << what;
  const std::set<std::string> in_a = {"walk", "run", "jump", "kick"};
  for (size_t i = 0; i < whole.size(); ++i) {
    const std::string clip = whole[i]["clip"].get<std::string>();
    EXPECT_EQ(merged[i]["clip"], clip) << what << " rank " << i + 1;
    EXPECT_NEAR(merged[i]["score"].get<double>(), whole[i]["score"].get<double>(), 1e-6) << what << " rank " << i + 1;
    EXPECT_EQ(merged[i]["rank"], i + 1) << what;
    if (whole[i].contains("frame")) {
      EXPECT_EQ(merged[i]["frame"], whole[i]["frame"]) << what << " rank " << i + 1;
    }
    EXPECT_EQ(merged[i]["database_index"].get<int>(), in_a.count(clip) ? 0 : 1) << what << " " << clip;
    EXPECT_EQ(merged[i]["database"].get<std::string>(), (in_a.count(clip) ? split().a : split().b).string()) << what;
  }
}

TEST(ShardsTest, OnePoseMergedEqualsOneDatabase) {
  const std::string ab = q(split().a) + " " + q(split().b);
  for (const std::string flags : {"--top 5", "--top 3 --all-snapshots", "--top 8"}) {
    const json merged = query_json(ab, "walk.json", flags);
    const json whole = query_json(q(split().all), "walk.json", flags);
    ASSERT_TRUE(merged.contains("poses")) << merged.dump();
    expect_same_results(merged["poses"][0]["results"], whole["poses"][0]["results"], "walk.json " + flags);
    EXPECT_EQ(merged["databases"].size(), 2u);
  }
}

// Several key poses and a curve: the combined ranking (Equations 3.5, 3.6), with the
// curve read from the motion sections, which a query maps and checks only then.
TEST(ShardsTest, CombinedRankingMergedEqualsOneDatabase) {
  const std::string ab = q(split().a) + " " + q(split().b);
  for (const std::string sketch : {"two_poses.json", "walk_with_hand_curve.json"}) {
    const json merged = query_json(ab, sketch, "--top 6");
    const json whole = query_json(q(split().all), sketch, "--top 6");
    ASSERT_TRUE(merged.contains("results")) << merged.dump();
    expect_same_results(merged["results"], whole["results"], sketch);
    for (size_t p = 0; p < whole["poses"].size(); ++p)
      expect_same_results(merged["poses"][p]["results"], whole["poses"][p]["results"], sketch + " pose list");
  }
}

// The table names each result's file by its number, since two files may hold clips of
// the same name; the same file twice shows every clip twice, once from each.
TEST(ShardsTest, TableNumbersTheFilesAndTheSameFileTwiceIsTwoCollections) {
  const CommandResult r =
      run_app("query " + q(split().a) + " " + q(split().a) + " " + q(source_dir() / "data/sketches/walk.json") + " --top 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0:walk"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1:walk"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("8 clips"), std::string::npos) << r.output;
}

TEST(ShardsTest, AMissingOrDamagedFileAmongSeveralIsNamed) {
  TempDir dir;
  const CommandResult missing = run_app("query " + q(split().a) + " " + q(dir / "none.s2m") + " " +
                                        q(source_dir() / "data/sketches/walk.json"));
  EXPECT_EQ(missing.exit_code, 1) << missing.output;
  EXPECT_NE(missing.output.find("none.s2m"), std::string::npos) << missing.output;
  write_text(dir / "bad.s2m", "S2MOCAP");
  const CommandResult bad =
      run_app("query " + q(dir / "bad.s2m") + " " + q(split().b) + " " + q(source_dir() / "data/sketches/walk.json"));
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("bad.s2m"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace s2m::testing
