// ASF/AMC readers: a small hand-written skeleton and motion with the mess real files
// have, one test per kind of bad input (checking file, line and reason), and the
// shared CMU corpus when it is present.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "core/error.h"
#include "indexer/raw_clip.h"
#include "indexer/readers.h"
#include "tests/test_util.h"

namespace s2m::indexer {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Mixed CRLF/LF, comments, tabs and trailing blanks, a `%g` exponent, limits over
// several lines, dof in unusual orders, other-case keywords, an unknown keyword in a
// bone and an unknown section, and no final newline.
const std::string kAsf =
    "# test skeleton\r\n"
    "# ------------- \n"
    ":version 1.10\n"
    ":name TEST\r\n"
    ":units\n"
    "  mass 1.0\n"
    "  length 0.5   \n"
    "  angle deg\n"
    ":documentation\n"
    "   free text with begin, end, dof and numbers 1 2 x\n"
    "   spanning two lines\n"
    ":namespace SOMETHING\n"
    "   whatever 1 2 3\n"
    ":root\r\n"
    "   order TX TY TZ RX RY RZ\n"
    "   axis ZYX\n"
    "   position 1 2 3  \n"
    "   orientation 0 0 90\t\n"
    ":BoneData\n"
    "  begin\n"
    "     id 1 \n"
    "     name hip\n"
    "     direction 1 0 0\n"
    "     length 2\n"
    "     axis 0 0 0 XYZ\n"
    "  end\n"
    "  begin\r\n"
    "     id 2\n"
    "     name femur   # the thigh\n"
    "     direction 0 -2 0\n"
    "     length 3\n"
    "     axis 0 0 90 XYZ\n"
    "     bodymass 2.5\n"
    "     DOF rx ry rz\n"
    "     limits (-160.0 20.0)\n"
    "            (-70.0 70.0)\r\n"
    "            (-60.0 70.0)\n"
    "  end\n"
    "  begin\n"
    "\tid 3\n"
    "\tname tibia\n"
    "\tdirection -2.4699e-014 -1 0\t\n"
    "\tlength 4\n"
    "\taxis 90 0 90 zyx\n"
    "\tdof rz rx\n"
    "\tlimits (-10 170) (-20 20)\n"
    "  END\n"
    "  begin\n"
    "     id 4\n"
    "     name toe\n"
    "     direction 0 0 1\n"
    "     length 1\n"
    "     axis 0 0 0\n"
    "     dof l ty ry\n"
    "     limits (-inf inf)\r\n"
    "            (0 1)\n"
    "            ( -5 5 )\n"
    "  end\n"
    "  begin\n"
    "     id 5\n"
    "     name chest\n"
    "     direction 0 1 0\n"
    "     length 5\n"
    "     axis 0 0 0 XYZ\n"
    "  end\n"
    ":hierarchy\n"
    "  begin\n"
    "    root hip chest\r\n"
    "    hip femur\n"
    "    femur tibia\n"
    "    tibia toe\n"
    "  end";

// Joints in order: root(6) hip(0) femur(3) tibia(2) toe(3) chest(0) = 14 channels.
constexpr int kChannels = 14;

// The motion against kAsf: bone lines in a different order in every frame.
const std::string kAmc =
    "#!OML:ASF C:\\Some Path\\with spaces.ASF\r\n"
    ":FULLY-SPECIFIED\r\n"
    ":DEGREES\n"
    "1\n"
    "root 10 20 30 1 2 3\n"
    "femur 4 5 6\n"
    "tibia 7 8\n"
    "toe 9 10 11\n"
    "2\r\n"
    "toe 19 20 21\r\n"
    "root 11 21 31 -1 -2 -3e-014\r\n"
    "tibia 17 18\t\n"
    "femur 14 15 16   \n"
    "3\n"
    "tibia 27 28\n"
    "femur 24 25 26\n"
    "root 12 22 32 0 0 +0.5\n"
    "toe 29 30 31";

const std::vector<float> kFrame0 = {10, 20, 30, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
const std::vector<float> kFrame1 = {11, 21, 31, -1, -2, -3e-14f, 14, 15, 16, 17, 18, 19, 20, 21};
const std::vector<float> kFrame2 = {12, 22, 32, 0, 0, 0.5f, 24, 25, 26, 27, 28, 29, 30, 31};

// Line number (from 1) of the first line containing `needle`.
int line_of(const std::string& text, const std::string& needle) {
  const size_t at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << needle;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

// Line number of the first line that is exactly `want` (line ends and trailing blanks aside).
int line_equal(const std::string& text, const std::string& want) {
  int number = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    ++number;
    if (line == want) return number;
    pos = end + 1;
  }
  ADD_FAILURE() << "no line \"" << want << "\"";
  return -1;
}

int line_count(const std::string& text) { return 1 + static_cast<int>(std::count(text.begin(), text.end(), '\n')); }

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// Runs `f` and returns the InputError's what(), or "" (with a failure) when it does not throw.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const core::InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError was thrown";
  return "";
}

// The message starts "file:line: " and holds every key word.
void expect_error(const std::string& what, const std::string& file, int line,
                  std::initializer_list<std::string> words) {
  const std::string where = file + ":" + std::to_string(line) + ": ";
  ASSERT_FALSE(what.empty());
  EXPECT_EQ(what.rfind(where, 0), 0u) << "expected it to start with \"" << where << "\": " << what;
  for (const std::string& w : words) EXPECT_NE(what.find(w), std::string::npos) << "no \"" << w << "\" in: " << what;
}

std::string asf_error(const std::string& text) {
  return error_of([&] { parse_asf(text, "bad.asf"); });
}

std::string amc_error(const std::string& text) {
  const RawSkeleton sk = parse_asf(kAsf, "test.asf");
  return error_of([&] { parse_amc(text, "bad.amc", sk, "some/dir/test.asf", 120.0); });
}

void expect_vec(const glm::vec3& got, const glm::vec3& want, float tol = 1e-5f) {
  EXPECT_NEAR(got.x, want.x, tol);
  EXPECT_NEAR(got.y, want.y, tol);
  EXPECT_NEAR(got.z, want.z, tol);
}

std::vector<float> frame_values(const RawClip& clip, int frame) {
  const auto first = clip.values.begin() + static_cast<long>(frame) * clip.skeleton.channel_count;
  return std::vector<float>(first, first + clip.skeleton.channel_count);
}

// ---------------------------------------------------------------------------- ASF

TEST(AsfTest, ReadsHierarchyInDepthFirstOrder) {
  const RawSkeleton sk = parse_asf(kAsf, "test.asf");
  ASSERT_EQ(sk.joints.size(), 6u);
  const std::vector<std::string> names = {"root", "hip", "femur", "tibia", "toe", "chest"};
  const std::vector<int> parents = {-1, 0, 1, 2, 3, 0};
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(sk.joints[i].name, names[i]);
    EXPECT_EQ(sk.joints[i].parent, parents[i]) << names[i];
    EXPECT_TRUE(sk.joints[i].carried_by_own_rotation) << names[i];
  }
  EXPECT_DOUBLE_EQ(sk.metres_per_unit, 0.0254 / 0.5);
  EXPECT_TRUE(sk.degrees);
}

TEST(AsfTest, OffsetsAreUnitDirectionTimesLength) {
  const RawSkeleton sk = parse_asf(kAsf, "test.asf");
  ASSERT_EQ(sk.joints.size(), 6u);
  expect_vec(sk.joints[0].offset, {1, 2, 3});  // root position
  expect_vec(sk.joints[1].offset, {2, 0, 0});
  expect_vec(sk.joints[2].offset, {0, -3, 0});  // direction 0 -2 0 normalised
  expect_vec(sk.joints[3].offset, {0, -4, 0});  // -2.4699e-014 -1 0
  EXPECT_NEAR(sk.joints[3].offset.x, -4 * 2.4699e-14, 1e-18);
  expect_vec(sk.joints[4].offset, {0, 0, 1});
  expect_vec(sk.joints[5].offset, {0, 5, 0});
}

TEST(AsfTest, ChannelsFollowDofOrder) {
  const RawSkeleton sk = parse_asf(kAsf, "test.asf");
  ASSERT_EQ(sk.joints.size(), 6u);
  EXPECT_EQ(sk.channel_count, kChannels);
  const std::vector<int> first = {0, 6, 6, 9, 11, 14};
  const std::vector<int> count = {6, 0, 3, 2, 3, 0};
  for (size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(sk.joints[i].first_channel, first[i]) << sk.joints[i].name;
    EXPECT_EQ(sk.joints[i].channel_count, count[i]) << sk.joints[i].name;
  }
  auto rotations = [&](int j) {
    std::vector<std::pair<int, int>> out;
    for (const RawRotation& r : sk.joints[j].rotations) out.push_back({r.axis, r.slot});
    return out;
  };
  using Rot = std::vector<std::pair<int, int>>;
  // Root: order TX TY TZ RX RY RZ, axis ZYX (z first) -> Rx * Ry * Rz.
  EXPECT_EQ(rotations(0), (Rot{{0, 3}, {1, 4}, {2, 5}}));
  EXPECT_EQ(sk.joints[0].translation_slot, (std::array<int, 3>{0, 1, 2}));
  EXPECT_TRUE(rotations(1).empty());
  // dof rx ry rz -> Rz * Ry * Rx.
  EXPECT_EQ(rotations(2), (Rot{{2, 2}, {1, 1}, {0, 0}}));
  // dof rz rx -> Rx * Rz.
  EXPECT_EQ(rotations(3), (Rot{{0, 1}, {2, 0}}));
  // dof l ty ry.
  EXPECT_EQ(rotations(4), (Rot{{1, 2}}));
  EXPECT_EQ(sk.joints[4].length_slot, 0);
  EXPECT_EQ(sk.joints[4].translation_slot, (std::array<int, 3>{-1, 1, -1}));
  for (int j : {1, 2, 3, 5}) {
    EXPECT_EQ(sk.joints[j].length_slot, -1);
    EXPECT_EQ(sk.joints[j].translation_slot, (std::array<int, 3>{-1, -1, -1}));
  }
}

TEST(AsfTest, AxisGivesPreAndItsInverseAsPost) {
  const RawSkeleton sk = parse_asf(kAsf, "test.asf");
  ASSERT_EQ(sk.joints.size(), 6u);
  const glm::vec3 x(1, 0, 0), y(0, 1, 0);
  // femur: axis 0 0 90 XYZ = Rz(90).
  expect_vec(sk.joints[2].pre * x, {0, 1, 0});
  expect_vec(sk.joints[2].pre * y, {-1, 0, 0});
  // tibia: axis 90 0 90 ZYX = Rx(90) * Rz(90) (z applied first); XYZ would give (0, 1, 0).
  expect_vec(sk.joints[3].pre * x, {0, 0, 1});
  expect_vec(sk.joints[3].pre * y, {-1, 0, 0});
  for (int j = 1; j < 6; ++j) {
    const glm::mat3 id = sk.joints[j].pre * sk.joints[j].post;
    for (int c = 0; c < 3; ++c) expect_vec(id[c], glm::vec3(c == 0, c == 1, c == 2));
  }
  // Root: orientation 0 0 90 is pre; post stays identity.
  expect_vec(sk.joints[0].pre * x, {0, 1, 0});
  for (int c = 0; c < 3; ++c) expect_vec(sk.joints[0].post[c], glm::vec3(c == 0, c == 1, c == 2));
}

TEST(AsfTest, RadiansAndDefaultUnits) {
  // No :units at all: 0.0254 m per unit, degrees.
  const std::string no_units =
      replaced(replaced(replaced(replaced(kAsf, ":units\n", ""), "  mass 1.0\n", ""), "  length 0.5   \n", ""),
               "  angle deg\n", "");
  const RawSkeleton plain = parse_asf(no_units, "plain.asf");
  EXPECT_DOUBLE_EQ(plain.metres_per_unit, 0.0254);
  EXPECT_TRUE(plain.degrees);

  // angle rad: axis angles are radians.
  std::string rad = replaced(kAsf, "angle deg", "angle rad");
  rad = replaced(rad, "axis 0 0 90 XYZ", "axis 0 0 1.5707963267948966 XYZ");
  const RawSkeleton sk = parse_asf(rad, "rad.asf");
  EXPECT_FALSE(sk.degrees);
  expect_vec(sk.joints[2].pre * glm::vec3(1, 0, 0), {0, 1, 0});
}

TEST(AsfTest, ReadsFromFile) {
  testing::TempDir dir;
  testing::write_text(dir / "test.asf", kAsf);
  const RawSkeleton sk = read_asf(dir / "test.asf");
  EXPECT_EQ(sk.joints.size(), 6u);
  const std::string what = error_of([&] { read_asf(dir / "missing.asf"); });
  EXPECT_NE(what.find("missing.asf"), std::string::npos) << what;
}

TEST(AsfTest, BadNumberIsQuoted) {
  const std::string text = replaced(kAsf, "direction 0 -2 0", "direction 0 -2,5 0");
  expect_error(asf_error(text), "bad.asf", line_of(text, "-2,5"), {"\"-2,5\"", "direction"});
  const std::string len = replaced(kAsf, "length 4", "length 4x");
  expect_error(asf_error(len), "bad.asf", line_of(len, "length 4x"), {"\"4x\"", "length"});
  const std::string lim = replaced(kAsf, "(-70.0 70.0)", "(-70.0 seventy)");
  expect_error(asf_error(lim), "bad.asf", line_of(lim, "seventy"), {"\"seventy\"", "limit"});
  const std::string id = replaced(kAsf, "id 3", "id 3.5");
  expect_error(asf_error(id), "bad.asf", line_of(id, "id 3.5"), {"\"3.5\"", "id"});
}

TEST(AsfTest, HierarchyCycle) {
  // femur and tibia hang from each other, not from root.
  std::string text = replaced(kAsf, "    hip femur\n", "    tibia femur\n");
  expect_error(asf_error(text), "bad.asf", line_of(text, "tibia femur"),
               {"not reachable from root", "cycle", "femur -> tibia -> femur"});
  const std::string self = replaced(kAsf, "    tibia toe\n", "    toe toe\n");
  expect_error(asf_error(self), "bad.asf", line_of(self, "toe toe"), {"toe", "its own parent"});
}

TEST(AsfTest, BoneWithTwoParents) {
  const std::string text = replaced(kAsf, "    tibia toe\n", "    tibia toe\n    hip tibia\n");
  expect_error(asf_error(text), "bad.asf", line_of(text, "hip tibia"),
               {"bone tibia has two parents", "femur", "hip", "line " + std::to_string(line_of(text, "femur tibia"))});
}

TEST(AsfTest, BoneNotReachableFromRoot) {
  const std::string text = replaced(kAsf, "    root hip chest\r\n", "    root hip\r\n");
  expect_error(asf_error(text), "bad.asf", line_of(text, "name chest") - 2,
               {"bone chest is not reachable from root", "no parent"});
  // A bone whose own parent link is missing (its children are unreachable too).
  const std::string below = replaced(kAsf, "    hip femur\n", "");
  expect_error(asf_error(below), "bad.asf", line_of(below, "name femur") - 2,
               {"bone femur is not reachable from root", "no parent"});
}

TEST(AsfTest, HierarchyNamesUnknownBone) {
  const std::string child = replaced(kAsf, "    tibia toe\n", "    tibia toe knee\n");
  expect_error(asf_error(child), "bad.asf", line_of(child, "toe knee"), {"unknown bone \"knee\""});
  const std::string parent = replaced(kAsf, "    tibia toe\n", "    shin toe\n");
  expect_error(asf_error(parent), "bad.asf", line_of(parent, "shin toe"), {"unknown bone \"shin\""});
}

TEST(AsfTest, TruncatedBlocks) {
  // A bone block cut off by the next keyword.
  const std::string cut = replaced(kAsf, "     axis 0 0 0 XYZ\n  end\n:hierarchy", "     axis 0 0 0 XYZ\n:hierarchy");
  expect_error(
      asf_error(cut), "bad.asf", line_of(cut, ":hierarchy"),
      {"bone block begun at line " + std::to_string(line_of(cut, "name chest") - 2), "no \"end\"", ":hierarchy"});
  // A file that ends inside a bone block.
  const std::string head = kAsf.substr(0, kAsf.find("     length 1\n"));
  expect_error(asf_error(head), "bad.asf", line_of(head, "direction 0 0 1"),
               {"bone block begun at line", "no \"end\"", "the file ends"});
  // ... and inside the hierarchy.
  const std::string hier = kAsf.substr(0, kAsf.rfind("  end"));
  expect_error(asf_error(hier), "bad.asf", line_of(hier, "tibia toe"),
               {":hierarchy block begun at line " + std::to_string(line_of(hier, ":hierarchy") + 1), "no \"end\""});
  // A second `begin` before the first bone's `end`.
  const std::string twice =
      replaced(kAsf, "     axis 0 0 0 XYZ\n  end\n  begin\r\n", "     axis 0 0 0 XYZ\n  begin\r\n");
  expect_error(asf_error(twice), "bad.asf", line_of(twice, "name femur") - 2,
               {"\"begin\" inside", "\"end\" is missing"});
}

TEST(AsfTest, DuplicateBoneName) {
  const std::string text = replaced(kAsf, "name chest", "name femur");
  expect_error(asf_error(text), "bad.asf", line_of(text, "name femur\n     direction 0 1 0"),
               {"bone femur is defined twice", "line " + std::to_string(line_of(text, "name femur"))});
}

TEST(AsfTest, UnknownDof) {
  const std::string text = replaced(kAsf, "dof rz rx", "dof rz rw");
  expect_error(asf_error(text), "bad.asf", line_of(text, "rz rw"), {"unknown dof \"rw\""});
  const std::string twice = replaced(kAsf, "dof rz rx", "dof rz rz");
  expect_error(asf_error(twice), "bad.asf", line_of(twice, "rz rz"), {"\"rz\"", "twice"});
  const std::string root = replaced(kAsf, "order TX TY TZ RX RY RZ", "order TX TY TZ RX RY RQ");
  expect_error(asf_error(root), "bad.asf", line_of(root, "RQ"), {"unknown root channel \"RQ\""});
}

TEST(AsfTest, OtherBadGeometry) {
  const std::string zero = replaced(kAsf, "direction 0 0 1", "direction 0 0 0");
  expect_error(asf_error(zero), "bad.asf", line_of(zero, "direction 0 0 0"), {"bone toe", "zero direction"});
  const std::string no_length = replaced(kAsf, "     length 5\n", "");
  expect_error(asf_error(no_length), "bad.asf", line_of(no_length, "name chest") - 2, {"bone chest has no length"});
  const std::string order = replaced(kAsf, "axis 0 0 90 XYZ", "axis 0 0 90 XYY");
  expect_error(asf_error(order), "bad.asf", line_of(order, "XYY"), {"\"XYY\"", "order"});
  const std::string limits = replaced(kAsf, "\tlimits (-10 170) (-20 20)\n", "\tlimits (-10 170)\n");
  expect_error(asf_error(limits), "bad.asf", line_of(limits, "limits (-10 170)"), {"tibia", "1 limits", "2 dof"});
  const std::string no_root = replaced(replaced(kAsf, ":root\r\n", ":rot\r\n"), "root hip chest", "hip chest");
  expect_error(asf_error(no_root), "bad.asf", line_count(no_root), {"the file ends without a :root section"});
}

// ---------------------------------------------------------------------------- AMC

TEST(AmcTest, ValuesLandInChannelSlotsWhateverTheLineOrder) {
  const RawSkeleton sk = parse_asf(kAsf, "test.asf");
  const RawClip clip = parse_amc(kAmc, "data/walk_01.amc", sk, "data/test.asf", 60.0);
  EXPECT_EQ(clip.name, "walk_01");
  EXPECT_EQ(clip.source, "data/walk_01.amc");
  EXPECT_EQ(clip.skeleton_source, "data/test.asf");
  EXPECT_DOUBLE_EQ(clip.fps, 60.0);
  EXPECT_EQ(clip.skeleton.joints.size(), sk.joints.size());
  EXPECT_EQ(clip.skeleton.channel_count, kChannels);
  ASSERT_EQ(clip.frame_count, 3);
  ASSERT_EQ(clip.values.size(), 3u * kChannels);
  EXPECT_EQ(frame_values(clip, 0), kFrame0);
  EXPECT_EQ(frame_values(clip, 1), kFrame1);
  EXPECT_EQ(frame_values(clip, 2), kFrame2);
}

// The reader finds lines, comments and tokens in one scan (indexer/asf_amc.cc AmcScanner):
// a comment after values or glued to one, a frame number with a comment, blank lines of
// blanks and a form feed all read as the line-by-line reader read them, and an error
// after them still names its own line.
TEST(AmcTest, CommentsAndBlankLinesAnywhere) {
  const RawSkeleton sk = parse_asf(kAsf, "test.asf");
  std::string text = replaced(kAmc, "femur 4 5 6\n", "femur 4 5 6 # knee up\n   \t\n\f\n");
  text = replaced(text, "2\r\n", "2 # second frame\r\n");
  text = replaced(text, "tibia 17 18\t\n", "tibia 17 18#glued\n#\n");
  text = replaced(text, "root 12 22 32 0 0 +0.5\n", "\t root   12\t22 32 0 0 +0.5 \r\n");
  const RawClip clip = parse_amc(text, "walk.amc", sk, "test.asf", 120.0);
  ASSERT_EQ(clip.frame_count, 3);
  EXPECT_EQ(frame_values(clip, 0), kFrame0);
  EXPECT_EQ(frame_values(clip, 1), kFrame1);
  EXPECT_EQ(frame_values(clip, 2), kFrame2);
  const std::string bad = replaced(text, "femur 24 25 26", "femur 24 25 x26");
  expect_error(amc_error(bad), "bad.amc", line_of(bad, "x26"), {"frame 3", "\"x26\""});
  const std::string extra = replaced(text, "toe 19 20 21", "toe 19 20 21 22 # one too many");
  expect_error(amc_error(extra), "bad.amc", line_of(extra, "toe 19 20 21 22"), {"bone toe has 4 values"});
}

// Room for the values is reserved from the first frame's length in bytes; later frames
// written longer than it (more digits) must still all be read.
TEST(AmcTest, FramesLongerThanTheFirstAreAllRead) {
  const RawSkeleton sk = parse_asf(kAsf, "test.asf");
  std::string text = ":DEGREES\n1\nroot 1 2 3 4 5 6\nfemur 1 2 3\ntibia 1 2\ntoe 1 2 3\n";
  const int frames = 500;
  for (int f = 2; f <= frames; ++f) {
    const std::string v = std::to_string(f) + ".12345678";
    text += std::to_string(f) + "\nroot " + v + " " + v + " " + v + " " + v + " " + v + " " + v + "\nfemur " + v + " " +
            v + " " + v + "\ntibia " + v + " " + v + "\ntoe " + v + " " + v + " " + v + "\n";
  }
  const RawClip clip = parse_amc(text, "long.amc", sk, "test.asf", 120.0);
  ASSERT_EQ(clip.frame_count, frames);
  ASSERT_EQ(clip.values.size(), static_cast<size_t>(frames) * kChannels);
  EXPECT_EQ(frame_values(clip, 0), std::vector<float>({1, 2, 3, 4, 5, 6, 1, 2, 3, 1, 2, 1, 2, 3}));
  for (int f = 2; f <= frames; ++f)
    for (float x : frame_values(clip, f - 1)) ASSERT_FLOAT_EQ(x, static_cast<float>(f) + 0.12345678f) << "frame " << f;
}

TEST(AmcTest, RadiansConvertToTheSkeletonsUnit) {
  const RawSkeleton sk = parse_asf(kAsf, "test.asf");
  const RawClip clip = parse_amc(replaced(kAmc, ":DEGREES", ":radians"), "r.amc", sk, "test.asf", 120.0);
  ASSERT_EQ(clip.frame_count, 3);
  EXPECT_TRUE(clip.skeleton.degrees);
  // Rotation channels scale by 180/pi; translations (root TX TY TZ, toe ty) and the
  // length channel (toe l) stay.
  const std::vector<bool> angle = {false, false, false, true, true,  true,  true,
                                   true,  true,  true,  true, false, false, true};
  for (int f = 0; f < 3; ++f) {
    const std::vector<float>& want = f == 0 ? kFrame0 : f == 1 ? kFrame1 : kFrame2;
    const std::vector<float> got = frame_values(clip, f);
    for (int c = 0; c < kChannels; ++c) {
      const double expected = angle[c] ? want[c] * 180.0 / kPi : want[c];
      EXPECT_NEAR(got[c], expected, 1e-4 * std::max(1.0, std::abs(expected))) << "frame " << f << " channel " << c;
    }
  }
  // The other way round: a radian skeleton reading a :DEGREES motion.
  const RawSkeleton rad = parse_asf(replaced(kAsf, "angle deg", "angle rad"), "rad.asf");
  const RawClip to_rad = parse_amc(kAmc, "d.amc", rad, "rad.asf", 120.0);
  EXPECT_FALSE(to_rad.skeleton.degrees);
  EXPECT_NEAR(to_rad.values[3], 1.0 * kPi / 180.0, 1e-7);  // root RX of frame 0
  EXPECT_NEAR(to_rad.values[0], 10.0, 1e-6);               // root TX untouched
  // No unit line: the values are taken to be in the skeleton's unit.
  const RawClip unstated = parse_amc(replaced(kAmc, ":DEGREES\n", ""), "u.amc", sk, "test.asf", 120.0);
  EXPECT_EQ(frame_values(unstated, 0), kFrame0);
}

TEST(AmcTest, ReadsFromFile) {
  testing::TempDir dir;
  testing::write_text(dir / "test.asf", kAsf);
  testing::write_text(dir / "walk_02.amc", kAmc);
  const RawSkeleton sk = read_asf(dir / "test.asf");
  const RawClip clip = read_amc(dir / "walk_02.amc", sk, (dir / "test.asf").string(), 120.0);
  EXPECT_EQ(clip.name, "walk_02");
  EXPECT_EQ(clip.source, (dir / "walk_02.amc").string());
  EXPECT_EQ(clip.frame_count, 3);
  EXPECT_EQ(frame_values(clip, 2), kFrame2);
}

TEST(AmcTest, RawFkOfReadSkeleton) {
  // Zero pose with a root translation: the root orientation Rz(90) turns the whole
  // body, so the hip's offset (2 0 0) points along +y.
  const RawSkeleton sk = parse_asf(kAsf, "test.asf");
  const RawClip clip =
      parse_amc("1\nroot 1 1 1 0 0 0\nfemur 0 0 0\ntibia 0 0\ntoe 0 0 0\n", "z.amc", sk, "test.asf", 120);
  std::vector<glm::vec3> positions;
  std::vector<glm::mat3> carriers;
  raw_forward_kinematics(clip, 0, positions, carriers);
  ASSERT_EQ(positions.size(), 6u);
  const float s = static_cast<float>(sk.metres_per_unit);
  expect_vec(positions[0], glm::vec3(2, 3, 4) * s);
  expect_vec(positions[1], glm::vec3(2, 5, 4) * s);   // hip: + Rz90 (2 0 0)
  expect_vec(positions[2], glm::vec3(5, 5, 4) * s);   // femur: + Rz90 (0 -3 0)
  expect_vec(positions[5], glm::vec3(-3, 3, 4) * s);  // chest: root + Rz90 (0 5 0)
}

TEST(AmcTest, BoneNotInSkeleton) {
  const std::string text = replaced(kAmc, "femur 14 15 16", "lfoo 14 15 16");
  expect_error(amc_error(text), "bad.amc", line_of(text, "lfoo"),
               {"frame 2", "bone \"lfoo\" is not in skeleton test.asf"});
}

TEST(AmcTest, BoneMissingFromFrame) {
  const std::string text = replaced(kAmc, "tibia 17 18\t\n", "");
  expect_error(amc_error(text), "bad.amc", line_equal(text, "2"), {"frame 2 has no line for bone tibia"});
}

TEST(AmcTest, WrongValueCount) {
  const std::string few = replaced(kAmc, "femur 14 15 16", "femur 14 15");
  expect_error(amc_error(few), "bad.amc", line_of(few, "femur 14 15"),
               {"frame 2: bone femur has 2 values, skeleton test.asf gives it 3 dof"});
  const std::string many = replaced(kAmc, "tibia 7 8", "tibia 7 8 9 10");
  expect_error(amc_error(many), "bad.amc", line_of(many, "tibia 7 8"),
               {"frame 1: bone tibia has 4 values, skeleton test.asf gives it 2 dof"});
  const std::string none = replaced(kAmc, "tibia 7 8", "tibia");
  expect_error(amc_error(none), "bad.amc", line_of(none, "tibia\n"), {"bone tibia has 0 values"});
}

TEST(AmcTest, BadNumberIsQuoted) {
  const std::string text = replaced(kAmc, "femur 24 25 26", "femur 24 2.5.1 26");
  expect_error(amc_error(text), "bad.amc", line_of(text, "2.5.1"), {"frame 3", "femur", "\"2.5.1\""});
  const std::string nan = replaced(kAmc, "toe 9 10 11", "toe 9 nan 11");
  expect_error(amc_error(nan), "bad.amc", line_of(nan, "toe 9 nan"), {"\"nan\""});
}

TEST(AmcTest, TruncatedLastFrame) {
  const std::string text = kAmc.substr(0, kAmc.rfind("\ntoe 29"));
  expect_error(amc_error(text), "bad.amc", line_equal(text, "3"),
               {"frame 3 has no line for bone toe", "the file ends"});
  // A frame number with nothing after it.
  const std::string bare = kAmc + "\n4\n";
  expect_error(amc_error(bare), "bad.amc", line_equal(bare, "4"),
               {"frame 4 has no line for bone root", "the file ends"});
}

TEST(AmcTest, NonContiguousFrames) {
  const std::string text = replaced(kAmc, "\n3\n", "\n5\n");
  expect_error(amc_error(text), "bad.amc", line_equal(text, "5"), {"frame numbers jump from 2 to 5", "expected 3"});
}

TEST(AmcTest, NoFrames) {
  const std::string text = ":FULLY-SPECIFIED\n:DEGREES\n";
  expect_error(amc_error(text), "bad.amc", 2, {"without any frames"});
}

TEST(AmcTest, OtherBadStructure) {
  const std::string twice = replaced(kAmc, "femur 4 5 6\n", "femur 4 5 6\nfemur 4 5 6\n");
  expect_error(amc_error(twice), "bad.amc", line_of(twice, "femur 4 5 6") + 1,
               {"frame 1", "bone femur appears twice", "line " + std::to_string(line_of(twice, "femur 4 5 6"))});
  const std::string early = replaced(kAmc, ":DEGREES\n1\n", ":DEGREES\nroot 1 2 3 4 5 6\n1\n");
  expect_error(amc_error(early), "bad.amc", line_of(early, "root 1 2"), {"expected a frame number", "\"root\""});
  const std::string both = replaced(kAmc, ":DEGREES\n", ":DEGREES\n:RADIANS\n");
  expect_error(amc_error(both), "bad.amc", line_of(both, ":RADIANS"), {":DEGREES", ":RADIANS"});
}

// -------------------------------------------------------------- shared CMU corpus

std::filesystem::path cmu_asf(const std::string& subject) {
  return testing::shared_mocap() / "cmu" / subject / (subject + ".asf");
}

TEST(AsfTest, ReadsEveryCmuSkeleton) {
  S2M_REQUIRE_SHARED_MOCAP();
  int subjects = 0, folders = 0;
  for (const auto& entry : std::filesystem::directory_iterator(testing::shared_mocap() / "cmu")) {
    if (!entry.is_directory()) continue;
    ++folders;
    const std::string subject = entry.path().filename().string();
    SCOPED_TRACE(subject);
    const RawSkeleton sk = read_asf(cmu_asf(subject));
    ++subjects;
    ASSERT_EQ(sk.joints.size(), 31u);
    EXPECT_EQ(sk.channel_count, 62);
    EXPECT_NEAR(sk.metres_per_unit, 0.0254 / 0.45, 1e-12);
    EXPECT_TRUE(sk.degrees);
    EXPECT_EQ(sk.joints[0].name, "root");
    EXPECT_EQ(sk.joints[0].channel_count, 6);
    EXPECT_EQ(sk.joints[1].name, "lhipjoint");
    EXPECT_EQ(sk.joints[1].channel_count, 0);
    EXPECT_EQ(sk.joints[2].name, "lfemur");
    EXPECT_EQ(sk.joints[2].parent, 1);
    EXPECT_EQ(sk.joints[2].rotations.size(), 3u);
    int channels = 0;
    for (size_t i = 1; i < sk.joints.size(); ++i) {
      EXPECT_LT(sk.joints[i].parent, static_cast<int>(i));
      EXPECT_GE(sk.joints[i].parent, 0);
      EXPECT_EQ(sk.joints[i].first_channel, channels + 6);
      channels += sk.joints[i].channel_count;
    }
  }
  // Every subject folder of the corpus has its skeleton read (16 in the first release, 23 now).
  EXPECT_EQ(subjects, folders);
  EXPECT_GE(subjects, 16);
}

TEST(AmcTest, ReadsCmuSubjects) {
  S2M_REQUIRE_SHARED_MOCAP();
  // Frame counts from the corpus README.
  const std::map<std::string, int> frames = {
      {"07_03", 415},   {"07_05", 517},   {"131_01", 994},  {"131_02", 1247}, {"131_03", 1102}, {"131_04", 1086},
      {"131_05", 1264}, {"131_06", 1184}, {"131_07", 691},  {"131_08", 784},  {"131_09", 2293}, {"131_10", 1777},
      {"131_11", 1168}, {"131_12", 767},  {"131_13", 1316}, {"131_14", 1932}, {"16_01", 322},   {"16_02", 466},
      {"16_03", 410},   {"16_04", 380},   {"16_05", 295},   {"16_06", 407},   {"16_07", 422},   {"16_09", 496},
      {"16_10", 461},   {"16_24", 297},   {"16_25", 284}};
  int read = 0;
  for (const std::string subject : {"07", "131", "16"}) {
    const RawSkeleton sk = read_asf(cmu_asf(subject));
    for (const auto& entry : std::filesystem::directory_iterator(testing::shared_mocap() / "cmu" / subject)) {
      if (entry.path().extension() != ".amc") continue;
      const std::string stem = entry.path().stem().string();
      SCOPED_TRACE(stem);
      const RawClip clip = read_amc(entry.path(), sk, cmu_asf(subject).string(), 120.0);
      ++read;
      EXPECT_EQ(clip.name, stem);
      ASSERT_TRUE(frames.count(stem));
      EXPECT_EQ(clip.frame_count, frames.at(stem));
      EXPECT_EQ(clip.values.size(), static_cast<size_t>(clip.frame_count) * 62);
    }
  }
  EXPECT_EQ(read, static_cast<int>(frames.size()));
}

TEST(AmcTest, CmuValuesAndFinalLineWithoutNewline) {
  S2M_REQUIRE_SHARED_MOCAP();
  const RawSkeleton s07 = read_asf(cmu_asf("07"));
  const RawClip walk = read_amc(testing::shared_mocap() / "cmu/07/07_05.amc", s07, "07.asf", 120.0);
  ASSERT_EQ(walk.frame_count, 517);
  // Frame 1: "root 7.46593 15.9937 -36.7321 7.11356 1.31487 -3.66776",
  //          "lfemur -40.6897 6.42258 -16.3516" (its line comes last but one).
  const std::vector<float> root(walk.values.begin(), walk.values.begin() + 6);
  EXPECT_EQ(root, (std::vector<float>{7.46593f, 15.9937f, -36.7321f, 7.11356f, 1.31487f, -3.66776f}));
  const int lfemur = s07.find("lfemur");
  ASSERT_GE(lfemur, 0);
  const float* v = walk.values.data() + s07.joints[lfemur].first_channel;
  EXPECT_EQ(v[0], -40.6897f);
  EXPECT_EQ(v[1], 6.42258f);
  EXPECT_EQ(v[2], -16.3516f);

  // 16_24 ends "ltoes -1.09478" with no newline.
  const RawSkeleton s16 = read_asf(cmu_asf("16"));
  const RawClip veer = read_amc(testing::shared_mocap() / "cmu/16/16_24.amc", s16, "16.asf", 120.0);
  ASSERT_EQ(veer.frame_count, 297);
  const int ltoes = s16.find("ltoes");
  ASSERT_GE(ltoes, 0);
  EXPECT_EQ(veer.values[296 * 62 + s16.joints[ltoes].first_channel], -1.09478f);

  // The pose means a person: head well above the toes (metres, y up).
  std::vector<glm::vec3> positions;
  std::vector<glm::mat3> carriers;
  raw_forward_kinematics(walk, 0, positions, carriers);
  const float height = positions[s07.find("head")].y - positions[s07.find("ltoes")].y;
  EXPECT_GT(height, 1.2f);
  EXPECT_LT(height, 2.0f);
}

}  // namespace
}  // namespace s2m::indexer
