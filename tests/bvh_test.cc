// BVH reader: a hand-written file with every layout quirk we accept, one broken file per
// error the reader reports (message names file:line and the reason), and the shared corpus.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "indexer/raw_clip.h"
#include "indexer/readers.h"
#include "tests/test_util.h"

namespace s2m::indexer {
namespace {

// Root with 6 channels in an unusual order, a Mixamo-style name, a `{` on the JOINT line,
// an XYZ joint with an End Site, a joint with 6 channels; CRLF on some lines, tabs,
// trailing blanks, mixed-case channel names and no final newline.
const char* const kQuirky =
    "HIERARCHY\r\n"                                                                 // 1
    "ROOT mixamorig:Hips\r\n"                                                       // 2
    "{\n"                                                                           // 3
    "\tOFFSET 0.5 -2.4699e-014 0\r\n"                                               // 4
    "\tCHANNELS 6 Zrotation Xposition Yrotation Yposition Zposition Xrotation \n"   // 5
    "\tJOINT mixamorig:Spine {\n"                                                   // 6
    "\t\tOFFSET\t1 0 0\n"                                                           // 7
    "\t\tCHANNELS 3 Xrotation Yrotation Zrotation\r\n"                              // 8
    "\t\tEnd Site\n"                                                                // 9
    "\t\t{\n"                                                                       // 10
    "\t\t\tOFFSET 1 0 0   \n"                                                       // 11
    "\t\t}\n"                                                                       // 12
    "\t}\n"                                                                         // 13
    "\tJOINT Leg\n"                                                                 // 14
    "\t{\n"                                                                         // 15
    "\t\tOFFSET 0 -1 0\n"                                                           // 16
    "\t\tCHANNELS 6 xposition YPOSITION Zposition Zrotation Yrotation Xrotation\n"  // 17
    "\t}\n"                                                                         // 18
    "}\n"                                                                           // 19
    "MOTION\r\n"                                                                    // 20
    "Frames:\t2\n"                                                                  // 21
    "Frame Time: .0083333\r\n"                                                      // 22
    "0 1 90 2 3 0\t0 0 0 0.5 0 0 0 0 0\r\n"                                         // 23
    "0 0 0 0 0 0 90 90 0 1e-3 +2 -0 7 8 -2.4699e-014";                              // 24

// The smallest sensible file, for the broken variants below: 9 channels, 2 frames.
const char* const kSmall =
    "HIERARCHY\n"                                                                 // 1
    "ROOT Hips\n"                                                                 // 2
    "{\n"                                                                         // 3
    "  OFFSET 0 0 0\n"                                                            // 4
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"  // 5
    "  JOINT Chest\n"                                                             // 6
    "  {\n"                                                                       // 7
    "    OFFSET 0 1 0\n"                                                          // 8
    "    CHANNELS 3 Zrotation Yrotation Xrotation\n"                              // 9
    "    End Site\n"                                                              // 10
    "    {\n"                                                                     // 11
    "      OFFSET 0 1 0\n"                                                        // 12
    "    }\n"                                                                     // 13
    "  }\n"                                                                       // 14
    "}\n"                                                                         // 15
    "MOTION\n"                                                                    // 16
    "Frames: 2\n"                                                                 // 17
    "Frame Time: 0.0333333\n"                                                     // 18
    "0 1 2 3 4 5 6 7 8\n"                                                         // 19
    "9 10 11 12 13 14 15 16 17\n";                                                // 20

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// kSmall with its line `n` (from 1) replaced by `text` (which may hold several lines).
std::string with_line(int n, const std::string& text) {
  std::vector<std::string> lines = split_lines(kSmall);
  lines.at(n - 1) = text;
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  return out;
}

// The first `n` lines of kSmall.
std::string first_lines(int n) {
  std::vector<std::string> lines = split_lines(kSmall);
  std::string out;
  for (int i = 0; i < n; ++i) out += lines.at(i) + "\n";
  return out;
}

// Parses `text` as "file.bvh" and checks the InputError names `where` ("file.bvh:12:")
// and every one of `words`.
void expect_error(const std::string& text, const std::string& where, std::initializer_list<std::string> words) {
  try {
    parse_bvh(text, "file.bvh");
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const core::InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(where, 0), 0u) << "expected it to start with " << where << ": " << msg;
    for (const std::string& w : words) EXPECT_NE(msg.find(w), std::string::npos) << "no \"" << w << "\" in: " << msg;
  }
}

void expect_vec(const glm::vec3& got, const glm::vec3& want) {
  EXPECT_NEAR(got.x, want.x, 1e-5f);
  EXPECT_NEAR(got.y, want.y, 1e-5f);
  EXPECT_NEAR(got.z, want.z, 1e-5f);
}

void expect_rotations(const RawJoint& j, std::initializer_list<RawRotation> want) {
  ASSERT_EQ(j.rotations.size(), want.size()) << j.name;
  size_t i = 0;
  for (const RawRotation& r : want) {
    EXPECT_EQ(j.rotations[i].axis, r.axis) << j.name << " rotation " << i;
    EXPECT_EQ(j.rotations[i].slot, r.slot) << j.name << " rotation " << i;
    ++i;
  }
}

TEST(BvhTest, QuirkyFileParsesToTheExpectedSkeleton) {
  const RawClip clip = parse_bvh(kQuirky, "dir/quirky.bvh");
  EXPECT_EQ(clip.name, "quirky");
  EXPECT_EQ(clip.source, "dir/quirky.bvh");
  EXPECT_EQ(clip.skeleton_source, "dir/quirky.bvh");
  EXPECT_DOUBLE_EQ(clip.fps, 120.0);  // 1 / .0083333 = 120.0005, snapped to the integer rate
  EXPECT_TRUE(clip.skeleton.degrees);
  EXPECT_EQ(clip.skeleton.metres_per_unit, 1.0);

  const RawSkeleton& sk = clip.skeleton;
  ASSERT_EQ(sk.joints.size(), 4u);
  EXPECT_EQ(sk.channel_count, 15);
  const RawJoint& hips = sk.joints[0];
  const RawJoint& spine = sk.joints[1];
  const RawJoint& end = sk.joints[2];
  const RawJoint& leg = sk.joints[3];
  EXPECT_EQ(hips.name, "mixamorig:Hips");
  EXPECT_EQ(spine.name, "mixamorig:Spine");
  EXPECT_EQ(end.name, "mixamorig:Spine_End");
  EXPECT_EQ(leg.name, "Leg");
  EXPECT_EQ(hips.parent, -1);
  EXPECT_EQ(spine.parent, 0);
  EXPECT_EQ(end.parent, 1);
  EXPECT_EQ(leg.parent, 0);

  EXPECT_EQ(hips.offset, glm::vec3(0.5f, -2.4699e-14f, 0.0f));
  EXPECT_EQ(spine.offset, glm::vec3(1, 0, 0));
  EXPECT_EQ(end.offset, glm::vec3(1, 0, 0));
  EXPECT_EQ(leg.offset, glm::vec3(0, -1, 0));
  for (const RawJoint& j : sk.joints) {
    EXPECT_EQ(j.pre, glm::mat3(1.0f)) << j.name;
    EXPECT_EQ(j.post, glm::mat3(1.0f)) << j.name;
    EXPECT_FALSE(j.carried_by_own_rotation) << j.name;
    EXPECT_EQ(j.length_slot, -1) << j.name;
  }

  // Channel blocks follow file order; slots are positions within a joint's block.
  EXPECT_EQ(hips.first_channel, 0);
  EXPECT_EQ(hips.channel_count, 6);
  expect_rotations(hips, {{2, 0}, {1, 2}, {0, 5}});  // Zrotation .. Yrotation .. Xrotation
  EXPECT_EQ(hips.translation_slot, (std::array<int, 3>{1, 3, 4}));
  EXPECT_EQ(spine.first_channel, 6);
  EXPECT_EQ(spine.channel_count, 3);
  expect_rotations(spine, {{0, 0}, {1, 1}, {2, 2}});  // M = Rx * Ry * Rz
  EXPECT_EQ(spine.translation_slot, (std::array<int, 3>{-1, -1, -1}));
  EXPECT_EQ(end.channel_count, 0);
  EXPECT_TRUE(end.rotations.empty());
  EXPECT_EQ(end.translation_slot, (std::array<int, 3>{-1, -1, -1}));
  EXPECT_EQ(leg.first_channel, 9);
  EXPECT_EQ(leg.channel_count, 6);
  expect_rotations(leg, {{2, 3}, {1, 4}, {0, 5}});
  EXPECT_EQ(leg.translation_slot, (std::array<int, 3>{0, 1, 2}));

  ASSERT_EQ(clip.frame_count, 2);
  // [frame * 15 + channel]: hips 0-5, spine 6-8, leg 9-14.
  std::vector<float> want = {0, 1, 90, 2, 3, 0, 0, 0, 0, 0.5f, 0, 0, 0, 0, 0};
  for (float v : {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 90.0f, 90.0f, 0.0f, 1e-3f, 2.0f, -0.0f, 7.0f, 8.0f, -2.4699e-14f})
    want.push_back(v);
  EXPECT_EQ(clip.values, want);
}

// The raw joint model read back through forward kinematics: position channels add to
// the root's OFFSET, a child is carried by its parent's rotation, and rotation channels
// compose left to right in file order.
TEST(BvhTest, QuirkyFilePosesThroughForwardKinematics) {
  const RawClip clip = parse_bvh(kQuirky, "quirky.bvh");
  std::vector<glm::vec3> p;
  std::vector<glm::mat3> carriers;

  // Frame 0: hips at (1, 2, 3) (position channels replace the OFFSET (0.5, 0, 0), as in
  // Blender) and turned 90 degrees about y (x goes to -z).
  raw_forward_kinematics(clip, 0, p, carriers);
  ASSERT_EQ(p.size(), 4u);
  expect_vec(p[0], {1.0f, 2.0f, 3.0f});
  expect_vec(p[1], {1.0f, 2.0f, 2.0f});
  expect_vec(p[2], {1.0f, 2.0f, 1.0f});
  expect_vec(p[3], {1.0f, 2.0f, 2.5f});  // Leg: its translation (0.5, 0, 0) in place of its OFFSET (0, -1, 0)

  // Frame 1: the spine's "Xrotation Yrotation Zrotation" = (90, 90, 0) means Rx(90) * Ry(90),
  // which takes the end site's offset (1, 0, 0) to (0, 1, 0); Ry(90) * Rx(90) would give (0, 0, -1).
  raw_forward_kinematics(clip, 1, p, carriers);
  expect_vec(p[0], {0.0f, 0.0f, 0.0f});
  expect_vec(p[1], {1.0f, 0.0f, 0.0f});
  expect_vec(p[2], {1.0f, 1.0f, 0.0f});
  expect_vec(p[3], {0.001f, 2.0f, 0.0f});
}

TEST(BvhTest, ValuesMayWrapAcrossLines) {
  const RawClip clip = parse_bvh(with_line(19, "0 1 2 3 4\n5 6 7 8"), "file.bvh");
  ASSERT_EQ(clip.frame_count, 2);
  std::vector<float> want;
  for (int i = 0; i < 18; ++i) want.push_back(static_cast<float>(i));
  EXPECT_EQ(clip.values, want);

  const RawClip split3 = parse_bvh(first_lines(18) + "0 1 2\n3 4 5\n\n6 7 8\n9 10 11 12 13 14 15\n16 17", "file.bvh");
  EXPECT_EQ(split3.values, want);
}

TEST(BvhTest, AcceptsOneLineBlocksByteOrderMarkAndBlankLines) {
  const std::string text =
      "\xEF\xBB\xBFHIERARCHY\n"
      "ROOT Hips { OFFSET 0 0 0\n"
      "CHANNELS 3 Xposition Yposition Zposition\n"
      "End Site { OFFSET 0 2 0 } }\n"
      "MOTION\n"
      "Frames:1\n"
      "Frame Time:\t0.5\n"
      "\n"
      "1 2 3\n"
      "\n";
  const RawClip clip = parse_bvh(text, "one_line.bvh");
  ASSERT_EQ(clip.skeleton.joints.size(), 2u);
  EXPECT_EQ(clip.skeleton.joints[1].name, "Hips_End");
  EXPECT_EQ(clip.skeleton.joints[1].offset, glm::vec3(0, 2, 0));
  EXPECT_EQ(clip.fps, 2.0);
  EXPECT_EQ(clip.values, (std::vector<float>{1, 2, 3}));
}

TEST(BvhTest, ZeroFramesIsAnEmptyClip) {
  const RawClip clip = parse_bvh(first_lines(16) + "Frames: 0\nFrame Time: 0.0333333\n", "file.bvh");
  EXPECT_EQ(clip.frame_count, 0);
  EXPECT_TRUE(clip.values.empty());
  EXPECT_EQ(clip.skeleton.channel_count, 9);
}

TEST(BvhTest, ReadsFromDisk) {
  testing::TempDir dir;
  testing::write_text(dir / "walk_01.bvh", kSmall);
  const RawClip clip = read_bvh(dir / "walk_01.bvh");
  EXPECT_EQ(clip.name, "walk_01");
  EXPECT_EQ(clip.source, (dir / "walk_01.bvh").string());
  EXPECT_EQ(clip.frame_count, 2);
  EXPECT_NEAR(clip.fps, 30.0, 1e-4);

  try {
    read_bvh(dir / "missing.bvh");
    ADD_FAILURE() << "no error for a missing file";
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.file(), (dir / "missing.bvh").string());
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
}

// --- Broken input: one test per reason, each naming file:line and what was expected.

TEST(BvhTest, MissingHierarchy) {
  expect_error(with_line(1, "HIERARCY"), "file.bvh:1:", {"expected HIERARCHY", "\"HIERARCY\""});
  expect_error("", "file.bvh: ", {"expected HIERARCHY", "end of the file"});
  expect_error(with_line(2, "JOINT Hips"), "file.bvh:2:", {"expected ROOT", "\"JOINT\""});
}

TEST(BvhTest, MissingMotion) {
  expect_error(with_line(16, ""), "file.bvh:17:", {"expected MOTION", "\"Frames:\""});
  expect_error(first_lines(15), "file.bvh:15:", {"expected MOTION", "end of the file"});
}

TEST(BvhTest, UnknownKeyword) {
  expect_error(with_line(9, "    CHANELS 3 Zrotation Yrotation Xrotation"),
               "file.bvh:9:", {"expected JOINT, End Site, OFFSET, CHANNELS or }", "JOINT Chest", "\"CHANELS\""});
  expect_error(with_line(12, "      CHANNELS 1 Xrotation"),
               "file.bvh:12:", {"expected OFFSET or }", "End Site of Chest", "\"CHANNELS\""});
  expect_error(with_line(10, "    End Sight"), "file.bvh:10:", {"expected \"End Site\"", "\"Sight\""});
}

TEST(BvhTest, OffsetNotANumber) {
  expect_error(with_line(8, "    OFFSET 0 one 0"), "file.bvh:8:", {"OFFSET of Chest", "\"one\""});
  expect_error(with_line(8, "    OFFSET 0 1"), "file.bvh:8:", {"OFFSET of Chest", "end of the line"});
  expect_error(with_line(8, "    OFFSET 0 nan 0"), "file.bvh:8:", {"OFFSET of Chest", "\"nan\"", "finite"});
}

TEST(BvhTest, MissingOrRepeatedOffset) {
  expect_error(with_line(12, ""), "file.bvh:13:", {"End Site of Chest", "without an OFFSET"});
  expect_error(with_line(9, "    OFFSET 0 0 0"), "file.bvh:9:", {"JOINT Chest", "second OFFSET"});
}

TEST(BvhTest, ChannelCountDoesNotMatchNames) {
  expect_error(with_line(9, "    CHANNELS 4 Zrotation Yrotation Xrotation"),
               "file.bvh:9:", {"CHANNELS of Chest", "says 4 but lists 3"});
  expect_error(with_line(9, "    CHANNELS 2 Zrotation Yrotation Xrotation"),
               "file.bvh:9:", {"CHANNELS of Chest", "says 2 but lists 3"});
  expect_error(with_line(9, "    CHANNELS three Zrotation Yrotation Xrotation"),
               "file.bvh:9:", {"channel count", "\"three\""});
  expect_error(with_line(9, "    CHANNELS 2 Zrotation Zrotation"), "file.bvh:9:", {"\"Zrotation\"", "twice"});
}

TEST(BvhTest, UnknownChannelName) {
  expect_error(with_line(5, "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrot"),
               "file.bvh:5:", {"unknown channel", "\"Xrot\"", "CHANNELS of Hips"});
}

TEST(BvhTest, UnbalancedBracesOrTruncatedHierarchy) {
  expect_error(first_lines(12), "file.bvh:12:", {"ends inside the End Site of Chest", "expected }", "3 still open"});
  expect_error(with_line(14, ""), "file.bvh:16:", {"MOTION inside ROOT Hips", "unbalanced braces"});
  expect_error(with_line(15, "}\n}"), "file.bvh:16:", {"unbalanced braces"});
  expect_error(with_line(7, ""), "file.bvh:8:", {"expected { after JOINT Chest", "\"OFFSET\""});
}

TEST(BvhTest, BlocksOutOfOrder) {
  // Frame values follow CHANNELS in file order, so a joint's CHANNELS after its children
  // would no longer match joints[] order.
  const std::string late_channels = first_lines(4) + "  JOINT Chest\n  {\n    OFFSET 0 1 0\n  }\n" +
                                    "  CHANNELS 3 Zrotation Yrotation Xrotation\n}\n";
  expect_error(late_channels, "file.bvh:9:", {"CHANNELS of ROOT Hips", "before its children"});
  expect_error(with_line(15, "}\nROOT Other"), "file.bvh:16:", {"second ROOT"});
  expect_error(with_line(18, "Frame Time: 0.0333333 0 1 2"), "file.bvh:18:", {"unexpected \"0\"", "next line"});
}

TEST(BvhTest, DuplicateJointNames) {
  expect_error(with_line(6, "  JOINT Hips"), "file.bvh:6:", {"duplicate joint name \"Hips\"", "first at line 2"});
  // An end site's generated name can collide with a real joint.
  const std::string text =
      first_lines(5) + "  JOINT Hips_End\n  {\n    OFFSET 0 0 0\n  }\n" + "  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\n";
  expect_error(text, "file.bvh:10:", {"duplicate joint name \"Hips_End\"", "first at line 6"});
}

TEST(BvhTest, FramesNotAWholeNumber) {
  expect_error(with_line(17, "Frames: 2.5"), "file.bvh:17:", {"Frames:", "whole number", "\"2.5\""});
  expect_error(with_line(17, "Frames: -1"), "file.bvh:17:", {"Frames:", "\"-1\""});
  expect_error(with_line(17, "Frames:"), "file.bvh:17:", {"Frames:", "end of the line"});
  expect_error(with_line(17, "Frame: 2"), "file.bvh:17:", {"expected \"Frames: N\"", "\"Frame:\""});
}

TEST(BvhTest, FrameTimeNotPositive) {
  expect_error(with_line(18, "Frame Time: 0"), "file.bvh:18:", {"Frame Time:", "above 0", "\"0\""});
  expect_error(with_line(18, "Frame Time: -0.01"), "file.bvh:18:", {"Frame Time:", "\"-0.01\""});
  expect_error(with_line(18, "Frame Time: inf"), "file.bvh:18:", {"Frame Time:", "\"inf\""});
  expect_error(with_line(18, "Frame Time: nan"), "file.bvh:18:", {"Frame Time:", "\"nan\""});
  expect_error(with_line(18, "Frame Rate: 30"), "file.bvh:18:", {"expected \"Frame Time: seconds\""});
}

TEST(BvhTest, FrameWithTooFewValues) {
  expect_error(with_line(19, "0 1 2 3 4 5 6 7"), "file.bvh:19:", {"frame 0 has 8 values", "needs 9"});
  // The last line cut short (a truncated download) is reported at that line.
  expect_error(with_line(20, "9 10 11 12 13 14 15 16"), "file.bvh:20:", {"frame 1 has 8 values", "needs 9"});
}

TEST(BvhTest, FrameWithTooManyValues) {
  expect_error(with_line(20, "9 10 11 12 13 14 15 16 17 18"), "file.bvh:20:", {"frame 1 has 10 values", "needs 9"});
  // A wrapped frame that runs past its line end.
  expect_error(with_line(19, "0 1 2 3 4\n5 6 7 8 9"),
               "file.bvh:20:", {"frame 0", "starts at line 19", "has 10 values", "needs 9"});
}

TEST(BvhTest, FewerFramesThanFramesSays) {
  expect_error(with_line(17, "Frames: 5"), "file.bvh:17:", {"Frames: says 5", "ends after 2 frames"});
  expect_error(first_lines(18), "file.bvh:17:", {"Frames: says 2", "ends after 0 frames"});
}

// Whole frames past the count, one a line, are read with a note (exporters that write one
// more than they count; Blender reads them all); anything else past the count is an error.
TEST(BvhTest, MoreFramesThanFramesSays) {
  for (const char* count : {"Frames: 1", "Frames: 0"}) {
    SCOPED_TRACE(count);
    const RawClip clip = parse_bvh(with_line(17, count), "file.bvh");
    EXPECT_EQ(clip.frame_count, 2);
    ASSERT_EQ(clip.values.size(), 18u);
    EXPECT_EQ(clip.values[9], 9.0f);
    ASSERT_EQ(clip.notes.size(), 1u);
    EXPECT_NE(clip.notes[0].find(std::string(count) == "Frames: 1" ? "says 1 (line 17) but 2 whole frames" : "says 0"),
              std::string::npos)
        << clip.notes[0];
  }
  expect_error(with_line(20, "9 10 11 12 13 14 15 16 17\n1 2 3"), "file.bvh:21:", {"more frame values than Frames: 2"});
  expect_error(with_line(17, "Frames: 1") + "1 2 3 4 5 6 7 8 9 10\n",
               "file.bvh:21:", {"more frame values than Frames: 1"});
  expect_error(with_line(17, "Frames: 1") + "1 2 x 4 5 6 7 8 9\n",
               "file.bvh:21:", {"more frame values than Frames: 1"});
}

TEST(BvhTest, NonFiniteOrNonNumericValues) {
  expect_error(with_line(19, "0 1 nan 3 4 5 6 7 8"), "file.bvh:19:", {"frame 0", "value 2", "\"nan\"", "finite"});
  expect_error(with_line(20, "9 10 11 12 13 14 15 16 -inf"), "file.bvh:20:", {"frame 1", "\"-inf\"", "finite"});
  expect_error(with_line(20, "9 10 11 12 13 14 1e39 16 17"), "file.bvh:20:", {"frame 1", "\"1e39\"", "finite"});
  expect_error(with_line(19, "0 1 2 x 4 5 6 7 8"), "file.bvh:19:", {"frame 0", "expected a number", "\"x\""});
}

// --- The shared CMU corpus in BVH form.

TEST(BvhTest, ReadsSharedCorpus) {
  S2M_REQUIRE_SHARED_MOCAP();
  const std::filesystem::path dir = testing::shared_mocap() / "bvh";
  const RawClip clip = read_bvh(dir / "131_01.bvh");
  EXPECT_EQ(clip.name, "131_01");
  EXPECT_EQ(clip.frame_count, 994);
  EXPECT_NEAR(clip.fps, 120.0, 0.01);  // Frame Time: .0083333
  const RawSkeleton& sk = clip.skeleton;
  ASSERT_FALSE(sk.joints.empty());
  EXPECT_EQ(sk.joints[0].name, "Hips");
  EXPECT_EQ(sk.joints[0].channel_count, 6);
  EXPECT_GE(sk.find("LeftKnee"), 0);
  const int head_end = sk.find("Head_End");
  ASSERT_GE(head_end, 0);
  EXPECT_EQ(sk.joints[head_end].parent, sk.find("Head"));
  EXPECT_EQ(sk.joints[head_end].channel_count, 0);
  EXPECT_EQ(clip.values.size(), static_cast<size_t>(clip.frame_count) * sk.channel_count);
  EXPECT_FLOAT_EQ(clip.values[0], 5.23f);  // first value of the first frame line

  int read = 0;
  for (const char* name : {"131_01.bvh", "131_02.bvh", "131_03.bvh"}) {
    const RawClip c = read_bvh(dir / name);
    EXPECT_GT(c.frame_count, 0) << name;
    EXPECT_EQ(c.values.size(), static_cast<size_t>(c.frame_count) * c.skeleton.channel_count) << name;
    std::vector<glm::vec3> p;
    std::vector<glm::mat3> carriers;
    raw_forward_kinematics(c, c.frame_count - 1, p, carriers);
    for (const glm::vec3& v : p) EXPECT_TRUE(std::isfinite(v.x + v.y + v.z)) << name;
    ++read;
  }
  EXPECT_EQ(read, 3);
}

}  // namespace
}  // namespace s2m::indexer
