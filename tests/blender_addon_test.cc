// The Blender add-on (blender/sketch2mocap) end to end in `blender --background`, and the
// server routes it added (/api/blend?format=json, /api/name_maps, /api/database's
// api_version). The Blender side is tests/blender/addon_check.py; what it saw is checked
// here against the server's own answers.

#include <gtest/gtest.h>
#include <httplib.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "app/server_api.h"
#include "app/timeline_io.h"
#include "core/skeleton.h"
#include "indexer/name_map.h"
#include "tests/server_process.h"
#include "tests/test_util.h"
#include "viewer/blend.h"
#include "viewer/timeline.h"

namespace s2m::testing {
namespace {

using nlohmann::json;

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// data/sample indexed by the program, once: the server's database.
const std::filesystem::path& sample_file() {
  static TempDir dir;
  static const std::filesystem::path db = [] {
    const std::filesystem::path p = dir / "sample.s2m";
    const CommandResult r = run_app("index " + q(source_dir() / "data" / "sample") + " -o " + q(p) + " -q");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    // An error model beside it, so results carry an estimated pose error (engine/rank/consensus.h).
    const CommandResult c = run_app("eval " + q(p) +
                                    " --leave-out each --input strokes --queries 40 --seed 1 --cost points "
                                    "--backend cpu --calibrate");
    EXPECT_EQ(c.exit_code, 0) << c.output;
    EXPECT_TRUE(std::filesystem::exists(p.string() + ".calibration.json")) << c.output;
    return p;
  }();
  return db;
}

glm::vec3 joint(const json& frame, int j) {
  return {frame[3 * j].get<float>(), frame[3 * j + 1].get<float>(), frame[3 * j + 2].get<float>()};
}

TEST(BlenderAddonApiTest, BlendAsJsonIsTheAnimationsJointPositions) {
  ServerProcess server(sample_file());
  ASSERT_GT(server.port(), 0) << server.log();
  const std::string timeline =
      R"({"fps": 30, "ranges": [{"clip": "walk", "start": 0.2, "end": 1.0}, {"clip": "run", "start": 0.5, "end": 1.5}]})";
  auto r = server.client().Post("/api/blend?format=json", timeline, "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  const json got = json::parse(r->body);
  // The viewer's blend of the same timeline, as the BVH route makes it.
  viewer::Timeline t = app::parse_timeline_json(timeline, "timeline");
  const core::Database& db = sample_database();
  const auto ranges = viewer::resolve_timeline(t, db.motion, 30, 0.4);
  const viewer::Animation anim = viewer::blend(db.motion, ranges, viewer::BlendOptions{});
  ASSERT_EQ(got["frame_count"].get<int>(), anim.frame_count());
  ASSERT_EQ(got["positions"].size(), static_cast<size_t>(anim.frame_count()));
  EXPECT_EQ(got["fps"].get<double>(), 30.0);
  ASSERT_EQ(got["joints"].size(), static_cast<size_t>(core::kJoints));
  for (int j = 0; j < core::kJoints; ++j) {
    EXPECT_EQ(got["joints"][j].get<std::string>(), core::kJointName[j]);
    EXPECT_EQ(got["parents"][j].get<int>(), core::kParent[j]);
  }
  for (int f = 0; f < anim.frame_count(); ++f) {
    const auto want = anim.positions(f);
    for (int j = 0; j < core::kJoints; ++j)
      ASSERT_LT(glm::length(joint(got["positions"][f], j) - want[j]), 1e-4) << core::kJointName[j] << " frame " << f;
  }
  // The default is still the BVH; another format is a 400 that names both.
  r = server.client().Post("/api/blend", timeline, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body.rfind("HIERARCHY", 0), 0u);
  r = server.client().Post("/api/blend?format=fbx", timeline, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("format=fbx"), std::string::npos) << r->body;
  EXPECT_NE(r->body.find("format=json"), std::string::npos) << r->body;
  // A bad timeline is the same 400 as for the BVH.
  r = server.client().Post("/api/blend?format=json", R"({"ranges": [{"clip": "nope"}]})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404) << r->body;
}

// /api/rig_map: the indexer's map for an armature no shipped map fits (an Unreal-named
// mannequin in a T-pose, y up), and a 4xx naming the fault for bodies that are not one.
TEST(BlenderAddonApiTest, RigMapMapsAnArmatureByItsNamesAndRefusesBadBodies) {
  ServerProcess server(sample_file());
  ASSERT_GT(server.port(), 0) << server.log();
  json bones = json::array();
  auto add = [&](const std::string& name, const char* parent, glm::vec3 head, glm::vec3 tail) {
    bones.push_back({{"name", name},
                     {"parent", parent ? json(parent) : json(nullptr)},
                     {"head", {head.x, head.y, head.z}},
                     {"tail", {tail.x, tail.y, tail.z}}});
  };
  add("root", nullptr, {0, 0, 0}, {0, 0.1f, 0});
  add("pelvis", "root", {0, 0.95f, 0}, {0, 1.05f, 0});
  add("spine_01", "pelvis", {0, 1.05f, 0}, {0, 1.2f, 0});
  add("spine_02", "spine_01", {0, 1.2f, 0}, {0, 1.35f, 0});
  add("spine_03", "spine_02", {0, 1.35f, 0}, {0, 1.45f, 0});
  add("neck_01", "spine_03", {0, 1.45f, 0}, {0, 1.55f, 0});
  add("head", "neck_01", {0, 1.55f, 0}, {0, 1.75f, 0});
  for (int side = 0; side < 2; ++side) {
    const float x = side ? -1.0f : 1.0f;
    const std::string s = side ? "_r" : "_l";
    add("clavicle" + s, "spine_03", {0.03f * x, 1.42f, 0}, {0.17f * x, 1.42f, 0});
    add("upperarm" + s, ("clavicle" + s).c_str(), {0.17f * x, 1.42f, 0}, {0.45f * x, 1.42f, 0});
    add("lowerarm" + s, ("upperarm" + s).c_str(), {0.45f * x, 1.42f, 0}, {0.7f * x, 1.42f, 0});
    add("hand" + s, ("lowerarm" + s).c_str(), {0.7f * x, 1.42f, 0}, {0.8f * x, 1.42f, 0});
    add("thigh" + s, "pelvis", {0.1f * x, 0.93f, 0}, {0.1f * x, 0.5f, 0});
    add("calf" + s, ("thigh" + s).c_str(), {0.1f * x, 0.5f, 0}, {0.1f * x, 0.08f, 0});
    add("foot" + s, ("calf" + s).c_str(), {0.1f * x, 0.08f, 0}, {0.1f * x, 0.02f, 0.12f});
  }
  auto post = [&](const json& body) { return server.client().Post("/api/rig_map", body.dump(), "application/json"); };
  auto r = post({{"bones", bones}});
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json got = json::parse(r->body);
  EXPECT_EQ(got["map"], "names") << got;
  EXPECT_EQ(got["joints"]["pelvis"], "pelvis");
  EXPECT_EQ(got["joints"]["left_knee"], "calf_l");
  EXPECT_EQ(got["joints"]["right_foot"], "foot_r");
  EXPECT_EQ(got["joints"]["collar"], "neck_01");
  EXPECT_EQ(got["joints"]["head"], json({{"tail", "head"}})) << "a head bone without children ends at its tail";
  EXPECT_EQ(got["joints"]["left_hand"], json({{"tail", "hand_l"}}));
  EXPECT_EQ(got["joints"]["lower_neck"]["between"], json({"neck_01", "head"}));

  // Bad bodies: each a 4xx that says what is wrong.
  const std::vector<std::pair<json, std::string>> bad = {
      {json::object(), "the body is {"},  // the answer is JSON: the quotes come escaped
      {{{"bones", json::array()}}, "bones\\\" is empty"},
      {{{"bones", {{{"name", "a"}, {"parent", "b"}, {"head", {0, 0, 0}}, {"tail", {0, 1, 0}}}}}}, "no bone named b"},
      {{{"bones",
         {{{"name", "a"}, {"parent", "b"}, {"head", {0, 0, 0}}, {"tail", {0, 1, 0}}},
          {{"name", "b"}, {"parent", "a"}, {"head", {0, 0, 0}}, {"tail", {0, 1, 0}}}}}},
       "no bone is a root"},
      {{{"bones", {{{"name", "a"}, {"head", {0, "x", 0}}, {"tail", {0, 1, 0}}}}}},
       "bones[0].head must be three numbers"},
      {{{"bones", {{{"name", "a"}, {"head", {0, 1e30, 0}}, {"tail", {0, 1, 0}}}}}}, "within 10 km"},
      {{{"bones", {{{"name", "Bone"}, {"head", {0, 0, 0}}, {"tail", {0, 1, 0}}}}}}, "no name map fits"},
  };
  for (const auto& [body, words] : bad) {
    SCOPED_TRACE(body.dump());
    r = post(body);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << r->body;
    EXPECT_NE(r->body.find(words), std::string::npos) << r->body;
  }
  json many = json::array();
  for (size_t i = 0; i <= app::kMaxRigBones; ++i)
    many.push_back({{"name", "b" + std::to_string(i)}, {"head", {0, 0, 0}}, {"tail", {0, 1, 0}}});
  r = post({{"bones", many}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413) << r->body;
  r = server.client().Get("/api/rig_map");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405) << r->body;
}

TEST(BlenderAddonApiTest, NameMapsAndApiVersion) {
  ServerProcess server(sample_file());
  ASSERT_GT(server.port(), 0) << server.log();
  auto r = server.client().Get("/api/database");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["api_version"].get<int>(), app::kApiVersion);
  r = server.client().Get("/api/name_maps");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json maps = json::parse(r->body)["maps"];
  const auto& builtin = indexer::builtin_name_maps();
  ASSERT_EQ(maps.size(), builtin.size());
  for (size_t m = 0; m < builtin.size(); ++m) {
    EXPECT_EQ(maps[m]["name"].get<std::string>(), builtin[m].name);
    EXPECT_EQ(maps[m]["anchor"].get<std::string>(), builtin[m].name == "cmu-asf" ? "tail" : "head");
    ASSERT_EQ(maps[m]["joints"].size(), static_cast<size_t>(core::kJoints));
    for (int j = 0; j < core::kJoints; ++j) {
      const json& p = maps[m]["joints"][core::kJointName[j]];
      const indexer::MapPoint& want = builtin[m].joints[j];
      if (want.toward.empty()) {
        EXPECT_EQ(p.get<std::string>(), want.from);
      } else {
        EXPECT_EQ(p["between"][0].get<std::string>(), want.from);
        EXPECT_EQ(p["between"][1].get<std::string>(), want.toward);
        EXPECT_FLOAT_EQ(p["at"].get<float>(), want.at);
      }
    }
  }
  EXPECT_EQ(maps[3]["joints"]["left_hand_dummy"].get<std::string>(), "LeftHand");  // mixamo
}

// Blender's z up from the server's y up: (x, y, z) -> (x, -z, y), then the armature
// object's turn (the test's armature is turned 30 degrees about z).
glm::vec3 to_world(const glm::vec3& p, const glm::mat3& turn) { return turn * glm::vec3(p.x, -p.z, p.y); }

double angle_deg(glm::vec3 a, glm::vec3 b) {
  return glm::degrees(std::acos(std::clamp<double>(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0)));
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= a.size(), mb /= b.size();
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

glm::vec3 head(const json& frame, const char* bone) {
  const json& h = frame.at(bone);
  return {h[0].get<float>(), h[1].get<float>(), h[2].get<float>()};
}

struct Limb {
  const char *from, *to;  // bone heads (or "NAME@tail") in the armature
  int a, b;               // standard joints
};

// Every limb of the armature points where the blend's does, on every frame (Blender's own
// pose evaluation of the keyed action against the server's forward kinematics).
void expect_limbs_follow(const json& rec, const json& anim, const std::vector<Limb>& limbs, const char* what) {
  const int frames = anim["frame_count"].get<int>();
  ASSERT_EQ(rec["frames"].size(), static_cast<size_t>(frames)) << what;
  EXPECT_TRUE(rec["rest_kept"].get<bool>()) << what;
  glm::mat3 turn;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) turn[k][i] = rec["matrix_world"][i][k].get<float>();
  double worst = 0;
  for (int f = 0; f < frames; ++f) {
    const json& got = rec["frames"][f];
    const json& p = anim["positions"][f];
    for (const Limb& l : limbs) {
      const glm::vec3 a = head(got, l.from), b = head(got, l.to);
      const double e = angle_deg(b - a, to_world(joint(p, l.b) - joint(p, l.a), turn));
      worst = std::max(worst, e);
      EXPECT_LT(e, 1.0) << what << ": " << l.from << " frame " << f;
    }
  }
  std::printf("%s: largest limb direction error over %d frames: %.3f degrees\n", what, frames, worst);
}

// Runs tests/blender/SCRIPT in Blender with the add-on's zip, as a user gets it, installed
// into user folders of `dir`'s: `ZIP args...`; Blender's output (a test failure when it fails).
std::string run_addon_script(const TempDir& dir, const std::string& script, const std::string& args) {
  auto run = [](const std::string& cmd, int& rc) {
    std::string output;
    FILE* pipe = ::popen((cmd + " 2>&1").c_str(), "r");
    if (pipe == nullptr) return output;
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) output.append(buf, n);
    rc = ::pclose(pipe);
    return output;
  };
  int rc = -1;
  const std::string zip =
      run("bash " + q(source_dir() / "scripts" / "blender-addon.sh") + " " + q(dir / "sketch2mocap.zip"), rc);
  EXPECT_EQ(rc, 0) << zip;
  const std::string output =
      run("BLENDER_USER_CONFIG=" + q(dir / "config") + " BLENDER_USER_SCRIPTS=" + q(dir / "scripts") +
              " blender --background --factory-startup --python-exit-code 1 " + "--python " +
              q(source_dir() / "tests" / "blender" / script) + " -- " + q(dir / "sketch2mocap.zip") + " " + args,
          rc);
  EXPECT_EQ(rc, 0) << output;
  return output;
}

TEST(BlenderAddonTest, SearchesTheDrawnStrokesAndAppliesTheTopResultToAMixamoArmature) {
  // scripts/install-deps.sh installs Debian's Blender; CI sets S2M_REQUIRE_BLENDER so that
  // a missing one fails instead of skipping.
  if (!blender_on_path()) GTEST_SKIP() << "skipped: blender is not on PATH (install Blender to test the add-on)";
  ServerProcess server(sample_file());
  ASSERT_GT(server.port(), 0) << server.log();
  TempDir dir;
  const std::filesystem::path sketch = source_dir() / "data" / "sketches" / "walk.json";
  const std::string url = "http://127.0.0.1:" + std::to_string(server.port());
  const std::string output = run_addon_script(dir, "addon_check.py", url + " " + q(sketch) + " " + q(dir / "out.json"));
  ASSERT_NE(output.find("S2M_ADDON_CHECK done"), std::string::npos) << output;
  const json out = json::parse(slurp(dir / "out.json"));

  // Installed from the zip into the test's user folder, not run from the source tree.
  EXPECT_NE(out["installed"].get<std::string>().find((dir / "scripts").string()), std::string::npos)
      << out["installed"];

  // The errors a user can act on.
  EXPECT_EQ(out["nothing_drawn"]["result"], "CANCELLED");
  EXPECT_NE(out["nothing_drawn"]["status"].get<std::string>().find("Nothing drawn"), std::string::npos)
      << out["nothing_drawn"];
  EXPECT_EQ(out["no_server"]["result"], "CANCELLED");
  EXPECT_NE(out["no_server"]["status"].get<std::string>().find("No sketch2mocap server"), std::string::npos)
      << out["no_server"];
  EXPECT_NE(out["no_server"]["status"].get<std::string>().find("sketch2mocap serve DATABASE.s2m"), std::string::npos)
      << out["no_server"];
  EXPECT_EQ(out["other_version"]["result"], "CANCELLED");
  EXPECT_NE(out["other_version"]["status"].get<std::string>().find("API version 999"), std::string::npos)
      << out["other_version"];
  EXPECT_NE(out["no_version"]["status"].get<std::string>().find("older than this add-on"), std::string::npos)
      << out["no_version"];
  EXPECT_EQ(out["apply_odd"]["result"], "CANCELLED");
  EXPECT_NE(out["apply_odd"]["status"].get<std::string>().find("match none of the name maps"), std::string::npos)
      << out["apply_odd"];

  // The strokes went out as drawn (any order, some reversed), through the camera onto
  // the canvas they were drawn on, without parts.
  const json& sent = out["sent"];
  ASSERT_EQ(sent["poses"][0]["strokes"].size(), out["drawn"].size());
  EXPECT_EQ(sent["width"].get<int>(), 800);
  EXPECT_EQ(sent["height"].get<int>(), 600);
  EXPECT_EQ(sent.value("vary_actions", 0), 4) << "the add-on's \"Vary actions\" is on by default";
  for (size_t s = 0; s < out["drawn"].size(); ++s) {
    const json& a = out["drawn"][s];
    const json& b = sent["poses"][0]["strokes"][s];
    EXPECT_FALSE(b.contains("part"));
    ASSERT_EQ(a.size(), b["points"].size());
    for (size_t i = 0; i < a.size(); ++i)
      for (int k = 0; k < 2; ++k)
        EXPECT_NEAR(a[i][k].get<double>(), b["points"][i][k].get<double>(), 0.02) << "stroke " << s << " point " << i;
  }
  // A Grease Pencil object's stroke joins them, through its transform: world x 0.5..0.9,
  // z 0.25 on a 4 m wide orthographic view of 800 x 600 centred at z = 1.
  ASSERT_EQ(out["gp_object"]["strokes"].get<size_t>(), out["drawn"].size() + 1);
  const json& last = out["gp_object"]["last"];
  EXPECT_NEAR(last[0][0].get<double>(), 500, 0.02);
  EXPECT_NEAR(last[1][0].get<double>(), 580, 0.02);
  EXPECT_NEAR(last[0][1].get<double>(), 450, 0.02);
  // The list shows the server's ranking of that sketch; the walk sketch finds walk.
  auto r = server.client().Post("/api/query", sent.dump(), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json want = json::parse(r->body)["poses"][0]["results"];
  EXPECT_EQ(out["search"]["result"], "FINISHED") << out["search"];
  ASSERT_EQ(out["results"].size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(out["results"][i]["clip"], want[i]["clip"]);
    EXPECT_EQ(out["results"][i]["description"], want[i]["description"]);
    EXPECT_NEAR(out["results"][i]["score"].get<double>(), want[i]["score"].get<double>(), 1e-6);
    // The estimated pose error as the server gave it (the database has an error model).
    ASSERT_TRUE(want[i]["error_estimate_deg"].is_number()) << want[i];
    EXPECT_NEAR(out["results"][i]["error"].get<double>(), want[i]["error_estimate_deg"].get<double>(), 1e-3);
  }
  ASSERT_FALSE(want.empty());
  EXPECT_EQ(want[0]["clip"], "walk");
  // Picking it previews it: the clip's frames around the matched time.
  EXPECT_EQ(out["preview"]["clip"], want[0]["clip"]) << out["preview"];
  EXPECT_GT(out["preview"]["frames"].get<int>(), 30);
  EXPECT_NEAR(out["preview"]["first"].get<int>(), std::max(0.0, (want[0]["time"].get<double>() - 1) * 30), 1.01);

  // Apply: the range around the top result, blended by the server; the action on the
  // Mixamo armature has one key per blended frame.
  EXPECT_EQ(out["apply_mixamo"]["result"], "FINISHED") << out["apply_mixamo"];
  EXPECT_NE(out["apply_mixamo"]["status"].get<std::string>().find("mixamo names"), std::string::npos)
      << out["apply_mixamo"];
  const json& timeline = out["timeline"];
  ASSERT_EQ(timeline["ranges"].size(), 1u);
  EXPECT_EQ(timeline["ranges"][0]["clip"], want[0]["clip"]);
  r = server.client().Post("/api/blend?format=json", timeline.dump(), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json anim = json::parse(r->body);
  const int frames = anim["frame_count"].get<int>();
  ASSERT_GT(frames, 30);
  const json& mix = out["mixamo"];
  EXPECT_EQ(mix["action"], "sketch2mocap");
  ASSERT_EQ(mix["frame_range"].size(), 2u);
  EXPECT_EQ(std::lround(mix["frame_range"][1].get<double>() - mix["frame_range"][0].get<double>()) + 1, frames);
  ASSERT_EQ(mix["frames"].size(), static_cast<size_t>(frames));
  glm::mat3 turn;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) turn[k][i] = mix["matrix_world"][i][k].get<float>();
  using namespace core;
  expect_limbs_follow(mix, anim,
                      {{"LeftArm", "LeftForeArm", kLeftShoulder, kLeftElbow},
                       {"LeftForeArm", "LeftHand", kLeftElbow, kLeftHandDummy},
                       {"LeftHand", "LeftHandMiddle1", kLeftHandDummy, kLeftHand},
                       {"RightArm", "RightForeArm", kRightShoulder, kRightElbow},
                       {"RightForeArm", "RightHand", kRightElbow, kRightHandDummy},
                       {"LeftUpLeg", "LeftLeg", kLeftHip, kLeftKnee},
                       {"LeftLeg", "LeftFoot", kLeftKnee, kLeftFoot},
                       {"RightUpLeg", "RightLeg", kRightHip, kRightKnee},
                       {"RightLeg", "RightFoot", kRightKnee, kRightFoot},
                       {"LeftUpLeg", "RightUpLeg", kLeftHip, kRightHip},
                       {"Spine", "Spine2", kLowerSpine, kUpperSpine},
                       {"LeftArm", "RightArm", kLeftShoulder, kRightShoulder},
                       {"Neck", "HeadTop_End", kCollar, kHead}},
                      "mixamo");
  std::vector<double> hand_fwd, hand_fwd_clip, hand_up, hand_up_clip;
  const glm::vec3 fwd = turn * glm::vec3(0, -1, 0);
  for (int f = 0; f < frames; ++f) {
    const json& got = mix["frames"][f];
    const json& p = anim["positions"][f];
    // The hand relative to the hips, forward and up: the armature's and the clip's.
    const glm::vec3 h = head(got, "LeftHand") - head(got, "Hips");
    const glm::vec3 hc = to_world(joint(p, kLeftHandDummy) - joint(p, kPelvis), turn);
    hand_fwd.push_back(glm::dot(h, fwd));
    hand_fwd_clip.push_back(glm::dot(hc, fwd));
    hand_up.push_back(h.z);
    hand_up_clip.push_back(hc.z);
  }
  const auto [lo, hi] = std::minmax_element(hand_fwd_clip.begin(), hand_fwd_clip.end());
  EXPECT_GT(*hi - *lo, 0.1) << "the walk swings its hand";
  EXPECT_GT(correlation(hand_fwd, hand_fwd_clip), 0.99);
  EXPECT_GT(correlation(hand_up, hand_up_clip), 0.95);
  // The hips travel as the clip's pelvis, scaled by the legs (the armature's 0.85 m to
  // the clip's), from where the armature's hips rest, its origin the floor.
  const json& f0 = mix["frames"][0];
  const double leg = glm::length(head(f0, "LeftLeg") - head(f0, "LeftUpLeg")) +
                     glm::length(head(f0, "LeftFoot") - head(f0, "LeftLeg"));
  const json& p0 = anim["positions"][0];
  const double clip_leg = glm::length(joint(p0, kLeftKnee) - joint(p0, kLeftHip)) +
                          glm::length(joint(p0, kLeftFoot) - joint(p0, kLeftKnee));
  EXPECT_NEAR(leg, 0.85, 0.005);
  const float s = static_cast<float>(leg / clip_leg);
  glm::vec3 origin;
  for (int i = 0; i < 3; ++i) origin[i] = mix["matrix_world"][i][3].get<float>();
  const glm::vec3 c0(joint(p0, kPelvis).x, -joint(p0, kPelvis).z, 0.0f);
  double travelled = 0;
  for (int f = 0; f < frames; ++f) {
    const glm::vec3 c = joint(anim["positions"][f], kPelvis);
    // The armature's hips rest at x = y = 0 of its space.
    const glm::vec3 local = s * (glm::vec3(c.x, -c.z, 0) - c0) + glm::vec3(0, 0, s * c.y);
    const glm::vec3 want_hips = origin + turn * local;
    EXPECT_LT(glm::length(head(mix["frames"][f], "Hips") - want_hips), 1e-3) << "frame " << f;
    travelled = std::max<double>(travelled, glm::length(c - joint(p0, kPelvis)));
  }
  EXPECT_GT(travelled, 0.5) << "the walk travels";

  // The CMU BVH naming, its head an end site (the Head bone's tail), turned the other way.
  EXPECT_EQ(out["cmu"]["apply"]["result"], "FINISHED") << out["cmu"]["apply"];
  EXPECT_NE(out["cmu"]["apply"]["status"].get<std::string>().find("cmu-bvh-cgspeed names"), std::string::npos)
      << out["cmu"]["apply"];
  expect_limbs_follow(out["cmu"], anim,
                      {{"LeftArm", "LeftForeArm", kLeftShoulder, kLeftElbow},
                       {"LeftForeArm", "LeftHand", kLeftElbow, kLeftHandDummy},
                       {"LeftHand", "LeftFingerBase", kLeftHandDummy, kLeftHand},
                       {"RightForeArm", "RightHand", kRightElbow, kRightHandDummy},
                       {"LeftUpLeg", "LeftLeg", kLeftHip, kLeftKnee},
                       {"RightLeg", "RightFoot", kRightKnee, kRightFoot},
                       {"LeftUpLeg", "RightUpLeg", kLeftHip, kRightHip},
                       {"Spine", "Spine1", kLowerSpine, kCollar},  // Spine1 is the collar; the upper spine half way up
                       {"Neck", "Neck1", kCollar, kLowerNeck},
                       {"Head", "Head@tail", kUpperNeck, kHead}},
                      "cmu-bvh-cgspeed");

  // Nothing selected: a new armature of our 27 joints, from Blender's BVH importer.
  EXPECT_EQ(out["apply_new"]["result"], "FINISHED") << out["apply_new"];
  EXPECT_EQ(out["new"]["armatures"].get<int>(), 1);
  EXPECT_EQ(out["new"]["bones"].get<int>(), 27);
  EXPECT_EQ(std::lround(out["new"]["frame_range"][1].get<double>() - out["new"]["frame_range"][0].get<double>()) + 1,
            frames);
  // That one selected, Apply retargets with our own names.
  EXPECT_NE(out["ours"]["apply"]["status"].get<std::string>().find("sketch2mocap names"), std::string::npos)
      << out["ours"]["apply"];
  expect_limbs_follow(out["ours"], anim,
                      {{"left_shoulder", "left_elbow", kLeftShoulder, kLeftElbow},
                       {"left_elbow", "left_hand_dummy", kLeftElbow, kLeftHandDummy},
                       {"right_elbow", "right_hand_dummy", kRightElbow, kRightHandDummy},
                       {"left_hip", "left_knee", kLeftHip, kLeftKnee},
                       {"right_knee", "right_foot", kRightKnee, kRightFoot},
                       {"lower_spine", "upper_spine", kLowerSpine, kUpperSpine},
                       {"upper_neck", "head", kUpperNeck, kHead}},
                      "sketch2mocap");
}

// The characters users import, as Blender's importers bring them in: Mixamo's FBX (the
// armature object turned 90 degrees about x at scale 0.01), three.js's Soldier glTF (its
// HeadTop_End an Empty, not a bone: no shipped map fits) and Unreal's mannequin FBX (no
// shipped map: the server's /api/rig_map maps it). Apply puts the searched walk on each,
// upright at the character's own height (hips over the feet within 15% of its rest), its
// left foot on the walk's left.
TEST(BlenderAddonTest, AppliesTheWalkOntoCharactersAsBlenderImportsThem) {
  if (!blender_on_path()) GTEST_SKIP() << "skipped: blender is not on PATH (install Blender to test the add-on)";
  if (shared_mocap().empty()) GTEST_SKIP() << "skipped: ../shared is absent (the rigs are ../shared/rigs)";
  const std::filesystem::path rigs = shared_mocap().parent_path() / "rigs";
  struct Rig {
    std::string file;
    std::vector<std::string> hips, head, left_foot, right_foot;  // bone names, any of
  };
  const std::vector<Rig> want = {
      {"mixamo-fbx/Samba Dancing.fbx",
       {"mixamorig:Hips"},
       {"mixamorig:Head"},
       {"mixamorig:LeftFoot"},
       {"mixamorig:RightFoot"}},
      {"threejs-glb/Soldier.glb",
       {"mixamorig:Hips", "mixamorigHips"},
       {"mixamorig:Head", "mixamorigHead"},
       {"mixamorig:LeftFoot", "mixamorigLeftFoot"},
       {"mixamorig:RightFoot", "mixamorigRightFoot"}},
      {"unreal-fbx/ThirdPersonWalk.FBX", {"pelvis"}, {"head"}, {"foot_l"}, {"foot_r"}},
  };
  std::string files;
  for (const Rig& r : want) {
    if (!std::filesystem::exists(rigs / r.file)) GTEST_SKIP() << "skipped: " << (rigs / r.file) << " is absent";
    files += " " + q(rigs / r.file);
  }
  ServerProcess server(sample_file());
  ASSERT_GT(server.port(), 0) << server.log();
  TempDir dir;
  const std::string url = "http://127.0.0.1:" + std::to_string(server.port());
  const std::string output = run_addon_script(
      dir, "addon_real_rigs.py",
      url + " " + q(source_dir() / "data" / "sketches" / "walk.json") + " " + q(dir / "out.json") + files);
  ASSERT_NE(output.find("S2M_ADDON_RIGS done"), std::string::npos) << output;
  const json out = json::parse(slurp(dir / "out.json"));
  ASSERT_FALSE(out["timeline"]["ranges"].empty()) << out["search"];

  for (const Rig& rig : want) {
    SCOPED_TRACE(rig.file);
    const json& rec = out["rigs"][(rigs / rig.file).string()];
    ASSERT_TRUE(rec.is_object()) << out["rigs"].dump().substr(0, 2000);
    // The walk as the server blends it at the scene's rate then: its feet, to compare sides with.
    auto r = server.client().Post("/api/blend?format=json", rec["timeline"].dump(), "application/json");
    ASSERT_TRUE(r && r->status == 200) << (r ? r->body : "no answer");
    const json anim = json::parse(r->body);
    EXPECT_NE(rec["status"].get<std::string>().find("retargeted onto"), std::string::npos) << rec["status"];
    ASSERT_EQ(rec["frames"].size(), anim["positions"].size()) << rec["status"];
    auto bone = [&](const json& pose, const std::vector<std::string>& names) {
      for (const std::string& n : names)
        if (pose.contains(n)) return head(pose, n.c_str());
      ADD_FAILURE() << "no bone " << names[0] << " in " << pose.dump().substr(0, 400);
      return glm::vec3(NAN);
    };
    const json& rest = rec["rest"];
    const float rest_hips =
        bone(rest, rig.hips).z - std::min(bone(rest, rig.left_foot).z, bone(rest, rig.right_foot).z);
    EXPECT_GT(rest_hips, 0.7f) << "the imported character's hips over its feet at rest, metres";
    float lo = INFINITY, hi = -INFINITY;
    int left_on_left = 0;
    const size_t frames = rec["frames"].size();
    for (size_t f = 0; f < frames; ++f) {
      const json& p = rec["frames"][f];
      const glm::vec3 hips = bone(p, rig.hips), lf = bone(p, rig.left_foot), rf = bone(p, rig.right_foot);
      EXPECT_GT(bone(p, rig.head).z, hips.z + 0.3f * rest_hips) << "upright at frame " << f;
      const float over = hips.z - std::min(lf.z, rf.z);
      lo = std::min(lo, over), hi = std::max(hi, over);
      // The walk's left-minus-right foot, in Blender's axes (the armature's heading is the world's).
      const json& a = anim["positions"][f];
      const glm::vec3 d = joint(a, core::kLeftFoot) - joint(a, core::kRightFoot);
      const glm::vec3 walk(d.x, -d.z, d.y), got = lf - rf;
      if (glm::dot(glm::vec2(walk), glm::vec2(got)) > 0) ++left_on_left;
    }
    EXPECT_GT(lo, 0.85f * rest_hips) << "hips over the feet, metres (rest " << rest_hips << ")";
    EXPECT_LT(hi, 1.15f * rest_hips) << "hips over the feet, metres (rest " << rest_hips << ")";
    EXPECT_GE(left_on_left, static_cast<int>(0.9 * frames)) << "frames with the left foot on the walk's left";
    std::printf("%s: %s; hips over the feet %.3f-%.3f m (rest %.3f m), left foot on the left in %d of %zu frames\n",
                rig.file.c_str(), rec["status"].get<std::string>().c_str(), lo, hi, rest_hips, left_on_left, frames);
  }
}

}  // namespace
}  // namespace s2m::testing
