// Other rigs: name maps built for skeletons in each naming convention (written here,
// not copied from anywhere), BVH position channels as Blender reads them, and FBX and
// glTF through assimp (Blender converts one of our BVH files to FBX; a glTF written
// by tests/data/make_gltf.py is committed for machines without Blender).

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtx/euler_angles.hpp>
#include <glm/gtx/quaternion.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "indexer/builder.h"
#include "indexer/collection.h"
#include "indexer/name_map.h"
#include "indexer/readers.h"
#include "indexer/text.h"
#include "tests/test_util.h"

namespace s2m::indexer {
namespace {

namespace fs = std::filesystem;
using core::kJoints;
using testing::run_blender;
using testing::TempDir;
using testing::write_text;

// ---- skeletons in each convention -----------------------------------------------

// One joint of a rig; a name "" is an End Site of the parent.
struct J {
  std::string name;
  int parent;
  glm::vec3 offset;
};

// The names a rig uses for each part; "" leaves the part out. Index 0 is the left side.
struct Names {
  std::string convention;
  std::string root;  // a joint at the floor above the hips ("joint_Root", Unreal's "root")
  std::string hips;
  std::vector<std::string> spine;  // from the hips up to the chest (the last)
  std::vector<std::string> neck;   // from the chest up to the head's base (the last)
  std::string head_top;            // a joint at the head's top, else an end site
  std::string clavicle[2], upper_arm[2], forearm[2], hand[2], finger[2];
  std::string thigh[2], shin[2], foot[2], toe[2];
  std::string arm_twist[2], leg_twist[2];  // joints off the main chain (Unreal)
  bool ik_bones = false;                   // Unreal's ik_foot_root under the root
  bool left_is_minus_x = false;            // the rest pose faces the other way: names must tell the sides
  std::string prefix;                      // "mixamorig:"
  float heading = 0;                       // degrees the whole rest pose is turned about y
};

// A T-pose in centimetres, y up, 1.8 m tall.
std::vector<J> make_rig(const Names& n) {
  std::vector<J> j;
  auto add = [&](const std::string& name, int parent, glm::vec3 off) {
    j.push_back({name.empty() ? "" : n.prefix + name, parent, off});
    return static_cast<int>(j.size()) - 1;
  };
  const glm::mat3 turn = glm::mat3(glm::rotate(glm::mat4(1.0f), glm::radians(n.heading), glm::vec3(0, 1, 0)));
  int hips;
  if (!n.root.empty()) {
    const int root = add(n.root, -1, {0, 0, 0});
    hips = add(n.hips, root, {0, 95, 0});
    if (n.ik_bones) {
      const int ik = add("ik_foot_root", root, {0, 0, 0});
      add("ik_foot_l", ik, {9, 7, 0});
      add("", static_cast<int>(j.size()) - 1, {0, 0, 5});
      add("ik_foot_r", ik, {-9, 7, 0});
      add("", static_cast<int>(j.size()) - 1, {0, 0, 5});
    }
  } else {
    hips = add(n.hips, -1, {0, 95, 0});
  }
  int chest = hips;
  for (const std::string& s : n.spine) chest = add(s, chest, {0, 45.0f / n.spine.size(), 0});
  int head = chest;
  for (size_t i = 0; i < n.neck.size(); ++i)
    head = add(n.neck[i], head, {0, i == 0 ? 10.0f : 10.0f / (n.neck.size() - 1), 0});
  if (n.head_top.empty()) {
    add("", head, {0, 20, 0});
  } else {
    add("", add(n.head_top, head, {0, 20, 0}), {0, 0, 0});
  }
  for (int s = 0; s < 2; ++s) {
    const float x = (s == 0) != n.left_is_minus_x ? 1.0f : -1.0f;
    int p = chest;
    glm::vec3 off(x * 17, 8, 0);
    if (!n.clavicle[s].empty()) p = add(n.clavicle[s], chest, {x * 3, 8, 0}), off = {x * 14, 0, 0};
    const int upper = add(n.upper_arm[s], p, off);
    if (!n.arm_twist[s].empty()) add("", add(n.arm_twist[s], upper, {x * 14, 0, 0}), {x * 2, 0, 0});
    const int fore = add(n.forearm[s], upper, {x * 28, 0, 0});
    const int hand = add(n.hand[s], fore, {x * 25, 0, 0});
    if (n.finger[s].empty()) {
      add("", hand, {x * 9, 0, 0});
    } else {
      add("", add(n.finger[s], hand, {x * 9, 0, 0}), {x * 4, 0, 0});
    }
    const int thigh = add(n.thigh[s], hips, {x * 9, -5, 0});
    if (!n.leg_twist[s].empty()) add("", add(n.leg_twist[s], thigh, {0, -20, 0}), {0, -2, 0});
    const int shin = add(n.shin[s], thigh, {0, -42, 0});
    const int foot = add(n.foot[s], shin, {0, -42, 0});
    if (n.toe[s].empty()) {
      add("", foot, {0, -6, 15});
    } else {
      add("", add(n.toe[s], foot, {0, -6, 12}), {0, 0, 5});
    }
  }
  for (J& x : j) x.offset = turn * x.offset;
  return j;
}

// Rotation channels (Z X Y order, degrees) of each frame for joints named in `turns`.
using Turns = std::map<std::string, std::vector<glm::vec3>>;

// The rig as a BVH: CHANNELS 6 on every joint when `six` (their position channels say
// `position_scale` times the OFFSET), else on the root only; `frames` frames in which the
// root moves and turns and the joints in `turns` turn.
std::string write_bvh(const std::vector<J>& rig, bool six, int frames, const Turns& turns, float position_scale = 1) {
  std::string s = "HIERARCHY\n";
  std::vector<int> depth(rig.size(), 0);
  std::vector<int> order;  // joints with channels, in file order
  // Children in the order they were added; the file nests them depth first.
  std::vector<std::vector<int>> kids(rig.size());
  for (size_t i = 1; i < rig.size(); ++i) kids[static_cast<size_t>(rig[i].parent)].push_back(static_cast<int>(i));
  auto emit = [&](auto&& self, int i, int d) -> void {
    const J& jt = rig[static_cast<size_t>(i)];
    const std::string pad(static_cast<size_t>(d) * 2, ' ');
    char off[128];
    std::snprintf(off, sizeof off, "OFFSET %g %g %g\n", jt.offset.x, jt.offset.y, jt.offset.z);
    if (jt.name.empty()) {
      s += pad + "End Site\n" + pad + "{\n" + pad + "  " + off + pad + "}\n";
      return;
    }
    s += pad + (i == 0 ? "ROOT " : "JOINT ") + jt.name + "\n" + pad + "{\n" + pad + "  " + off;
    s += pad + (i == 0 || six ? "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                              : "  CHANNELS 3 Zrotation Xrotation Yrotation\n");
    order.push_back(i);
    for (int k : kids[static_cast<size_t>(i)]) self(self, k, d + 1);
    s += pad + "}\n";
  };
  emit(emit, 0, 0);
  s += "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.0333333\n";
  for (int f = 0; f < frames; ++f) {
    for (int i : order) {
      const J& jt = rig[static_cast<size_t>(i)];
      glm::vec3 p = jt.offset * position_scale;
      if (i == 0) p = jt.offset + glm::vec3(4.0f * f, 2.0f * f, -3.0f * f);
      if (i == 0 || six) s += std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + " ";
      glm::vec3 r(0.0f);
      std::string bare = jt.name.substr(jt.name.rfind(':') == std::string::npos ? 0 : jt.name.rfind(':') + 1);
      if (auto it = turns.find(bare); it != turns.end()) r = it->second[static_cast<size_t>(f) % it->second.size()];
      if (i == 0) r += glm::vec3(0, 0, 25.0f * f);
      s += std::to_string(r.x) + " " + std::to_string(r.y) + " " + std::to_string(r.z) + " ";
    }
    s += "\n";
  }
  return s;
}

// What a standard joint should be on a rig: a joint (or "X_End" end site), or a point part way.
struct Want {
  Want() = default;
  Want(std::string f, std::string t = {}, float a = 0) : from(std::move(f)), toward(std::move(t)), at(a) {}  // NOLINT
  std::string from, toward;
  float at = 0;
};

// The joints each convention's map should pick, derived from its names as the method's
// standard skeleton defines them (see indexer/name_map.cc for the shipped maps).
std::array<Want, kJoints> expected_map(const Names& n) {
  std::array<Want, kJoints> w;
  auto end_of = [&](const std::string& last) { return last + "_End"; };
  w[core::kPelvis] = {n.hips};
  // The spine between the hips and the collar (the neck's base).
  if (n.spine.size() >= 2) {
    w[core::kLowerSpine] = {n.spine.front()};
    w[core::kUpperSpine] = {n.spine.back()};
  } else {
    w[core::kLowerSpine] = {n.hips, n.spine[0], 0.5f};
    w[core::kUpperSpine] = {n.spine[0]};
  }
  w[core::kCollar] = {n.neck[0]};
  const std::string top = n.head_top.empty() ? end_of(n.neck.back()) : n.head_top;
  w[core::kHead] = {top};
  if (n.neck.size() >= 3) {
    w[core::kLowerNeck] = {n.neck[1]};
    w[core::kUpperNeck] = {n.neck.back()};
  } else {
    const std::string& base = n.neck.size() == 2 ? n.neck[1] : top;
    w[core::kLowerNeck] = {n.neck[0], base, 0.333f};
    w[core::kUpperNeck] = {n.neck[0], base, 0.667f};
  }
  for (int s = 0; s < 2; ++s) {
    w[s ? core::kRightHip : core::kLeftHip] = {n.thigh[s]};
    w[s ? core::kRightKnee : core::kLeftKnee] = {n.shin[s]};
    w[s ? core::kRightFoot : core::kLeftFoot] = {n.foot[s]};
    w[s ? core::kRightShoulder : core::kLeftShoulder] = {n.upper_arm[s]};
    w[s ? core::kRightElbow : core::kLeftElbow] = {n.forearm[s]};
    w[s ? core::kRightHandDummy : core::kLeftHandDummy] = {n.hand[s]};
    w[s ? core::kRightHand : core::kLeftHand] = {n.finger[s].empty() ? end_of(n.hand[s]) : n.finger[s]};
  }
  return w;
}

std::string bare(const std::string& name) {
  const size_t c = name.rfind(':');
  return c == std::string::npos ? name : name.substr(c + 1);
}

Names unity_names() {
  Names n;
  n.convention = "Unity humanoid";
  n.root = "joint_Root";
  n.hips = "Hips";
  n.spine = {"Spine", "Chest"};
  n.neck = {"Neck", "Head"};
  const char* side[2] = {"_L", "_R"};
  for (int s = 0; s < 2; ++s) {
    const std::string x = side[s];
    n.clavicle[s] = "Shoulder" + x, n.upper_arm[s] = "UpperArm" + x, n.forearm[s] = "LowerArm" + x;
    n.hand[s] = "Hand" + x, n.thigh[s] = "UpperLeg" + x, n.shin[s] = "LowerLeg" + x, n.foot[s] = "Foot" + x;
    n.toe[s] = "Toes" + x;
  }
  return n;
}

std::vector<Names> conventions() {
  std::vector<Names> all;
  all.push_back(unity_names());
  {
    Names n;  // Mixamo, with its namespace, without the finger bones the shipped map wants
    n.convention = "Mixamo (mixamorig:, no fingers)";
    n.prefix = "mixamorig:";
    n.hips = "Hips";
    n.spine = {"Spine", "Spine1", "Spine2"};
    n.neck = {"Neck", "Head"};
    n.head_top = "HeadTop_End";
    for (int s = 0; s < 2; ++s) {
      const std::string x = s ? "Right" : "Left";
      n.clavicle[s] = x + "Shoulder", n.upper_arm[s] = x + "Arm", n.forearm[s] = x + "ForeArm";
      n.hand[s] = x + "Hand", n.thigh[s] = x + "UpLeg", n.shin[s] = x + "Leg", n.foot[s] = x + "Foot";
      n.toe[s] = x + "ToeBase";
    }
    all.push_back(n);
  }
  {
    Names n;  // Unreal's mannequin, facing the other way, with twist and IK bones
    n.convention = "Unreal mannequin";
    n.root = "root";
    n.hips = "pelvis";
    n.spine = {"spine_01", "spine_02", "spine_03"};
    n.neck = {"neck_01", "head"};
    n.ik_bones = true;
    n.left_is_minus_x = true;
    for (int s = 0; s < 2; ++s) {
      const std::string x = s ? "_r" : "_l";
      n.clavicle[s] = "clavicle" + x, n.upper_arm[s] = "upperarm" + x, n.forearm[s] = "lowerarm" + x;
      n.hand[s] = "hand" + x, n.finger[s] = "middle_01" + x, n.thigh[s] = "thigh" + x, n.shin[s] = "calf" + x;
      n.foot[s] = "foot" + x, n.toe[s] = "ball" + x;
      n.arm_twist[s] = "upperarm_twist_01" + x, n.leg_twist[s] = "thigh_twist_01" + x;
    }
    all.push_back(n);
  }
  {
    Names n;  // Biovision's own example skeleton
    n.convention = "Biovision";
    n.hips = "Hips";
    n.spine = {"Chest"};
    n.neck = {"Neck", "Head"};
    for (int s = 0; s < 2; ++s) {
      const std::string x = s ? "Right" : "Left";
      n.clavicle[s] = x + "Collar", n.upper_arm[s] = x + "UpArm", n.forearm[s] = x + "LowArm";
      n.hand[s] = x + "Hand", n.thigh[s] = x + "UpLeg", n.shin[s] = x + "LowLeg", n.foot[s] = x + "Foot";
    }
    all.push_back(n);
  }
  {
    Names n;  // a capture suit's export (Xsens MVN style)
    n.convention = "capture suit (MVN)";
    n.hips = "Pelvis";
    n.spine = {"L5", "L3", "T12", "T8"};
    n.neck = {"Neck", "Head"};
    for (int s = 0; s < 2; ++s) {
      const std::string x = s ? "Right" : "Left";
      n.clavicle[s] = x + "Shoulder", n.upper_arm[s] = x + "UpperArm", n.forearm[s] = x + "ForeArm";
      n.hand[s] = x + "Hand", n.thigh[s] = x + "UpperLeg", n.shin[s] = x + "LowerLeg", n.foot[s] = x + "Foot";
      n.toe[s] = x + "Toe";
    }
    all.push_back(n);
  }
  {
    Names n;  // Blender's .L/.R, facing the other way
    n.convention = "Blender .L/.R";
    n.hips = "spine";
    n.spine = {"spine.001", "spine.002", "spine.003"};
    n.neck = {"spine.004", "spine.005", "spine.006"};
    n.left_is_minus_x = true;
    for (int s = 0; s < 2; ++s) {
      const std::string x = s ? ".R" : ".L";
      n.clavicle[s] = "shoulder" + x, n.upper_arm[s] = "upper_arm" + x, n.forearm[s] = "forearm" + x;
      n.hand[s] = "hand" + x, n.thigh[s] = "thigh" + x, n.shin[s] = "shin" + x, n.foot[s] = "foot" + x;
      n.toe[s] = "toe" + x;
    }
    all.push_back(n);
  }
  {
    Names n;  // l_/r_ prefixes, joints named after what they are
    n.convention = "l_/r_ prefixes";
    n.hips = "pelvis";
    n.spine = {"spine", "chest"};
    n.neck = {"neck", "head"};
    for (int s = 0; s < 2; ++s) {
      const std::string x = s ? "r_" : "l_";
      n.clavicle[s] = x + "clavicle", n.upper_arm[s] = x + "shoulder", n.forearm[s] = x + "elbow";
      n.hand[s] = x + "wrist", n.thigh[s] = x + "hip", n.shin[s] = x + "knee", n.foot[s] = x + "ankle";
    }
    all.push_back(n);
  }
  {
    Names n;  // names that say nothing: the hierarchy and the rest pose decide everything
    n.convention = "meaningless names";
    n.hips = "j00";
    n.spine = {"j01", "j02"};
    n.neck = {"j03", "j04"};
    int k = 5;
    auto next = [&] {
      char b[8];
      std::snprintf(b, sizeof b, "j%02d", k++);
      return std::string(b);
    };
    for (int s = 0; s < 2; ++s) {
      n.clavicle[s] = next(), n.upper_arm[s] = next(), n.forearm[s] = next(), n.hand[s] = next();
      n.thigh[s] = next(), n.shin[s] = next(), n.foot[s] = next(), n.toe[s] = next();
    }
    all.push_back(n);
    n.convention = "meaningless names, facing 120 degrees round";
    n.heading = 120;
    all.push_back(n);
  }
  return all;
}

// Turns that bend every limb (degrees, Z X Y), different on the two sides.
Turns limb_turns(const Names& n) {
  Turns t;
  for (int s = 0; s < 2; ++s) {
    const float k = s ? -1.0f : 1.0f;
    t[n.thigh[s]] = {{0, 0, 0}, {10 * k, -40, 5}, {0, -70 + 20 * k, 0}};
    t[n.shin[s]] = {{0, 0, 0}, {0, 60, 0}, {0, 30 + 10 * k, 0}};
    t[n.upper_arm[s]] = {{0, 0, 0}, {-50 * k, 10, 20}, {-20 * k, 0, -30}};
    t[n.forearm[s]] = {{0, 0, 0}, {0, 0, 40 * k}, {0, 25, 60 * k}};
  }
  t[n.hips] = {{0, 0, 0}, {5, 10, 0}, {-5, 0, 15}};
  return t;
}

// The raw point a Want names, per frame, in metres (file units are centimetres).
glm::vec3 want_position(const Want& w, const RawSkeleton& sk, const std::vector<glm::vec3>& pos) {
  auto at = [&](const std::string& name) {
    for (size_t i = 0; i < sk.joints.size(); ++i)
      if (bare(sk.joints[i].name) == name) return pos[i];
    ADD_FAILURE() << "no joint " << name;
    return glm::vec3(0.0f);
  };
  const glm::vec3 a = at(w.from);
  return 0.01f * (w.toward.empty() ? a : a + w.at * (at(w.toward) - a));
}

TEST(AutoMapTest, EveryConventionGetsTheJointsItsNamesMean) {
  for (const Names& n : conventions()) {
    for (bool six : {false, true}) {
      SCOPED_TRACE(n.convention + (six ? ", 6 channels on every joint" : ""));
      const std::vector<J> rig = make_rig(n);
      const RawClip raw = parse_bvh(write_bvh(rig, six, 3, limb_turns(n)), n.convention + ".bvh");
      const ChosenMap chosen = choose_name_map(raw.skeleton, nullptr, raw.source);
      EXPECT_TRUE(chosen.built) << chosen.how;
      // Named conventions get their map from the names, meaningless names from the geometry.
      const bool named = n.convention.find("meaningless") == std::string::npos;
      EXPECT_NE(chosen.how.find(named ? "built from the names" : "built from the hierarchy"), std::string::npos)
          << chosen.how;
      const std::array<Want, kJoints> want = expected_map(n);
      for (int j = 0; j < kJoints; ++j) {
        const MapPoint& got = chosen.map.joints[static_cast<size_t>(j)];
        EXPECT_EQ(bare(got.from), want[j].from) << core::kJointName[j];
        EXPECT_EQ(bare(got.toward), want[j].toward) << core::kJointName[j];
        EXPECT_NEAR(got.at, want[j].at, 1e-6) << core::kJointName[j];
      }
      // The clip lands on those points in every frame: the legs and arms bend and the
      // root moves, and the standard skeleton replays it.
      const StandardClip clip = build_standard_clip(raw, {});
      EXPECT_EQ(clip.map_name, named ? "names" : "auto");
      std::vector<glm::vec3> pos;
      std::vector<glm::mat3> car;
      for (int f = 0; f < raw.frame_count; ++f) {
        raw_forward_kinematics(raw, f, pos, car);
        const auto p = clip.pose(f);
        for (int j = 0; j < kJoints; ++j)
          EXPECT_LT(glm::distance(p[j], want_position(want[j], raw.skeleton, pos)), 1e-4)
              << core::kJointName[j] << " frame " << f;
      }
      // Figures 1.8 m tall, standing on the floor in the rest pose.
      EXPECT_NEAR(clip.pose(0)[core::kHead].y - clip.pose(0)[core::kLeftFoot].y, 1.8 - 0.06, 1e-3);
    }
  }
}

// A studio's BVH release as Unity/Maya exporters write it: a joint_Root above the hips,
// 6 channels on every joint, and every joint's first child's OFFSET along the joint's own
// x axis, so the rest pose (every channel zero) lies flat along x and only the first
// frame's rotations make the figure stand. The map comes from the names, the rest from
// the first frame, and every frame lands where the same motion written the usual way does.
TEST(AutoMapTest, AStudioReleaseWithEveryBoneAlongXIsReadByItsNamesFromTheFirstFrame) {
  const Names names = unity_names();
  const std::vector<J> rig = make_rig(names);
  const int frames = 4;
  const RawClip usual = parse_bvh(write_bvh(rig, true, frames, limb_turns(names)), "usual.bvh");
  const StandardClip want = build_standard_clip(usual, {});

  // The world rotation of every joint at every frame, from the usual file's channels.
  const RawSkeleton& sk = usual.skeleton;
  const size_t n = sk.joints.size();
  std::vector<std::vector<glm::mat3>> world(static_cast<size_t>(frames), std::vector<glm::mat3>(n));
  for (int f = 0; f < frames; ++f)
    for (size_t i = 0; i < n; ++i) {
      const RawJoint& j = sk.joints[i];
      const float* v = usual.values.data() + static_cast<size_t>(f * sk.channel_count + j.first_channel);
      glm::mat3 local(1.0f);
      for (const RawRotation& r : j.rotations) {
        glm::vec3 axis(0.0f);
        axis[r.axis] = 1.0f;
        local = local * glm::mat3(glm::rotate(glm::mat4(1.0f), glm::radians(v[r.slot]), axis));
      }
      world[static_cast<size_t>(f)][i] =
          j.parent < 0 ? local : world[static_cast<size_t>(f)][static_cast<size_t>(j.parent)] * local;
    }
  // Each joint's rest turn Q takes x onto its first child's offset; the studio's joint is
  // the usual one turned by Q (world' = world Q), so its children's OFFSETs are Q^T offset.
  std::vector<glm::mat3> q(n, glm::mat3(1.0f));
  std::vector<int> first_child(n, -1);
  for (size_t i = n; i-- > 1;) first_child[static_cast<size_t>(sk.joints[i].parent)] = static_cast<int>(i);
  for (size_t i = 0; i < n; ++i) {
    const int c = first_child[i];
    if (c >= 0 && glm::length(sk.joints[static_cast<size_t>(c)].offset) > 0)
      q[i] =
          glm::mat3_cast(glm::rotation(glm::vec3(1, 0, 0), glm::normalize(sk.joints[static_cast<size_t>(c)].offset)));
    else if (sk.joints[i].parent >= 0)
      q[i] = q[static_cast<size_t>(sk.joints[i].parent)];
  }
  std::string text = "HIERARCHY\n";
  std::vector<int> depth(n, 0);
  std::vector<size_t> order;
  auto emit = [&](auto&& self, size_t i) -> void {
    const RawJoint& j = sk.joints[i];
    const std::string pad(static_cast<size_t>(depth[i]) * 2, ' ');
    const glm::vec3 off = j.parent < 0 ? glm::vec3(0.0f) : glm::transpose(q[static_cast<size_t>(j.parent)]) * j.offset;
    char line[160];
    std::snprintf(line, sizeof line, "OFFSET %.6f %.6f %.6f\n", off.x, off.y, off.z);
    const bool end = j.name.size() > 4 && j.name.compare(j.name.size() - 4, 4, "_End") == 0 && j.channel_count == 0;
    if (end) {
      text += pad + "End Site\n" + pad + "{\n" + pad + "  " + line + pad + "}\n";
      return;
    }
    text += pad + (j.parent < 0 ? "ROOT " : "JOINT ") + j.name + "\n" + pad + "{\n" + pad + "  " + line + pad +
            "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
    order.push_back(i);
    for (size_t k = i + 1; k < n; ++k)
      if (sk.joints[k].parent == static_cast<int>(i)) depth[k] = depth[i] + 1, self(self, k);
    text += pad + "}\n";
  };
  emit(emit, 0);
  text += "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.0333333\n";
  for (int f = 0; f < frames; ++f) {
    for (size_t i : order) {
      const RawJoint& j = sk.joints[i];
      const float* v = usual.values.data() + static_cast<size_t>(f * sk.channel_count + j.first_channel);
      const glm::vec3 t = j.parent < 0 ? glm::vec3(v[0], v[1], v[2])
                                       : glm::transpose(q[static_cast<size_t>(j.parent)]) * glm::vec3(v[0], v[1], v[2]);
      const glm::mat3 parent_world = j.parent < 0 ? glm::mat3(1.0f)
                                                  : world[static_cast<size_t>(f)][static_cast<size_t>(j.parent)] *
                                                        q[static_cast<size_t>(j.parent)];
      const glm::mat3 local = glm::transpose(parent_world) * (world[static_cast<size_t>(f)][i] * q[i]);
      float z, x, y;  // local = Rz(z) Rx(x) Ry(y), the CHANNELS' order
      glm::extractEulerAngleZXY(glm::mat4(local), z, x, y);
      char vals[256];
      std::snprintf(vals, sizeof vals, "%.6f %.6f %.6f %.6f %.6f %.6f ", t.x, t.y, t.z, glm::degrees(z),
                    glm::degrees(x), glm::degrees(y));
      text += vals;
    }
    text += "\n";
  }
  const RawClip studio = parse_bvh(text, "studio.bvh");
  const StandardClip got = build_standard_clip(studio, {});
  EXPECT_NE(got.map_how.find("built from the names"), std::string::npos) << got.map_how;
  bool first_frame_rest = false;
  for (const std::string& note : got.notes)
    first_frame_rest |= note.find("the first frame is the rest") != std::string::npos;
  EXPECT_TRUE(first_frame_rest) << "a note says the rest pose came from the first frame";
  // The zero pose really lies flat: the hips' first child (the spine) along x.
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  RawClip zero = studio;
  zero.frame_count = 1;
  zero.values.assign(static_cast<size_t>(studio.skeleton.channel_count), 0.0f);
  raw_forward_kinematics(zero, 0, pos, car);
  EXPECT_LT(std::abs(pos[static_cast<size_t>(studio.skeleton.find("Spine"))].y -
                     pos[static_cast<size_t>(studio.skeleton.find("Hips"))].y),
            1e-3f);
  double worst = 0;
  for (int f = 0; f < frames; ++f) {
    const auto a = want.pose(f), b = got.pose(f);
    for (int j = 0; j < kJoints; ++j) worst = std::max<double>(worst, glm::distance(a[j], b[j]));
  }
  EXPECT_LT(worst, 1e-4) << "metres, largest over every joint and frame";
  std::printf("studio BVH (every bone along x, 6 channels): standard joints within %.2g m of the usual file's\n",
              worst);
}

TEST(AutoMapTest, SideMarkersAndPartsAreReadFromNames) {
  struct Case {
    const char* name;
    int side;
    const char* part;
  };
  const Case cases[] = {
      {"mixamorig:LeftUpLeg", 0, "upleg"},
      {"RightForeArm", 1, "forearm"},
      {"Shoulder_L", 0, "shoulder"},
      {"LowerLeg_R", 1, "lowerleg"},
      {"l_hip", 0, "hip"},
      {"r_wrist", 1, "wrist"},
      {"thigh.L", 0, "thigh"},
      {"upper_arm.R", 1, "upperarm"},
      {"calf_l", 0, "calf"},
      {"lfemur", 0, "femur"},
      {"RHipJoint", 1, "hipjoint"},
      {"Hips", -1, "hips"},
      {"root", -1, "root"},
      {"lowerback", -1, "lowerback"},
      {"L5", -1, "l5"},
      {"mixamorigSpine1", -1, "spine1"},
  };
  for (const Case& c : cases) {
    std::string part;
    EXPECT_EQ(name_side(c.name, &part), c.side) << c.name;
    EXPECT_EQ(part, c.part) << c.name;
  }
}

TEST(AutoMapTest, ShippedMapsWinAndMapFlagWinsOverBoth) {
  // A full Mixamo rig (fingers too, with and without the namespace) is the shipped map's.
  for (const std::string prefix : {"", "mixamorig:"}) {
    Names n = conventions()[1];
    n.prefix = prefix;
    for (int s = 0; s < 2; ++s) n.finger[s] = std::string(s ? "Right" : "Left") + "HandMiddle1";
    const RawClip raw = parse_bvh(write_bvh(make_rig(n), false, 2, {}), "mixamo.bvh");
    const ChosenMap chosen = choose_name_map(raw.skeleton, nullptr, raw.source);
    EXPECT_FALSE(chosen.built);
    EXPECT_EQ(chosen.map.name, "mixamo");
    EXPECT_EQ(chosen.how, "builtin map mixamo");
  }
  // --map wins even where a map could be built.
  const RawClip unity = parse_bvh(write_bvh(make_rig(unity_names()), true, 2, {}), "unity.bvh");
  std::string json = R"({"name": "mine", "joints": {)";
  const std::array<Want, kJoints> want = expected_map(unity_names());
  for (int j = 0; j < kJoints; ++j)
    json += std::string(j ? ", " : "") + "\"" + std::string(core::kJointName[j]) + "\": \"" + want[j].from + "\"";
  json += "}}";
  const NameMap mine = parse_name_map(json, "mine.json", "mine");
  const ChosenMap chosen = choose_name_map(unity.skeleton, &mine, unity.source);
  EXPECT_FALSE(chosen.built);
  EXPECT_EQ(chosen.how, "map mine (--map)");
  EXPECT_EQ(chosen.map.joints[core::kLowerNeck].from, "Neck");
}

TEST(AutoMapTest, SkeletonsThatAreNotHumanoidAreRejectedWithTheReason) {
  // A snake: one chain, nothing going down and up from one joint.
  std::vector<J> snake = {{"s0", -1, {0, 10, 0}}};
  for (int i = 1; i < 14; ++i) snake.push_back({"s" + std::to_string(i), i - 1, {10, -2, 0}});
  snake.push_back({"", 13, {5, 0, 0}});
  const RawClip raw = parse_bvh(write_bvh(snake, false, 2, {}), "snake.bvh");
  try {
    choose_name_map(raw.skeleton, nullptr, raw.source);
    FAIL() << "a snake got a name map";
  } catch (const core::InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("snake.bvh"), std::string::npos) << m;
    EXPECT_NE(m.find("no name map fits"), std::string::npos) << m;
    EXPECT_NE(m.find("no joint has two chains going down and one going up"), std::string::npos) << m;
  }
  // Legs and a spine but no arms.
  Names n = unity_names();
  std::vector<J> rig = make_rig(n), armless;
  std::vector<int> index(rig.size(), -1);
  for (size_t i = 0; i < rig.size(); ++i) {
    const int p = rig[i].parent;
    if (p >= 0 && index[static_cast<size_t>(p)] < 0) continue;
    if (rig[i].name == "Shoulder_L" || rig[i].name == "Shoulder_R") continue;
    index[i] = static_cast<int>(armless.size());
    armless.push_back({rig[i].name, p < 0 ? -1 : index[static_cast<size_t>(p)], rig[i].offset});
  }
  const RawClip a = parse_bvh(write_bvh(armless, false, 2, {}), "armless.bvh");
  try {
    choose_name_map(a.skeleton, nullptr, a.source);
    FAIL() << "an armless skeleton got a name map";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("has chains going left and right (arms)"), std::string::npos) << e.what();
  }
}

// ---- position channels ------------------------------------------------------------

TEST(BvhPositionChannelsTest, ReplaceTheOffsetOnEveryJoint) {
  // The knee's OFFSET says 10 down, its channels 30 down and 4 forward: Blender puts it
  // 30 down and 4 forward of the hips (and the hips where their channels say, not OFFSET + channels).
  const RawClip clip = parse_bvh(
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 50 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
      "Yrotation\n"
      " JOINT Knee\n {\n  OFFSET 0 -10 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "  End Site\n  {\n   OFFSET 0 -5 0\n  }\n }\n JOINT Tail\n {\n  OFFSET 1 2 3\n  CHANNELS 2 Yposition Zrotation\n"
      "  End Site\n  {\n   OFFSET 0 -5 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n"
      "1 90 3 0 0 0 0 -30 4 0 0 0 7 0\n"
      "1 90 3 0 0 90 0 -30 4 0 0 0 7 0\n",
      "six.bvh");
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  raw_forward_kinematics(clip, 0, pos, car);
  EXPECT_LT(glm::distance(pos[0], glm::vec3(1, 90, 3)), 1e-5);
  EXPECT_LT(glm::distance(pos[1], glm::vec3(1, 60, 7)), 1e-5);
  // Yposition only: x and z are 0, as in Blender (an axis without a channel is 0).
  EXPECT_LT(glm::distance(pos[3], glm::vec3(1, 97, 3)), 1e-5);
  // The hips turned 90 degrees about y carry the knee's translation round: (0, -30, 4) -> (4, -30, 0).
  raw_forward_kinematics(clip, 1, pos, car);
  EXPECT_LT(glm::distance(pos[1], glm::vec3(5, 60, 3)), 1e-4);
  // The rest pose has the first frame's translations, not the OFFSETs: the bone lengths
  // the motion has.
  RawClip rest = clip;
  rest.values = rest_values(clip);
  rest.frame_count = 1;
  raw_forward_kinematics(rest, 0, pos, car);
  EXPECT_LT(glm::distance(pos[1], glm::vec3(1, 60, 7)), 1e-5);
  EXPECT_LT(glm::distance(pos[3], glm::vec3(1, 97, 3)), 1e-5);
  // The file's values are kept as they are.
  EXPECT_EQ(clip.values[1], 90.0f);
  EXPECT_EQ(clip.values[7], -30.0f);
}

// ---- FBX, glTF and Collada through assimp -----------------------------------------

fs::path fixture(const std::string& name) { return testing::source_dir() / "tests" / "data" / name; }

glm::vec3 vec(const nlohmann::json& v) { return {v[0].get<float>(), v[1].get<float>(), v[2].get<float>()}; }

TEST(AssimpReaderTest, GltfTakesBecomeClipsWithTheFilesPositions) {
  const std::vector<RawClip> clips = read_assimp(fixture("minimal_rig.gltf"));
  ASSERT_EQ(clips.size(), 2u);
  const nlohmann::json expected = nlohmann::json::parse(read_file(fixture("minimal_rig_expected.json")));
  const char* takes[2] = {"Walk", "Wave"};
  for (int t = 0; t < 2; ++t) {
    const RawClip& c = clips[static_cast<size_t>(t)];
    SCOPED_TRACE(c.name);
    EXPECT_EQ(c.name, std::string("minimal_rig_") + takes[t]);
    EXPECT_EQ(c.frame_count, 5);
    EXPECT_DOUBLE_EQ(c.fps, 30);
    EXPECT_TRUE(c.skeleton.units_known);
    std::vector<glm::vec3> pos;
    std::vector<glm::mat3> car;
    for (int f = 0; f < c.frame_count; ++f) {
      raw_forward_kinematics(c, f, pos, car);
      for (const auto& [name, want] : expected[takes[t]][static_cast<size_t>(f)].items()) {
        const int j = c.skeleton.find("mixamorig:" + name);
        ASSERT_GE(j, 0) << name;
        EXPECT_LT(glm::distance(pos[static_cast<size_t>(j)], vec(want)), 1e-5) << name << " frame " << f;
      }
    }
    // The shipped Mixamo map picks the standard joints, with or without the namespace.
    const StandardClip sc = build_standard_clip(c, {});
    EXPECT_EQ(sc.map_name, "mixamo");
    EXPECT_NEAR(sc.pose(0)[core::kPelvis].y, 0.95, 1e-4);  // metres: the armature's 0.01 applied, y up
    EXPECT_NEAR(sc.pose(0)[core::kHead].y, 1.80, 1e-4);
  }
  // Indexing the file gives both takes as clips.
  IndexOptions opt;
  opt.jobs = 1;
  std::vector<Rejected> rejected;
  const auto files = find_motion_files({fixture("minimal_rig.gltf")}, opt, rejected);
  ASSERT_EQ(files.size(), 1u);
  const IndexResult r = index_files(files, opt, {});
  EXPECT_TRUE(r.rejected.empty());
  ASSERT_EQ(r.database.motion.clips.size(), 2u);
  EXPECT_EQ(r.database.motion.clips[0].name, "minimal_rig_Walk");
  EXPECT_EQ(r.database.motion.clips[1].name, "minimal_rig_Wave");
  EXPECT_EQ(r.maps.at("builtin map mixamo"), 2);
}

// The program does not link assimp (indexer/assimp_library.h): it is loaded when an FBX,
// glTF or Collada file is read. Without it those files are rejected with the reason and
// the rest of the collection is indexed.
TEST(AssimpReaderTest, TheReaderIsLoadedOnlyWhenSuchAFileIsRead) {
  const std::string needed = testing::needed_libraries();
  ASSERT_FALSE(needed.empty());
  EXPECT_EQ(needed.find("libassimp"), std::string::npos) << needed;

  testing::TempDir dir;
  fs::create_directories(dir / "mixed");
  fs::copy_file(fixture("minimal_rig.gltf"), dir / "mixed" / "minimal_rig.gltf");
  fs::copy_file(testing::source_dir() / "data" / "sample" / "sample.asf", dir / "mixed" / "sample.asf");
  fs::copy_file(testing::source_dir() / "data" / "sample" / "walk.amc", dir / "mixed" / "walk.amc");
  const std::string mixed = "'" + (dir / "mixed").string() + "'";
  const auto loaded = testing::run_app("index " + mixed + " -q -o '" + (dir / "a.s2m").string() + "'");
  EXPECT_EQ(loaded.exit_code, 0) << loaded.output;
  EXPECT_NE(loaded.output.find("indexed 3 clips"), std::string::npos) << loaded.output;

  const std::string missing = (dir / "no" / "libs2m_assimp.so").string();
  const auto without = testing::run_app_env("S2M_ASSIMP_LIBRARY='" + missing + "' ",
                                            "index " + mixed + " -q -o '" + (dir / "b.s2m").string() + "'");
  EXPECT_EQ(without.exit_code, 0) << without.output;
  EXPECT_NE(without.output.find("indexed 1 clips"), std::string::npos) << without.output;
  EXPECT_NE(without.output.find("rejected libs2m_assimp.so: cannot load the FBX, glTF and Collada reader (assimp); "
                                "tried:\n  " +
                                missing + ": "),
            std::string::npos)
      << without.output;
}

TEST(AssimpReaderTest, FilesWithoutMotionOrFigureAreRejectedWithTheReason) {
  auto message = [](const fs::path& p) {
    try {
      for (const RawClip& c : read_assimp(p)) build_standard_clip(c, {});
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string mesh = message(fixture("mesh_only.gltf"));
  EXPECT_NE(mesh.find("mesh_only.gltf"), std::string::npos) << mesh;
  EXPECT_NE(mesh.find("it has 1 mesh but no animation"), std::string::npos) << mesh;
  const std::string tail = message(fixture("not_humanoid.gltf"));
  EXPECT_NE(tail.find("not_humanoid.gltf"), std::string::npos) << tail;
  EXPECT_NE(tail.find("no name map fits"), std::string::npos) << tail;
  TempDir dir;
  write_text(dir / "broken.fbx", "; FBX 7.4.0 project file\nFBXHeaderExtension:  {\n");
  const std::string broken = message(dir / "broken.fbx");
  EXPECT_NE(broken.find("broken.fbx"), std::string::npos) << broken;
  EXPECT_NE(broken.find("not a readable FBX/glTF/Collada file"), std::string::npos) << broken;
  write_text(dir / "empty.gltf", "");
  EXPECT_NE(message(dir / "empty.gltf").find("not a readable"), std::string::npos);
}

// One Blender run: import a Unity-style BVH with 6 channels on every joint (whose
// position channels are 0.9 times the OFFSETs, so reading them as Blender does and
// adding them to the OFFSET differ by the figure's height), report where Blender puts
// every joint, export it to FBX with a second take, and export a mesh without animation.
TEST(BlenderTest, SixChannelBvhAgreesWithBlenderAndItsFbxWithTheBvh) {
  if (std::system("command -v blender >/dev/null 2>&1") != 0) {
    if (std::getenv("S2M_REQUIRE_BLENDER")) FAIL() << "blender is not on PATH (scripts/install-deps.sh installs it)";
    GTEST_SKIP() << "skipped: blender is not on PATH (install Blender to check BVH import and FBX export)";
  }
  TempDir dir;
  const Names names = unity_names();
  const std::string bvh_text = write_bvh(make_rig(names), true, 4, limb_turns(names), 0.9f);
  write_text(dir / "unity.bvh", bvh_text);
  const std::string script = R"(
import bpy, json, sys
# Debian 12's Blender 3.4 runs Python 3.11, and its BVH importer opens the file with mode
# 'rU', which Python 3.11 refuses (see tests/viewer_test.cc): drop the 'U'.
import builtins, io_anim_bvh.import_bvh as import_bvh
import_bvh.open = lambda file, mode='r', *a, **k: builtins.open(file, mode.replace('U', ''), *a, **k)
bvh, fbx, mesh = sys.argv[-3:]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=bvh, global_scale=0.01, update_scene_fps=True, update_scene_duration=True)
arm = [o for o in bpy.context.scene.objects if o.type == 'ARMATURE'][0]
act = arm.animation_data.action
start = int(act.frame_range[0])
out = {'heads': []}
for f in range(4):
    bpy.context.scene.frame_set(start + f)
    out['heads'].append({b.name: list(arm.matrix_world @ b.head) for b in arm.pose.bones})
# A second take: the same motion with the figure 0.5 m further along the root bone's x.
act.name = 'first'
second = act.copy()
second.name = 'second'
for fc in second.fcurves:
    if fc.data_path == 'pose.bones["joint_Root"].location' and fc.array_index == 0:
        for k in fc.keyframe_points:
            k.co[1] += 0.5
arm.animation_data.action = act
bpy.context.scene.frame_set(start)  # the nodes' own transforms are the pose at export: the first frame
bpy.ops.export_scene.fbx(filepath=fbx, bake_anim_use_all_actions=True, bake_anim_use_nla_strips=False,
                         bake_anim_simplify_factor=0.0)
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.mesh.primitive_cube_add()
bpy.ops.export_scene.fbx(filepath=mesh)
print('S2M_BLENDER ' + json.dumps(out))
)";
  const nlohmann::json r = run_blender(dir, script,
                                       "'" + (dir / "unity.bvh").string() + "' '" + (dir / "unity.fbx").string() +
                                           "' '" + (dir / "cube.fbx").string() + "'");
  ASSERT_FALSE(r.is_null());

  // Our reader puts every joint where Blender does (Blender turns y up into z up:
  // (x, y, z) -> (x, -z, y); the import scaled centimetres to metres).
  const RawClip raw = parse_bvh(bvh_text, "unity.bvh");
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  double worst = 0;
  for (int f = 0; f < 4; ++f) {
    raw_forward_kinematics(raw, f, pos, car);
    for (const auto& [name, h] : r["heads"][static_cast<size_t>(f)].items()) {
      const int j = raw.skeleton.find(name);
      ASSERT_GE(j, 0) << name;
      const glm::vec3 p = 0.01f * pos[static_cast<size_t>(j)];
      worst = std::max<double>(worst, glm::distance(vec(h), glm::vec3(p.x, -p.z, p.y)));
    }
  }
  EXPECT_LT(worst, 1e-4) << "metres";
  // The root height: Blender's hips against the standard skeleton's pelvis.
  const StandardClip bvh = build_standard_clip(raw, {});
  const float blender_hips = r["heads"][0]["Hips"][2].get<float>();
  EXPECT_NEAR(blender_hips, 0.9 * 0.95, 1e-4);  // the channels, not OFFSET + channels (1.805 m)
  EXPECT_NEAR(bvh.pose(0)[core::kPelvis].y, blender_hips, 1e-4);
  std::printf("root height at frame 0: Blender %.4f m, sketch2mocap %.4f m; joints within %.2g m of Blender's\n",
              blender_hips, bvh.pose(0)[core::kPelvis].y, worst);

  // The FBX Blender wrote: two takes, the same joint positions as the BVH.
  if (const char* keep = std::getenv("S2M_KEEP_BLENDER_FILES"))  // a folder to keep what Blender wrote in
    for (const char* f : {"unity.bvh", "unity.fbx", "cube.fbx"})
      fs::copy_file(dir / f, fs::path(keep) / f, fs::copy_options::overwrite_existing);
  const std::vector<RawClip> takes = read_assimp(dir / "unity.fbx");
  ASSERT_EQ(takes.size(), 2u);
  double worst_fbx = 0;
  for (const RawClip& t : takes) {
    SCOPED_TRACE(t.name);
    const StandardClip fbx = build_standard_clip(t, {});
    EXPECT_TRUE(fbx.map_how.find("built from the names") != std::string::npos) << fbx.map_how;
    ASSERT_GE(fbx.info.frame_count, 4);
    EXPECT_NEAR(fbx.info.fps, bvh.info.fps, 0.01);
    // The second take is the first moved by 0.5 m (along the root bone's own x axis).
    const bool second = t.name.find("second") != std::string::npos;
    const glm::vec3 shift = fbx.pose(0)[core::kPelvis] - bvh.pose(0)[core::kPelvis];
    EXPECT_NEAR(glm::length(shift), second ? 0.5 : 0.0, 1e-3);
    for (int f = 0; f < 4; ++f) {
      const auto a = bvh.pose(f), b = fbx.pose(f);
      for (int j = 0; j < kJoints; ++j) {
        const double d = glm::distance(a[j] + (second ? shift : glm::vec3(0.0f)), b[j]);
        worst_fbx = std::max(worst_fbx, d);
        EXPECT_LT(d, 1e-3) << core::kJointName[j] << " frame " << f;
      }
    }
  }
  std::printf("FBX from Blender: %zu takes, standard joints within %.2g m of the BVH's\n", takes.size(), worst_fbx);

  // A mesh without animation is rejected, saying so.
  try {
    read_assimp(dir / "cube.fbx");
    FAIL() << "a cube without animation was read";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("mesh but no animation"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace s2m::indexer
