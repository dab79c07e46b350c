// Several database files searched as one collection (engine/search/collection.h:
// `query DB1 DB2 ... SKETCH`, `serve DB1 DB2 ...`): the answer equals, field for field,
// the answer of one database holding them all.

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "core/database.h"
#include "engine/rank/consensus.h"
#include "engine/search/collection.h"
#include "eval/eval.h"
#include "tests/server_process.h"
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
    for (const auto& [path, list] :
         {std::pair{a, files({"walk.amc", "run.amc", "jump.amc", "kick.amc"})},
          std::pair{b, files({"punch.amc", "sit.amc", "squat.amc", "wave.amc"})}, std::pair{all, " " + q(s)}}) {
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
  const CommandResult r = run_app("query " + databases + " " + q(source_dir() / "data" / "sketches" / sketch) +
                                  " --json " + flags + " 2>/dev/null");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return json::parse(r.output, nullptr, false);
}

// Field for field the same results, in the same order: each result from the file that
// holds its clip, named K:NAME, and with its "database" and "database_index"; only the
// snapshot's number (of its own file) differs.
void expect_same_result(const json& merged, const json& whole, const std::string& what) {
  const std::set<std::string> in_a = {"walk", "run", "jump", "kick"};
  const std::string clip = whole.value("clip", "");
  const int k = in_a.count(clip) ? 0 : 1;
  for (const auto& [key, value] : whole.items()) {
    SCOPED_TRACE(what + ", " + key);
    ASSERT_TRUE(merged.contains(key)) << merged.dump();
    if (key == "snapshot") continue;
    if (key == "clip") {
      EXPECT_EQ(merged[key], std::to_string(k) + ":" + clip);
    } else if (key == "poses") {
      ASSERT_EQ(merged[key].size(), value.size());
      for (size_t j = 0; j < value.size(); ++j)
        expect_same_result(merged[key][j], value[j], what + " pose " + std::to_string(j));
    } else {
      EXPECT_EQ(merged[key], value);
    }
  }
  if (!clip.empty()) {
    EXPECT_EQ(merged["database_index"].get<int>(), k) << what << " " << clip;
    EXPECT_EQ(merged["database"].get<std::string>(), (k == 0 ? split().a : split().b).string()) << what;
  }
}

void expect_same_results(const json& merged, const json& whole, const std::string& what) {
  ASSERT_TRUE(merged.is_array() && whole.is_array()) << what;
  ASSERT_EQ(merged.size(), whole.size()) << what;
  ASSERT_FALSE(whole.empty()) << what;
  for (size_t i = 0; i < whole.size(); ++i)
    expect_same_result(merged[i], whole[i], what + " rank " + std::to_string(i + 1));
}

TEST(SeveralDatabasesTest, OnePoseMergedEqualsOneDatabase) {
  const std::string ab = q(split().a) + " " + q(split().b);
  for (const std::string flags : {"--top 5", "--top 3 --all-snapshots", "--top 8", "--top 6 --vary-actions 4"}) {
    const json merged = query_json(ab, "walk.json", flags);
    const json whole = query_json(q(split().all), "walk.json", flags);
    ASSERT_TRUE(merged.contains("poses")) << merged.dump();
    expect_same_results(merged["poses"][0]["results"], whole["poses"][0]["results"], "walk.json " + flags);
    EXPECT_EQ(merged["databases"].size(), 2u);
  }
}

// Several key poses and a curve: the combined ranking (Equations 3.5, 3.6), with the
// curve read from the motion sections, which a query maps and checks only then.
TEST(SeveralDatabasesTest, CombinedRankingMergedEqualsOneDatabase) {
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
// the same name; the same file twice shows every clip twice, once from each (with
// diversity off: on, a copy of a result shown gives way to other poses).
TEST(SeveralDatabasesTest, TableNumbersTheFilesAndTheSameFileTwiceIsTwoCollections) {
  const CommandResult r = run_app("query " + q(split().a) + " " + q(split().a) + " " +
                                  q(source_dir() / "data/sketches/walk.json") + " --top 2 --diversity 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0:walk"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1:walk"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("8 clips"), std::string::npos) << r.output;
}

TEST(SeveralDatabasesTest, AMissingOrDamagedFileAmongSeveralIsNamed) {
  TempDir dir;
  const CommandResult missing =
      run_app("query " + q(split().a) + " " + q(dir / "none.s2m") + " " + q(source_dir() / "data/sketches/walk.json"));
  EXPECT_EQ(missing.exit_code, 1) << missing.output;
  EXPECT_NE(missing.output.find("none.s2m"), std::string::npos) << missing.output;
  write_text(dir / "bad.s2m", "S2MOCAP");
  const CommandResult bad =
      run_app("query " + q(dir / "bad.s2m") + " " + q(split().b) + " " + q(source_dir() / "data/sketches/walk.json"));
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("bad.s2m"), std::string::npos) << bad.output;
}

// The name the sketch pad gives a clip of the split: "K:NAME", K the file holding it.
std::string pad_name(const std::string& clip) {
  const std::set<std::string> in_a = {"walk", "run", "jump", "kick"};
  return (in_a.count(clip) ? "0:" : "1:") + clip;
}

std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

json get_json(httplib::Client& c, const std::string& path, int status = 200) {
  auto r = c.Get(path);
  EXPECT_TRUE(r) << path;
  if (!r) return json();
  EXPECT_EQ(r->status, status) << path << ": " << r->body;
  return json::parse(r->body, nullptr, false);
}

json post_json(httplib::Client& c, const std::string& path, const std::string& body) {
  auto r = c.Post(path, body, "application/json");
  EXPECT_TRUE(r) << path;
  if (!r) return json();
  EXPECT_EQ(r->status, 200) << path << ": " << r->body;
  return json::parse(r->body, nullptr, false);
}

// `serve A B`: the sketch pad over the two halves answers as over one file of all of
// it, with every clip named K:NAME (the database, then the clip), and a timeline blends
// ranges of both files as the one file blends the same clips.
TEST(SeveralDatabasesTest, TheSketchPadServesSeveralDatabasesAsOne) {
  const ServerProcess several(split().a, {split().b.string()});
  const ServerProcess whole(split().all);
  ASSERT_GT(several.port(), 0) << several.log();
  ASSERT_GT(whole.port(), 0) << whole.log();
  EXPECT_NE(several.log().find("8 clips"), std::string::npos) << several.log();
  httplib::Client two = several.client(), one = whole.client();

  const json db2 = get_json(two, "/api/database"), db1 = get_json(one, "/api/database");
  EXPECT_EQ(db2["snapshots"], db1["snapshots"]);
  ASSERT_EQ(db2["databases"].size(), 2u);
  EXPECT_EQ(db2["databases"][1]["name"], "b.s2m");
  std::set<std::string> names2, names1;
  for (const json& c : db2["clips"]) names2.insert(c["name"].get<std::string>());
  for (const json& c : db1["clips"]) names1.insert(pad_name(c["name"].get<std::string>()));
  EXPECT_EQ(names2, names1);
  EXPECT_EQ(names2.size(), 8u);

  // One pose, and the combined ranking of two.
  for (const std::string sketch : {"walk.json", "two_poses.json"}) {
    const std::string body = read_text(source_dir() / "data" / "sketches" / sketch);
    const json m = post_json(two, "/api/query", body), w = post_json(one, "/api/query", body);
    std::vector<std::pair<json, json>> lists = {{m["poses"][0]["results"], w["poses"][0]["results"]}};
    if (w.contains("results")) lists.push_back({m["results"], w["results"]});
    for (const auto& [got, want] : lists) {
      ASSERT_EQ(got.size(), want.size()) << sketch;
      ASSERT_FALSE(want.empty()) << sketch;
      for (size_t i = 0; i < want.size(); ++i) {
        EXPECT_EQ(got[i]["clip"], pad_name(want[i]["clip"].get<std::string>())) << sketch << " rank " << i + 1;
        EXPECT_NEAR(got[i]["score"].get<double>(), want[i]["score"].get<double>(), 1e-6) << sketch;
        EXPECT_EQ(got[i]["database"], got[i]["clip"].get<std::string>()[0] == '0' ? "a.s2m" : "b.s2m") << sketch;
      }
    }
  }

  // A clip by its pad name; the bare name or another database's number is a 404 that
  // says how clips are named.
  const json sit2 = get_json(two, "/api/clip?name=1:sit"), sit1 = get_json(one, "/api/clip?name=sit");
  EXPECT_EQ(sit2["name"], "1:sit");
  EXPECT_EQ(sit2["positions"], sit1["positions"]);
  for (const char* bad : {"sit", "2:sit", "0:sit", ":sit"}) {
    const json e = get_json(two, std::string("/api/clip?name=") + bad, 404);
    EXPECT_TRUE(e.contains("error")) << bad;
    if (std::string(bad) != "0:sit") {
      EXPECT_NE(e["error"].get<std::string>().find("K:NAME"), std::string::npos) << e;
    }
  }

  // A timeline of both files' clips.
  auto timeline = [](const std::string& a, const std::string& b) {
    return json{{"ranges", {{{"clip", a}, {"start", 0.2}, {"end", 1.4}}, {{"clip", b}, {"start", 0.5}, {"end", 2.0}}}}}
        .dump();
  };
  const json blend2 = post_json(two, "/api/blend?format=json", timeline("0:walk", "1:wave"));
  const json blend1 = post_json(one, "/api/blend?format=json", timeline("walk", "wave"));
  ASSERT_EQ(blend2["frame_count"], blend1["frame_count"]);
  EXPECT_GT(blend1["frame_count"].get<int>(), 30);
  EXPECT_EQ(blend2["positions"], blend1["positions"]);
  auto bvh = two.Post("/api/blend", timeline("0:walk", "1:wave"), "application/json");
  ASSERT_TRUE(bvh);
  EXPECT_EQ(bvh->status, 200);
  EXPECT_EQ(bvh->body.rfind("HIERARCHY", 0), 0u);
  auto unknown = two.Post("/api/blend?format=json", timeline("walk", "1:wave"), "application/json");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404) << unknown->body;
}

// One file per --ann-index or --calibration: with several databases they are refused.
TEST(SeveralDatabasesTest, ServeRefusesOneIndexOrErrorModelForSeveralDatabases) {
  for (const std::string flag : {"--ann-index x.ann", "--calibration x.json"}) {
    const CommandResult r = run_app("serve " + q(split().a) + " " + q(split().b) + " --port 0 " + flag);
    EXPECT_EQ(r.exit_code, 2) << flag << ": " << r.output;
    EXPECT_NE(r.output.find("with several databases"), std::string::npos) << r.output;
  }
}

}  // namespace
}  // namespace s2m::testing

namespace s2m::engine {
namespace {

// The merged list's ranking: consensus_order over the databases' lists merged by score,
// each result's estimate from the error model of the database it came from, read at
// that model's own temperature.
TEST(SeveralDatabasesTest, TheMergedListIsRankedOnceWithEachDatabasesErrorModel) {
  const core::Database a = core::read_database(testing::split().a), b = core::read_database(testing::split().b);
  SearcherOptions oa, ob;
  oa.backend = ob.backend = Backend::kCpu;
  oa.max_results = ob.max_results = 10;
  oa.consensus.margin = ob.consensus.margin = 0.05;  // every candidate within it: re-ranked by risk
  oa.error_model = ErrorModel{};
  oa.error_model->c0 = 1.0, oa.error_model->c_risk = 0.05, oa.error_model->temperature = 0.016;
  ob.error_model = ErrorModel{};
  ob.error_model->c0 = 2.0, ob.error_model->c_risk = 0.02, ob.error_model->temperature = 0.004;
  const Collection both({{&a, "a", oa}, {&b, "b", ob}});
  Query q;
  q.poses.push_back({});
  q.poses[0].skeleton = make_eval_query(testing::sample_database().snapshots, 4, 2, 0.03, -1, 0.1).sketch;
  SearchRequest request;
  request.top = 8;
  const std::vector<SnapshotHit> got = both.search(q, request).poses.at(0).hits;
  ASSERT_EQ(got.size(), 8u);

  // The same by hand: each database's best by score, merged by score, then consensus_order.
  struct Item {
    int database;
    int32_t snapshot;
    float score;
  };
  std::vector<Item> items;
  for (int k = 0; k < 2; ++k) {
    int searched = 0;
    std::vector<TextWord> words;
    const MatchResults r = both.searcher(static_cast<size_t>(k)).best_of_pose(q, request, 16, {}, searched, words);
    for (size_t i = 0; i < r.size() && r.snapshot[i] >= 0; ++i) items.push_back({k, r.snapshot[i], r.score[i]});
  }
  std::stable_sort(items.begin(), items.end(), [](const Item& x, const Item& y) { return x.score > y.score; });
  items.resize(16);
  std::vector<float> scores;
  std::vector<core::JointPositions> poses;
  for (const Item& it : items)
    scores.push_back(it.score),
        poses.push_back((it.database ? b : a).snapshots.joints(static_cast<size_t>(it.snapshot)));
  const ConsensusOrder order = consensus_order(poses, scores, oa.consensus, 0.016);
  const ConsensusOrder sharp = consensus_order(poses, scores, oa.consensus, 0.004);
  EXPECT_NE(order.order, (std::vector<size_t>{0, 1, 2, 3, 4, 5, 6, 7})) << "nothing was re-ranked";
  bool both_databases[2] = {false, false};
  for (size_t i = 0; i < got.size(); ++i) {
    SCOPED_TRACE("rank " + std::to_string(i + 1));
    const Item& want = items[order.order[i]];
    EXPECT_EQ(got[i].database, want.database);
    EXPECT_EQ(got[i].snapshot, want.snapshot);
    EXPECT_EQ(got[i].score, want.score);
    EXPECT_DOUBLE_EQ(got[i].risk_deg, order.risk[i]);
    const double spread = want.database == 0 ? order.spread[i] : sharp.spread[i];
    EXPECT_DOUBLE_EQ(got[i].spread_deg, spread);
    const ErrorModel& model = want.database == 0 ? *oa.error_model : *ob.error_model;
    EXPECT_DOUBLE_EQ(got[i].error_estimate_deg, model.estimate(spread, want.score));
    both_databases[want.database] = true;
  }
  EXPECT_TRUE(both_databases[0] && both_databases[1]) << "the first 8 come from one database only";
}

}  // namespace
}  // namespace s2m::engine
