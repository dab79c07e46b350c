// Every real file a user brings: the corpus of other tools' rigs (../shared/rigs) and
// the CMU BVH release (../shared/mocap/bvh), each read and converted on its own and
// checked as a user would look at the result: the clip keeps the file's frames, the
// figure stands upright at the first frame with its hips at a standing height, its limbs
// have a person's proportions, and left is left. Sides are checked without the names
// that chose them: a knee bends forward, so thigh x shin points to the figure's left.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/pose.h"
#include "indexer/builder.h"
#include "indexer/collection.h"
#include "indexer/readers.h"
#include "tests/test_util.h"

namespace s2m::indexer {
namespace {

namespace fs = std::filesystem;
using core::kJoints;

// Files of ../shared/rigs that are rightly refused, with words of the reason. Each is
// named, with why, in docs/inputs.md's table of inputs.
const std::map<std::string, std::string> kRefused = {
    {"assimp-fbx/animation_with_skeleton.fbx", "no name map fits"},  // a bone chain, no humanoid
    {"khronos-glb/Fox.glb", "no name map fits"},                     // a quadruped
    {"khronos-glb/BrainStem.glb", "move no node of the scene"},      // joints outside the scene's tree
};

// Files whose figure is read as the file says but is no standing person at the first
// frame, or not of a person's size, with what Blender's importer shows for the same file.
struct BlenderSays {
  float hips, head;  // heights of the Hips and Head bones' heads at frame 1, metres
};
const std::map<std::string, BlenderSays> kNotStandingAtFrame1 = {
    // Swinging head down from the start; Blender 3.4 puts Hips at z 12.54 and Head at z 6.10
    // (CMU units, 0.0254 / 0.45 m).
    {"cmu-like-24fps-bvh/TARZAN.bvh", {12.54f * 0.0254f / 0.45f, 6.10f * 0.0254f / 0.45f}},
};
// Humanoid but no person's proportions, so not counted right: checked that it stands and
// left is left, and that a note says its size was made an adult's.
const std::map<std::string, std::string> kStylised = {
    // Quaternius's robot: 4 m in the file, a head a third of its height, forearms longer
    // than upper arms, feet as IK bones off the legs (the shins' ends are its ankles).
    {"threejs-glb/RobotExpressive.glb", "no unit (m, dm, cm, mm, inch) makes it a person's height; scaled"},
};

// Failures recorded so far in the running test: a file is right when reading and checking
// it added none.
int failures_so_far() {
  const ::testing::TestResult* r = ::testing::UnitTest::GetInstance()->current_test_info()->result();
  int n = 0;
  for (int i = 0; i < r->total_part_count(); ++i) n += r->GetTestPartResult(i).failed();
  return n;
}

// Frames Blender 3.4's importer reads from FBX files (../shared/rigs/README.md), where the
// rate is the same as ours. HumanoidRun's take spans frames 1-24 while its keys lie at
// 89-576: assimp alone keeps one key of each curve; the reader clears the span first.
const std::map<std::string, int> kBlenderFrames = {
    {"mixamo-fbx/Samba Dancing.fbx", 595},
    {"mixamo-fbx/mixamo.fbx", 506},
    {"unity-stdassets-fbx/HumanoidRun.fbx", 488},
    {"unitychan-fbx/unitychan_WALK00_F.fbx", 42},
};

fs::path shared_rigs() {
  const fs::path mocap = testing::shared_mocap();
  if (const char* env = std::getenv("S2M_SHARED_RIGS")) return env;
  return mocap.empty() ? fs::path() : mocap.parent_path() / "rigs";
}

std::vector<RawClip> read_any(const fs::path& file) {
  std::string ext = file.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".bvh") return {read_bvh(file)};
  return read_assimp(file);
}

// The "Frames:" a BVH states, read here without the reader.
int stated_frames(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    const size_t at = line.find("Frames:");
    if (at != std::string::npos) return std::stoi(line.substr(at + 7));
  }
  return -1;
}

float dist(const glm::vec3& a, const glm::vec3& b) { return glm::distance(a, b); }

struct Seen {
  std::string file;
  int takes = 0;
  int frames = 0;
  float height = 0, hips = 0;
  std::string sides;
  std::string map;
  bool right = false;
};

// The checks of one converted clip; `cmu` asks for an adult's hips at the first frame;
// `stands`: it stands at frame 1 (all but kNotStandingAtFrame1); `person`: it has a
// person's size and proportions (all but kStylised).
void check_clip(const RawClip& raw, const StandardClip& c, bool cmu, bool stands, Seen& seen, bool person = true) {
  EXPECT_EQ(c.info.frame_count, raw.frame_count) << "every frame of the file is kept";
  ASSERT_GT(c.info.frame_count, 0);
  // The rest pose's standing height: head top over the lower foot.
  std::array<glm::quat, kJoints> identity;
  identity.fill(glm::quat(1, 0, 0, 0));
  std::array<glm::vec3, kJoints> rest;
  core::forward_kinematics(c.rest_offsets, identity, glm::vec3(0.0f), rest);
  const float height = rest[core::kHead].y - std::min(rest[core::kLeftFoot].y, rest[core::kRightFoot].y);
  if (person) {
    EXPECT_GE(height, 1.2f) << "standing height, metres: an adult's, ankle to head top";
    EXPECT_LE(height, 2.3f) << "standing height, metres";
  }

  // Upright at the first frame, hips at a standing height over the feet.
  const auto p = c.pose(0);
  const float hips = p[core::kPelvis].y - std::min(p[core::kLeftFoot].y, p[core::kRightFoot].y);
  if (stands) {
    EXPECT_GE(hips, person ? (cmu ? 0.75f : 0.5f) : 0.2f * height) << "hips over the feet at frame 1, metres";
    EXPECT_LE(hips, person ? (cmu ? 1.15f : 1.25f) : 0.7f * height) << "hips over the feet at frame 1, metres";
    const glm::vec3 spine = p[core::kCollar] - p[core::kPelvis];
    EXPECT_GT(glm::normalize(spine).y, 0.7f) << "the spine stands up at frame 1";
    EXPECT_GT(p[core::kHead].y, p[core::kUpperNeck].y) << "the head's top above its base at frame 1";
    EXPECT_GT(glm::dot(p[core::kLeftShoulder] - p[core::kRightShoulder], p[core::kLeftHip] - p[core::kRightHip]), 0)
        << "the left shoulder on the left hip's side";
  }

  // Proportions, from the rest offsets (metres).
  auto len = [&](int j) { return glm::length(c.rest_offsets[j]); };
  for (int s = 0; s < 2 && person; ++s) {
    SCOPED_TRACE(s ? "right" : "left");
    const int knee = s ? core::kRightKnee : core::kLeftKnee, foot = s ? core::kRightFoot : core::kLeftFoot;
    const int elbow = s ? core::kRightElbow : core::kLeftElbow,
              wrist = s ? core::kRightHandDummy : core::kLeftHandDummy;
    const int hand = s ? core::kRightHand : core::kLeftHand;
    EXPECT_GT(len(knee) / len(foot), 0.7f) << "thigh / shin";
    EXPECT_LT(len(knee) / len(foot), 1.45f) << "thigh / shin";
    // CMU's forearm ends where its wrist segment starts, and the 3dsMax release's hand
    // dummy sits two thirds down it: up to 2.3 there.
    EXPECT_GT(len(elbow) / (len(wrist) + 1e-6f), 0.8f) << "upper arm / forearm";
    EXPECT_LT(len(elbow) / (len(wrist) + 1e-6f), 2.3f) << "upper arm / forearm";
    EXPECT_GT(len(hand), 0.01f) << "the hand's end beyond the wrist, metres";
    EXPECT_LT(len(hand), 0.25f) << "the hand's end beyond the wrist, metres";
    // Captured skeletons are not quite symmetric (CMU 26: 11%).
    EXPECT_NEAR(len(knee) / len(core::kMirror[knee]), 1.0f, 0.15f) << "left and right thighs";
    EXPECT_NEAR(len(elbow) / len(core::kMirror[elbow]), 1.0f, 0.15f) << "left and right upper arms";
  }
  const float head = dist(rest[core::kHead], rest[core::kUpperNeck]);
  if (person) {
    EXPECT_GT(head, 0.05f) << "head top over the skull's base, metres";
    EXPECT_LT(head, 0.4f) << "head top over the skull's base, metres";
  }

  // Sides: over the clip, thigh x shin (a knee bending forward) points to the figure's
  // left, which is where the left hip must be. Frames with the knees near straight say little.
  double agree = 0, weight = 0;
  int bent = 0;
  for (int f = 0; f < c.info.frame_count; f += std::max(1, c.info.frame_count / 400)) {
    const auto q = c.pose(f);
    glm::vec3 left_by_knees(0.0f);
    for (int s = 0; s < 2; ++s) {
      const int hip = s ? core::kRightHip : core::kLeftHip, knee = hip + 5, foot = hip + 7;
      const glm::vec3 thigh = q[knee] - q[hip], shin = q[foot] - q[knee];
      const glm::vec3 x = glm::cross(thigh, shin) / (glm::length(thigh) * glm::length(shin));
      if (glm::length(x) > 0.17f) left_by_knees += x, ++bent;  // bent by more than 10 degrees
    }
    const glm::vec3 hips_line = q[core::kLeftHip] - q[core::kRightHip];
    agree += glm::dot(left_by_knees, hips_line) / glm::length(hips_line);
    weight += glm::length(left_by_knees);
  }
  if (bent >= 10) {
    EXPECT_GT(agree, 0.5 * weight) << "the knees bend forward only if left and right are the right way round";
    seen.sides = agree > 0.5 * weight ? "left on the left" : "MIRRORED";
  } else {
    seen.sides = "knees never bent (not checked)";
  }
  seen.frames += c.info.frame_count;
  seen.height = height;
  seen.hips = hips;
  seen.map = c.map_how.substr(0, 60);
}

void check_folder(const fs::path& root, bool cmu, int& indexed, int& refused, std::vector<Seen>& table) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file() && e.path().extension() != ".md" && e.path().extension() != ".txt")
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& file : files) {
    const std::string rel = fs::relative(file, root).string();
    SCOPED_TRACE(rel);
    Seen seen;
    seen.file = rel;
    const auto refusal = kRefused.find(rel);
    const int failed_before = failures_so_far();
    try {
      const std::vector<RawClip> takes = read_any(file);
      for (const RawClip& raw : takes) {
        SCOPED_TRACE(raw.name);
        const StandardClip c = build_standard_clip(raw, {});
        ++seen.takes;
        bool stands = true;
        if (const auto blender = kNotStandingAtFrame1.find(rel); blender != kNotStandingAtFrame1.end()) {
          // Where Blender puts it at frame 1, instead of the standing checks.
          const auto p = c.pose(0);
          EXPECT_NEAR(p[core::kPelvis].y, blender->second.hips, 0.02) << "hips at frame 1, as Blender puts them";
          EXPECT_NEAR(p[core::kUpperNeck].y, blender->second.head, 0.02) << "head at frame 1, as Blender puts it";
          stands = false;
        }
        const auto stylised = kStylised.find(rel);
        if (stylised != kStylised.end()) {
          bool said = false;
          for (const std::string& n : c.notes) said = said || n.find(stylised->second) != std::string::npos;
          EXPECT_TRUE(said) << "a note says its size is the file's";
        }
        check_clip(raw, c, cmu, stands, seen, stylised == kStylised.end());
      }
      if (file.extension() == ".bvh") EXPECT_GE(seen.frames, stated_frames(file));
      if (const auto blender = kBlenderFrames.find(rel); blender != kBlenderFrames.end())
        EXPECT_EQ(seen.frames, blender->second) << "frames, as Blender reads them";
      EXPECT_TRUE(refusal == kRefused.end()) << "indexed, though listed as refused";
      ++indexed;
      // Right: a person's checks, every one passed (a cartoon is checked, not counted).
      seen.right = !kStylised.count(rel) && failures_so_far() == failed_before;
    } catch (const core::InputError& e) {
      ++refused;
      seen.map = std::string("refused: ") + e.what();
      if (refusal == kRefused.end())
        ADD_FAILURE() << "refused: " << e.what();
      else
        EXPECT_NE(std::string(e.what()).find(refusal->second), std::string::npos) << e.what();
    }
    table.push_back(seen);
  }
}

void print_table(const std::vector<Seen>& table) {
  for (const Seen& s : table)
    std::printf("%-48s %-5s takes %d frames %6d height %.2f m hips f1 %.2f m  %s  %s\n", s.file.c_str(),
                s.right ? "RIGHT" : "-", s.takes, s.frames, s.height, s.hips, s.sides.c_str(),
                s.map.substr(0, 120).c_str());
}

TEST(RealFilesTest, EveryRigOfOtherToolsIsReadAsAPersonOrRefusedWithItsReason) {
  const fs::path rigs = shared_rigs();
  if (rigs.empty() || !fs::is_directory(rigs))
    GTEST_SKIP() << "skipped: ../shared/rigs is absent (set S2M_SHARED_RIGS)";
  int indexed = 0, refused = 0;
  std::vector<Seen> table;
  check_folder(rigs, false, indexed, refused, table);
  print_table(table);
  const int right = static_cast<int>(std::count_if(table.begin(), table.end(), [](const Seen& s) { return s.right; }));
  std::printf(
      "rigs: %d files indexed, %d refused; %d right (upright at an adult's height, a person's proportions, "
      "left on the left)\n",
      indexed, refused, right);
  // 26 humanoid files and 2 negatives: 25 index; right all but the robot (kStylised) and
  // BrainStem (refused): 24 of 26.
  EXPECT_GE(indexed, 25);
  EXPECT_GE(right, 24);
}

TEST(RealFilesTest, EveryCmuBvhOfTheReleaseStandsAtAnAdultsHeight) {
  S2M_REQUIRE_SHARED_MOCAP();
  const fs::path bvh = testing::shared_mocap() / "bvh";
  if (!fs::is_directory(bvh)) GTEST_SKIP() << "skipped: ../shared/mocap/bvh is absent";
  int indexed = 0, refused = 0;
  std::vector<Seen> table;
  check_folder(bvh, true, indexed, refused, table);
  print_table(table);
  EXPECT_EQ(refused, 0);
  EXPECT_GE(indexed, 25);
  for (const Seen& s : table) EXPECT_TRUE(s.right) << s.file;
}

// Blender 3.4 imports a CMU BVH of the cgspeed release and writes it as FBX with its
// default settings (leaf bones added) and without leaf bones; both index with the BVH's
// frames, its figure's height and hips within a centimetre of the BVH's own.
TEST(RealFilesTest, BlendersFbxOfACmuBvhIndexesWithAndWithoutLeafBones) {
  S2M_REQUIRE_SHARED_MOCAP();
  const fs::path bvh = testing::shared_mocap() / "bvh" / "12_01.bvh";
  if (!fs::exists(bvh)) GTEST_SKIP() << "skipped: ../shared/mocap/bvh/12_01.bvh is absent";
  if (!testing::blender_on_path()) GTEST_SKIP() << "skipped: blender is not on PATH";
  testing::TempDir dir;
  const std::string script = R"(
import bpy, json, sys
# Debian 12's Blender 3.4 opens BVH files with mode 'rU', which Python 3.11 refuses.
import builtins, io_anim_bvh.import_bvh as import_bvh
import_bvh.open = lambda file, mode='r', *a, **k: builtins.open(file, mode.replace('U', ''), *a, **k)
src, leaf, noleaf = sys.argv[-3:]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=src, update_scene_fps=True, update_scene_duration=True)
bpy.ops.export_scene.fbx(filepath=leaf)
bpy.ops.export_scene.fbx(filepath=noleaf, add_leaf_bones=False)
arm = [o for o in bpy.context.scene.objects if o.type == 'ARMATURE'][0]
print('S2M_BLENDER ' + json.dumps({'frames': arm.animation_data.action.frame_range[:]}))
)";
  const nlohmann::json r = testing::run_blender(
      dir, script,
      "'" + bvh.string() + "' '" + (dir / "leaf.fbx").string() + "' '" + (dir / "noleaf.fbx").string() + "'");
  ASSERT_FALSE(r.is_null());
  const RawClip raw = read_bvh(bvh);
  const StandardClip want = build_standard_clip(raw, {});
  for (const char* name : {"leaf.fbx", "noleaf.fbx"}) {
    SCOPED_TRACE(name);
    const std::vector<RawClip> takes = read_assimp(dir / name);
    ASSERT_EQ(takes.size(), 1u);
    const StandardClip got = build_standard_clip(takes[0], {});
    EXPECT_EQ(got.info.frame_count, raw.frame_count);
    Seen seen;
    check_clip(takes[0], got, true, true, seen);
    EXPECT_NEAR(
        seen.hips,
        want.pose(0)[core::kPelvis].y - std::min(want.pose(0)[core::kLeftFoot].y, want.pose(0)[core::kRightFoot].y),
        0.01);
    std::printf("%s: %d frames (BVH %d), hips %.3f m over the feet at frame 1, %s\n", name, got.info.frame_count,
                raw.frame_count, seen.hips, got.map_how.c_str());
  }
  // The same FBX with its take's span cut to its first 2 frames (LocalStop, a KTime: the
  // 8 bytes after the 'L' that follows the property's name and type strings), as Unity's
  // HumanoidRun.fbx has one that misses its keys: every key is still read.
  // Every LocalStop: the template's in Definitions and the take's own.
  std::ifstream in(dir / "leaf.fbx", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  int cut = 0;
  for (size_t stop = bytes.find("LocalStop"); stop != std::string::npos; stop = bytes.find("LocalStop", stop + 9)) {
    size_t k = stop + 9;
    for (int i = 0; i < 3; ++i) {
      ASSERT_EQ(bytes[k], 'S');
      uint32_t n;
      std::memcpy(&n, bytes.data() + k + 1, 4);
      k += 5 + n;
    }
    ASSERT_EQ(bytes[k], 'L');
    const int64_t two_frames = 2 * 46186158000LL / 120;  // FBX ticks per second: 46186158000
    std::memcpy(bytes.data() + k + 1, &two_frames, 8);
    ++cut;
  }
  ASSERT_GE(cut, 1);
  {
    std::ofstream outf(dir / "short_span.fbx", std::ios::binary);
    outf << bytes;
  }
  const std::vector<RawClip> takes = read_assimp(dir / "short_span.fbx");
  ASSERT_EQ(takes.size(), 1u);
  EXPECT_EQ(takes[0].frame_count, raw.frame_count) << "every key, whatever the take's span says";
}

}  // namespace
}  // namespace s2m::indexer
