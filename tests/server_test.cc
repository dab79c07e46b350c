// `sketch2mocap serve`, run as a child process on a free loopback port: every endpoint,
// every class of bad request, a bounded burst of concurrent queries compared with the
// engine called directly, and a clean stop on SIGINT.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "app/timeline_io.h"
#include "core/database.h"
#include "core/pose.h"
#include "engine/match/curve.h"
#include "engine/match/curve_matcher.h"
#include "engine/match/matcher.h"
#include "engine/match/pose_math.h"
#include "engine/rank/action_labels.h"
#include "engine/rank/combine.h"
#include "engine/rank/consensus.h"
#include "engine/sketch/query.h"
#include "tests/server_process.h"
#include "tests/test_util.h"
#include "viewer/blend.h"
#include "viewer/bvh_export.h"
#include "viewer/timeline.h"

extern char** environ;

namespace s2m::testing {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

const std::filesystem::path& sample_db() { return sample_database_file(); }

json sketch(const char* name) { return json::parse(read_file(source_dir() / "data" / "sketches" / name)); }

json spine_only() {
  json j = sketch("walk.json");
  j["poses"][0]["strokes"] = json::array({j["poses"][0]["strokes"][0]});
  return j;
}

// The same query answered by the engine in this process: the CPU backend with the
// server's default options (10 results, best snapshot per clip, the first 16 re-ranked
// by consensus: engine/rank/consensus.h).
struct Expected {
  engine::MatchResults results;
  engine::Sketch2D sketch;
};
Expected direct(const core::Database& db, const json& query, int top = 10) {
  const engine::Query q = engine::parse_query(query, "query");
  const auto m = engine::make_matcher(db.snapshots, db.motion, engine::Backend::kCpu);
  const engine::ConsensusOptions consensus;
  engine::MatchResults r = m->match(q.poses[0].skeleton, std::max(top, consensus.candidates), engine::MatchOptions{});
  engine::apply_consensus(db.snapshots, r, consensus);
  r.resize(std::min(r.size(), static_cast<size_t>(top)));
  return {r, q.poses[0].skeleton};
}

// Every field that the engine decides, compared; "" when the answer agrees.
std::string compare(const core::Database& db, const Expected& want, const json& got) {
  std::ostringstream err;
  const json& results = got.at("poses").at(0).at("results");
  size_t n = 0;
  while (n < want.results.size() && want.results.snapshot[n] >= 0) ++n;
  if (results.size() != n) return "expected " + std::to_string(n) + " results, got " + std::to_string(results.size());
  for (size_t i = 0; i < n; ++i) {
    const json& r = results[i];
    const auto s = static_cast<size_t>(want.results.snapshot[i]);
    if (r.at("snapshot").get<int>() != want.results.snapshot[i]) err << "result " << i << ": snapshot differs; ";
    if (r.at("clip") != db.motion.clips[static_cast<size_t>(db.snapshots.clip[s])].name)
      err << "result " << i << ": clip; ";
    if (std::abs(r.at("score").get<double>() - want.results.score[i]) > 1e-6) err << "result " << i << ": score; ";
    if (std::abs(r.at("yaw").get<double>() - engine::yaw_degrees(want.results.yaw[i])) > 1e-4)
      err << "result " << i << ": yaw; ";
    if (std::abs(r.at("pitch").get<double>() - engine::degrees(want.results.pitch[i])) > 1e-4)
      err << "result " << i << ": pitch; ";
    if (r.at("arms_swapped").get<bool>() != ((want.results.labelling[i] & 1) != 0)) err << "result " << i << ": arms; ";
    if (r.at("rank").get<size_t>() != i + 1) err << "result " << i << ": rank; ";
    if (r.at("joints2d").size() != core::kJoints || r.at("overlay").size() != core::kJoints)
      err << "result " << i << ": joints2d / overlay need 21 joints; ";
  }
  return err.str();
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(sample_db());
    ASSERT_GT(server_->port(), 0) << "the server did not start:\n" << server_->log();
  }
  void TearDown() override {
    // Every test ends with Ctrl-C: the server stops listening and exits 0.
    const int code = server_->interrupt();
    EXPECT_EQ(code, 0) << server_->log();
  }
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(ServerTest, ServesThePageFromTheBinary) {
  auto c = server_->client();
  auto index = c.Get("/");
  ASSERT_TRUE(index) << httplib::to_string(index.error());
  EXPECT_EQ(index->status, 200);
  EXPECT_EQ(index->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(index->body.find("<canvas id=\"sketch\""), std::string::npos);
  EXPECT_EQ(index->body, read_file(source_dir() / "web" / "index.html"));
  for (const char* f : {"app.js", "style.css"}) {
    auto r = c.Get(std::string("/") + f);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << f;
    EXPECT_EQ(r->body, read_file(source_dir() / "web" / f)) << f;
  }
  EXPECT_EQ(c.Get("/app.js")->get_header_value("Content-Type"), "text/javascript; charset=utf-8");
  auto missing = c.Get("/nothing-here.html");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_NE(json::parse(missing->body).at("error").get<std::string>().find("not found"), std::string::npos);
  // One line per request: method, path, status, milliseconds (written once the answer is sent).
  EXPECT_TRUE(server_->wait_for_log(std::regex(R"(GET /nothing-here\.html 404 [0-9.]+ ms)"))) << server_->log();
}

TEST_F(ServerTest, DatabaseAndSkeleton) {
  auto c = server_->client();
  auto r = c.Get("/api/database");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const json db = json::parse(r->body);
  ASSERT_EQ(db.at("clips").size(), 8u);
  const core::Database want = core::read_database(sample_db());
  EXPECT_EQ(db.at("snapshots").get<size_t>(), want.snapshots.size());
  for (size_t i = 0; i < 8; ++i) {
    const json& clip = db["clips"][i];
    EXPECT_EQ(clip.at("name"), want.motion.clips[i].name);
    EXPECT_EQ(clip.at("description"), want.motion.clips[i].description);
    EXPECT_EQ(clip.at("snapshot_count").get<int>(), want.motion.clips[i].snapshot_count);
    EXPECT_NEAR(clip.at("duration").get<double>(), (want.motion.clips[i].frame_count - 1) / want.motion.clips[i].fps,
                1e-9);
  }
  auto s = c.Get("/api/skeleton");
  ASSERT_TRUE(s);
  ASSERT_EQ(s->status, 200);
  const json sk = json::parse(s->body);
  ASSERT_EQ(sk.at("joints").size(), static_cast<size_t>(core::kJoints));
  for (int j = 0; j < core::kJoints; ++j) {
    EXPECT_EQ(sk["joints"][j].at("name"), core::kJointName[j]);
    EXPECT_EQ(sk["joints"][j].at("parent").get<int>(), core::kParent[j]);
  }
  EXPECT_EQ(sk.at("parts").size(), 6u);
}

TEST_F(ServerTest, ClipFramesAreForwardKinematicsAt30Fps) {
  const core::Database db = core::read_database(sample_db());
  auto r = server_->client().Get("/api/clip?name=walk");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json clip = json::parse(r->body);
  size_t c = 0;
  while (c < db.motion.clips.size() && db.motion.clips[c].name != "walk") ++c;
  ASSERT_LT(c, db.motion.clips.size());
  const core::ClipInfo& info = db.motion.clips[c];
  const double duration = (info.frame_count - 1) / info.fps;
  EXPECT_EQ(clip.at("fps").get<double>(), 30.0);
  EXPECT_EQ(clip.at("frame_count").get<int64_t>(), static_cast<int64_t>(std::floor(duration * 30 + 1e-9)) + 1);
  ASSERT_EQ(clip.at("positions").size(), clip.at("frame_count").get<size_t>());
  // Output frame 1 is 1/30 s: stored frame fps / 30 when that is whole (120 fps: frame 4).
  const double f = info.fps / 30;
  ASSERT_EQ(f, std::round(f)) << "the sample is stored at a multiple of 30 fps";
  for (int out : {0, 1}) {
    core::JointPositions p;
    const int64_t g = info.first_frame + static_cast<int64_t>(out * f);
    core::forward_kinematics(
        std::span<const glm::vec3, core::kJoints>(db.motion.rest_offsets.data() + c * core::kJoints, core::kJoints),
        std::span<const glm::quat, core::kJoints>(db.motion.rotations.data() + g * core::kJoints, core::kJoints),
        db.motion.root_positions[static_cast<size_t>(g)], p);
    const json& frame = clip["positions"][out];
    ASSERT_EQ(frame.size(), static_cast<size_t>(3 * core::kJoints));
    for (int j = 0; j < core::kJoints; ++j)
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(frame[3 * j + a].get<double>(), p[j][a], 1e-4) << "joint " << j;
  }
}

TEST_F(ServerTest, QueryAnswersAsTheEngineWithTheMatchedPoseOverTheSketch) {
  const core::Database db = core::read_database(sample_db());
  auto c = server_->client();
  for (const char* name : {"walk.json", "wave.json", "squat.json"}) {
    const json q = sketch(name);
    auto r = c.Post("/api/query", q.dump(), "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    const json got = json::parse(r->body);
    const Expected want = direct(db, q);
    EXPECT_EQ(compare(db, want, got), "") << name;
    const std::string stem = std::filesystem::path(name).stem().string();
    EXPECT_EQ(got["poses"][0]["results"][0]["clip"], stem) << name;
    // Each result names its clip's action, read from the description (null for none).
    for (const json& res : got["poses"][0]["results"]) {
      const int label = engine::action_label(res["description"].get<std::string>());
      if (label < 0) {
        EXPECT_TRUE(res["action"].is_null()) << res;
      } else {
        EXPECT_EQ(res["action"], engine::action_labels()[static_cast<size_t>(label)]) << res;
      }
    }
    const std::map<std::string, json> action_of = {{"walk", "walk"}, {"wave", nullptr}, {"squat", "sit"}};
    EXPECT_EQ(got["poses"][0]["results"][0]["action"], action_of.at(stem)) << name;
    // The top result's snapshot through its camera, in metres, as camera_axes projects it.
    const json& top = got["poses"][0]["results"][0];
    const auto s = top["snapshot"].get<size_t>();
    const engine::Camera cam = engine::camera_axes(top["yaw"].get<float>() * static_cast<float>(M_PI / 180),
                                                   top["pitch"].get<float>() * static_cast<float>(M_PI / 180));
    for (int j = 0; j < core::kJoints; ++j) {
      const glm::vec3 P = db.snapshots.joint(s, j);
      EXPECT_NEAR(top["joints2d"][j][0].get<double>(), glm::dot(cam.ex, P), 2e-4);
      EXPECT_NEAR(top["joints2d"][j][1].get<double>(), glm::dot(cam.ey, P), 2e-4);
    }
    // Over the sketch: the overlay's pelvis and collar lie near the drawn ones (canvas units).
    const json& drawn = got["poses"][0]["sketch"];
    for (int j : {core::kPelvis, core::kCollar}) {
      const std::string jn(core::kJointName[j]);
      const double dx = top["overlay"][j][0].get<double>() - drawn[jn][0].get<double>();
      const double dy = top["overlay"][j][1].get<double>() - drawn[jn][1].get<double>();
      EXPECT_LT(std::hypot(dx, dy), 40.0) << name << " " << jn;
    }
  }
}

TEST_F(ServerTest, PartialFiguresAreQueriedAfterEveryStroke) {
  const core::Database db = core::read_database(sample_db());
  auto c = server_->client();
  const json full = sketch("walk.json");
  // Spine only (three weighted bones: lower spine, upper spine, collar), then stroke by stroke.
  for (size_t n = 1; n <= full["poses"][0]["strokes"].size(); ++n) {
    json q = full;
    q["poses"][0]["strokes"] = json::array();
    for (size_t k = 0; k < n; ++k) q["poses"][0]["strokes"].push_back(full["poses"][0]["strokes"][k]);
    q["top"] = 5;
    auto r = c.Post("/api/query", q.dump(), "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << n << " strokes: " << r->body;
    EXPECT_EQ(compare(db, direct(db, q, 5), json::parse(r->body)), "") << n << " strokes";
  }
}

TEST_F(ServerTest, StrokesInAnyOrderComeBackNamedWithThePartTheyBecame) {
  auto c = server_->client();
  const json full = sketch("walk.json");
  // The guided order reversed, every part name removed: the reader places them.
  json q = full;
  q["poses"][0]["strokes"] = json::array();
  std::vector<std::string> want;
  const json& drawn = full["poses"][0]["strokes"];
  for (size_t k = drawn.size(); k-- > 0;) q["poses"][0]["strokes"].push_back({{"points", drawn[k]["points"]}});
  auto r = c.Post("/api/query", q.dump(), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json answer = json::parse(r->body);
  const json& strokes = answer.at("poses").at(0).at("strokes");
  ASSERT_EQ(strokes.size(), drawn.size());
  std::multiset<std::string> parts;
  for (const json& s : strokes) {
    EXPECT_FALSE(s.at("given").get<bool>());
    parts.insert(s.at("part").get<std::string>());
  }
  EXPECT_EQ(parts, (std::multiset<std::string>{"spine", "head", "left_arm", "right_arm", "left_leg", "right_leg"}));
  // The last stroke drawn is the guided order's first: the spine.
  EXPECT_EQ(strokes.back().at("part"), "spine");
  // The same walk comes first as with the guided drawing.
  auto guided = c.Post("/api/query", full.dump(), "application/json");
  ASSERT_TRUE(guided);
  EXPECT_EQ(answer["poses"][0]["results"][0]["clip"], json::parse(guided->body)["poses"][0]["results"][0]["clip"]);
}

TEST_F(ServerTest, SeveralKeyPosesAndCurvesAreRankedAsOneAsTheEngineDoes) {
  const core::Database db = core::read_database(sample_db());
  json q = sketch("walk.json");
  json second = q["poses"][0];
  second["time"] = 0.5;
  q["poses"][0]["time"] = 0.0;
  q["poses"].push_back(second);
  // The right hand's path, drawn forward from the hand of the first pose.
  q["curves"] = json::array({{{"kind", "trajectory"},
                              {"joint", "right_hand"},
                              {"pose", 0},
                              {"points", {{366, 300}, {380, 292}, {396, 288}, {412, 290}, {426, 296}}}}});
  auto r = server_->client().Post("/api/query", q.dump(), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json got = json::parse(r->body);
  ASSERT_EQ(got.at("poses").size(), 2u);
  ASSERT_EQ(got.at("curves").size(), 1u);
  // The engine directly, with the server's defaults.
  const engine::Query query = engine::parse_query(q, "query");
  const auto matcher = engine::make_matcher(db.snapshots, db.motion, engine::Backend::kCpu);
  const engine::JointTracks tracks = engine::build_joint_tracks(db.motion);
  const auto curves = engine::make_cpu_curve_matcher(tracks);
  const std::vector<engine::ClipMatch> want =
      engine::search_clips(db, *matcher, &tracks, curves.get(), query, engine::CombineOptions{});
  const json& results = got.at("results");
  ASSERT_EQ(results.size(), std::min<size_t>(want.size(), 10));
  for (size_t i = 0; i < results.size(); ++i) {
    EXPECT_EQ(results[i].at("clip"), db.motion.clips[static_cast<size_t>(want[i].clip)].name) << i;
    EXPECT_NEAR(results[i].at("score").get<double>(), want[i].score, 1e-6) << i;
    EXPECT_NEAR(results[i].at("curve_score").get<double>(), want[i].curve_score, 1e-6) << i;
    ASSERT_EQ(results[i].at("poses").size(), 2u);
    for (size_t j = 0; j < 2; ++j) {
      EXPECT_EQ(results[i]["poses"][j].at("snapshot").get<int>(), want[i].poses[j].snapshot) << i << " " << j;
      EXPECT_EQ(results[i]["poses"][j].at("overlay").size(), static_cast<size_t>(core::kJoints));
    }
  }
}

TEST_F(ServerTest, BadRequestsGetA4xxWithAMessageAndTheServerKeepsServing) {
  auto c = server_->client();
  auto error_of = [](const httplib::Result& r) {
    return r ? json::parse(r->body, nullptr, false).value("error", std::string()) : std::string("no answer");
  };
  auto bad_json = c.Post("/api/query", "{\"poses\": [", "application/json");
  ASSERT_TRUE(bad_json);
  EXPECT_EQ(bad_json->status, 400);
  EXPECT_NE(error_of(bad_json).find("not valid JSON"), std::string::npos) << error_of(bad_json);

  auto no_poses = c.Post("/api/query", "{\"width\": 800}", "application/json");
  EXPECT_EQ(no_poses->status, 400);
  EXPECT_NE(error_of(no_poses).find("poses"), std::string::npos) << error_of(no_poses);

  auto no_spine = c.Post("/api/query", R"({"poses": [{"strokes": [{"part": "head", "points": [[0,0],[5,5]]}]}]})",
                         "application/json");
  EXPECT_EQ(no_spine->status, 400);
  EXPECT_NE(error_of(no_spine).find("spine"), std::string::npos) << error_of(no_spine);

  json top = sketch("walk.json");
  top["top"] = 0;
  EXPECT_EQ(c.Post("/api/query", top.dump(), "application/json")->status, 400);
  EXPECT_EQ(c.Post("/api/query", "", "application/json")->status, 400);

  auto unknown = c.Get("/api/clip?name=moonwalk");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404);
  EXPECT_NE(error_of(unknown).find("unknown clip \"moonwalk\""), std::string::npos) << error_of(unknown);
  EXPECT_EQ(c.Get("/api/clip")->status, 400);
  auto blend_unknown = c.Post("/api/blend", R"({"ranges": [{"clip": "moonwalk"}]})", "application/json");
  EXPECT_EQ(blend_unknown->status, 404);
  EXPECT_EQ(c.Post("/api/blend", "[1, 2", "application/json")->status, 400);
  auto outside = c.Post("/api/blend", R"({"ranges": [{"clip": "walk", "start": 0, "end": 99}]})", "application/json");
  EXPECT_EQ(outside->status, 400);
  EXPECT_NE(error_of(outside).find("outside clip walk"), std::string::npos) << error_of(outside);
  auto far =
      c.Post("/api/blend", R"({"ranges": [{"clip": "walk", "start": 0, "end": 1, "at": 1e9}]})", "application/json");
  EXPECT_EQ(far->status, 413) << far->body;  // its answer would be too large
  EXPECT_NE(error_of(far).find("would last 1e+09 s at 30 fps"), std::string::npos) << far->body;
  EXPECT_EQ(c.Get("/api/query")->status, 405);
  EXPECT_EQ(c.Get("/api/nothing")->status, 404);

  // Over the 1 MiB limit: refused before it is parsed.
  const std::string huge(2 << 20, ' ');
  auto big = c.Post("/api/query", huge, "application/json");
  ASSERT_TRUE(big);
  EXPECT_EQ(big->status, 413);
  EXPECT_NE(error_of(big).find("larger than the limit"), std::string::npos) << big->body;

  // Paths out of the page's folder, sent byte for byte.
  for (const char* path : {"/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/..%2f..%2f..%2fetc%2fpasswd",
                           "/web/../../../../etc/passwd", "/./index.html", "/%2e%2e%5c%2e%2e%5cetc%5cpasswd"}) {
    const std::string answer = raw_request(
        server_->port(), std::string("GET ") + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    const int status = status_of(answer);
    EXPECT_TRUE(status == 403 || status == 404 || status == 400) << path << ":\n" << answer;
    EXPECT_EQ(answer.find("root:"), std::string::npos) << path;
  }
  // A broken request line.
  EXPECT_EQ(status_of(raw_request(server_->port(), "NONSENSE\r\n\r\n")), 400);

  auto still = c.Get("/api/database");
  ASSERT_TRUE(still);
  EXPECT_EQ(still->status, 200);
}

TEST_F(ServerTest, BlendAnswersTheViewersBvh) {
  const core::Database db = core::read_database(sample_db());
  const std::string timeline =
      R"({"fps": 30, "ranges": [{"clip": "walk", "start": 0.2, "end": 1.0, "at": 0},
                                 {"clip": "walk", "start": 1.0, "end": 2.0, "at": 0.6}]})";
  auto r = server_->client().Post("/api/blend", timeline, "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->body.rfind("HIERARCHY", 0), 0u);
  EXPECT_NE(r->get_header_value("Content-Disposition").find("blend.bvh"), std::string::npos);
  // Exactly what the viewer writes for the same timeline.
  const viewer::Timeline t = app::parse_timeline_json(timeline, "timeline");
  const auto ranges = viewer::resolve_timeline(t, db.motion, 30, 0.4);
  const viewer::Animation anim = viewer::blend(db.motion, ranges, viewer::BlendOptions{});
  EXPECT_EQ(r->body, viewer::format_bvh(anim));
  // 0.6 + 1.0 s at 30 fps.
  EXPECT_NE(r->body.find("Frames: 49\n"), std::string::npos) << r->body.substr(r->body.find("MOTION"), 60);
}

// 200 queries over 8 connections at once, every answer checked against the engine.
TEST_F(ServerTest, ConcurrentBurstIsAnsweredCorrectly) {
  const core::Database db = core::read_database(sample_db());
  std::vector<json> queries = {sketch("walk.json"), sketch("wave.json"), sketch("squat.json"), spine_only()};
  std::vector<Expected> expected;
  for (const json& q : queries) expected.push_back(direct(db, q));
  constexpr int kConnections = 8, kQueries = 200;
  std::atomic<int> next{0}, ok{0};
  std::vector<std::string> failures(kConnections);
  std::vector<std::thread> threads;
  for (int t = 0; t < kConnections; ++t) {
    threads.emplace_back([&, t] {
      httplib::Client c = server_->client();
      c.set_keep_alive(true);
      for (int i; (i = next++) < kQueries;) {
        const size_t which = static_cast<size_t>(i) % queries.size();
        auto r = c.Post("/api/query", queries[which].dump(), "application/json");
        if (!r) {
          failures[t] += "query " + std::to_string(i) + ": " + httplib::to_string(r.error()) + "\n";
          continue;
        }
        if (r->status != 200) {
          failures[t] += "query " + std::to_string(i) + ": status " + std::to_string(r->status) + "\n";
          continue;
        }
        const std::string diff = compare(db, expected[which], json::parse(r->body));
        if (!diff.empty())
          failures[t] += "query " + std::to_string(i) + ": " + diff + "\n";
        else
          ++ok;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  std::string all;
  for (const std::string& f : failures) all += f;
  EXPECT_EQ(ok.load(), kQueries) << all;
  auto after = server_->client().Get("/api/database");
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, 200);
  // Every query logged once (the last lines may still be on their way).
  auto logged = [&] {
    const std::string log = server_->log();
    size_t lines = 0;
    for (size_t p = 0; (p = log.find("POST /api/query 200 ", p)) != std::string::npos; ++p) ++lines;
    return lines;
  };
  for (auto deadline = std::chrono::steady_clock::now() + 10s;
       logged() < static_cast<size_t>(kQueries) && std::chrono::steady_clock::now() < deadline;)
    std::this_thread::sleep_for(20ms);
  EXPECT_EQ(logged(), static_cast<size_t>(kQueries));
}

// The program does not link cpp-httplib and OpenSSL (app/serve_library.h): they load with
// libs2m_serve.so when `serve` runs. Without the library, `serve` says which file it
// tried and why it did not load, and the other commands do not need it.
TEST(ServerLibraryTest, TheServerIsLoadedOnlyWhenServeRuns) {
  const std::string needed = testing::needed_libraries();
  ASSERT_FALSE(needed.empty());
  for (const char* lib : {"httplib", "libssl", "libcrypto", "brotli"})
    EXPECT_EQ(needed.find(lib), std::string::npos) << lib << " in " << needed;

  testing::TempDir dir;
  const std::string missing = (dir / "no" / "libs2m_serve.so").string();
  const std::string env = "S2M_SERVE_LIBRARY='" + missing + "' ";
  const std::string db = "'" + sample_db().string() + "'";
  const auto info = testing::run_app_env(env, "info " + db);
  EXPECT_EQ(info.exit_code, 0) << info.output;
  const auto serve = testing::run_app_env(env, "serve " + db + " --port 0");
  EXPECT_EQ(serve.exit_code, 1) << serve.output;
  EXPECT_NE(serve.output.find("libs2m_serve.so: cannot load the sketch pad's server (cpp-httplib); tried:\n  " +
                              missing + ": "),
            std::string::npos)
      << serve.output;
}

TEST(ServerWebDirTest, AFolderOnDiskServesOnlyWhatIsInside) {
  TempDir dir;
  std::filesystem::create_directories(dir / "web");
  write_text(dir / "web" / "index.html", "<p>edited page</p>");
  write_text(dir / "secret.txt", "root:secret");
  std::filesystem::create_symlink(dir / "secret.txt", dir / "web" / "link.txt");
  ServerProcess server(sample_db(), {"--web", (dir / "web").string()});
  ASSERT_GT(server.port(), 0) << server.log();
  auto c = server.client();
  auto index = c.Get("/");
  ASSERT_TRUE(index);
  EXPECT_EQ(index->body, "<p>edited page</p>");
  for (const char* path : {"/../secret.txt", "/%2e%2e/secret.txt", "/link.txt"}) {
    const std::string answer = raw_request(
        server.port(), std::string("GET ") + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(status_of(answer), 403) << path << ":\n" << answer;
    EXPECT_EQ(answer.find("root:secret"), std::string::npos) << path;
  }
  EXPECT_EQ(c.Get("/missing.js")->status, 404);
  EXPECT_EQ(server.interrupt(), 0) << server.log();
}

TEST(ServerCliTest, RefusesABusyPortAndABadDatabase) {
  ServerProcess first(sample_db());
  ASSERT_GT(first.port(), 0) << first.log();
  // Bounded: a server that did bind would serve until killed.
  const CommandResult busy =
      run_app_env("timeout -s KILL 30 ",
                  "serve '" + sample_db().string() + "' --backend cpu --port " + std::to_string(first.port()));
  EXPECT_EQ(busy.exit_code, 1) << busy.output;
  EXPECT_NE(busy.output.find("cannot listen on 127.0.0.1:" + std::to_string(first.port())), std::string::npos)
      << busy.output;
  TempDir dir;
  write_text(dir / "bad.s2m", "not a database");
  const CommandResult bad = run_app_env("timeout -s KILL 30 ", "serve '" + (dir / "bad.s2m").string() + "' --port 0");
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("error: "), std::string::npos) << bad.output;
  EXPECT_EQ(first.interrupt(), 0) << first.log();
}

}  // namespace
}  // namespace s2m::testing
