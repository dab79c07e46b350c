// Forward kinematics, conversion to the standard skeleton, resampling and the
// collection indexer, on hand-made files and on the CMU corpus.

#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <fstream>
#include <glm/gtc/quaternion.hpp>
#include <map>
#include <random>
#include <set>

#include "core/error.h"
#include "core/mapped_file.h"
#include "engine/match/pose_math.h"
#include "indexer/builder.h"
#include "indexer/collection.h"
#include "indexer/name_map.h"
#include "indexer/readers.h"
#include "indexer/resample.h"
#include "indexer/text.h"
#include "tests/test_util.h"

namespace s2m::indexer {
namespace {

namespace fs = std::filesystem;
using core::kJoints;

// Two bones: "a" along +x, turned about z; "b" after it, with its axis turned 90
// degrees about z, so its rx channel turns about the world's y axis.
constexpr char kTwoBoneAsf[] =
    ":version 1.10\n:name test\n:units\n  mass 1.0\n  length 1\n  angle deg\n"
    ":root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n"
    ":bonedata\n  begin\n    id 1\n    name a\n    direction 1 0 0\n    length 10\n    axis 0 0 0 XYZ\n"
    "    dof rz\n  end\n  begin\n    id 2\n    name b\n    direction 1 0 0\n    length 5\n    axis 0 0 90 XYZ\n"
    "    dof rx\n  end\n:hierarchy\n  begin\n    root a\n    a b\n  end\n";

TEST(ForwardKinematicsTest, AsfChainAgainstHandComputedPositions) {
  const RawSkeleton sk = parse_asf(kTwoBoneAsf, "two.asf");
  const RawClip clip =
      parse_amc(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 0 0 0\na 90\nb 90\n", "two.amc", sk, "two.asf", 120);
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  raw_forward_kinematics(clip, 0, pos, car);
  const float m = 0.0254f;  // length 1: file units are inches
  const glm::vec3 root = glm::vec3(1, 2, 3) * m;
  ASSERT_EQ(pos.size(), 3u);
  EXPECT_NEAR(glm::distance(pos[0], root), 0, 1e-6);
  // a: Rz(90) * (10, 0, 0) = (0, 10, 0).
  EXPECT_NEAR(glm::distance(pos[1], root + glm::vec3(0, 10, 0) * m), 0, 1e-5);
  // b: local C Rx(90) C^-1 with C = Rz(90) turns 90 degrees about +y: (5,0,0) -> (0,0,-5);
  // then a's Rz(90) leaves (0,0,-5) alone.
  EXPECT_NEAR(glm::distance(pos[2], root + glm::vec3(0, 10, -5) * m), 0, 1e-5);
}

TEST(ForwardKinematicsTest, BvhChainAgainstHandComputedPositions) {
  const RawClip clip = parse_bvh(
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation "
      "Xrotation\n"
      " JOINT Knee\n {\n  OFFSET 0 -10 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "  End Site\n  {\n   OFFSET 0 -5 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n"
      "1 2 3 0 90 0 0 0 90\n",
      "knee.bvh");
  EXPECT_DOUBLE_EQ(clip.fps, 2.0);
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  raw_forward_kinematics(clip, 0, pos, car);
  ASSERT_EQ(pos.size(), 3u);
  EXPECT_NEAR(glm::distance(pos[0], glm::vec3(1, 2, 3)), 0, 1e-6);
  // The knee's offset is turned by the root (Ry(90) leaves (0,-10,0) alone).
  EXPECT_NEAR(glm::distance(pos[1], glm::vec3(1, -8, 3)), 0, 1e-5);
  // The end site is turned by Ry(90) * Rx(90): Rx(90) (0,-5,0) = (0,0,-5); Ry(90) (0,0,-5) = (-5,0,0).
  EXPECT_NEAR(glm::distance(pos[2], glm::vec3(-4, -8, 3)), 0, 1e-5);
}

// ---- CMU corpus --------------------------------------------------------------

RawClip read_cmu(const std::string& subject, const std::string& trial) {
  const fs::path dir = testing::shared_mocap() / "cmu" / subject;
  const RawSkeleton sk = read_asf(dir / (subject + ".asf"));
  return read_amc(dir / (subject + "_" + trial + ".amc"), sk, (dir / (subject + ".asf")).string(), 120);
}

TEST(CmuTest, StandardSkeletonReplaysTheSourceAndKeepsBoneLengths) {
  S2M_REQUIRE_SHARED_MOCAP();
  const RawClip raw = read_cmu("07", "05");
  const StandardClip clip = build_standard_clip(raw, {});
  EXPECT_EQ(clip.map_name, "cmu-asf");
  ASSERT_EQ(clip.info.frame_count, 517);
  const ResolvedMap resolved = choose_name_map(raw.skeleton, nullptr, raw.source).resolved;
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  double worst_replay = 0, worst_length = 0;
  std::array<float, kJoints> first_length{};
  for (int f = 0; f < raw.frame_count; ++f) {
    raw_forward_kinematics(raw, f, pos, car);
    for (int j = 0; j < kJoints; ++j) {
      // The motion database's forward kinematics lands on the source joints.
      const glm::vec3 src = pos[static_cast<size_t>(resolved[j].from)];
      worst_replay = std::max<double>(worst_replay, glm::distance(src, clip.pose(f)[j]));
      const int p = core::kParent[j];
      if (p < 0) continue;
      const float len = glm::distance(src, pos[static_cast<size_t>(resolved[p].from)]);
      if (f == 0) first_length[j] = len;
      worst_length = std::max<double>(worst_length, std::abs(len - first_length[j]));
    }
  }
  EXPECT_LT(worst_replay, 1e-3) << "metres between source and standard-skeleton joints";
  EXPECT_LT(worst_length, 1e-4) << "metres of bone-length change over the clip";
  // A person about 1.7 m tall: head above the feet by 1.4 to 1.9 m in the first frame.
  const auto first = clip.pose(0);
  const float height = first[core::kHead].y - std::min(first[core::kLeftFoot].y, first[core::kRightFoot].y);
  EXPECT_GT(height, 1.4f);
  EXPECT_LT(height, 1.9f);
}

TEST(CmuTest, WalkKeepsAFootNearTheFloor) {
  S2M_REQUIRE_SHARED_MOCAP();
  const StandardClip clip = build_standard_clip(read_cmu("07", "05"), {});
  float floor = INFINITY;
  for (int f = 0; f < clip.info.frame_count; ++f)
    for (int j : {core::kLeftFoot, core::kRightFoot}) floor = std::min(floor, clip.pose(f)[j].y);
  // The ankle sits a few centimetres above the floor at y = 0.
  EXPECT_GT(floor, -0.05f);
  EXPECT_LT(floor, 0.15f);
  float worst = 0;
  for (int f = 0; f < clip.info.frame_count; ++f) {
    const auto p = clip.pose(f);
    const float low = std::min(p[core::kLeftFoot].y, p[core::kRightFoot].y);
    worst = std::max(worst, low - floor);
  }
  EXPECT_LT(worst, 0.12f) << "in some frame both feet are this far above the lowest foot position";
}

TEST(CmuTest, BvhAndAsfAmcOfTheSameTrialAgree) {
  S2M_REQUIRE_SHARED_MOCAP();
  const StandardClip amc = build_standard_clip(read_cmu("131", "01"), {});
  const StandardClip bvh = build_standard_clip(read_bvh(testing::shared_mocap() / "bvh" / "131_01.bvh"), {});
  EXPECT_EQ(bvh.map_name, "cmu-bvh-3dsmax");
  ASSERT_EQ(amc.info.frame_count, bvh.info.frame_count);
  std::array<double, engine::kBones> worst{};
  for (int f = 0; f < amc.info.frame_count; ++f) {
    for (int b = 0; b < engine::kBones; ++b) {
      const int j = engine::kBoneJoint[b], p = engine::kBoneParent[b];
      const glm::vec3 u = glm::normalize(amc.pose(f)[j] - amc.pose(f)[p]);
      const glm::vec3 v = glm::normalize(bvh.pose(f)[j] - bvh.pose(f)[p]);
      worst[b] = std::max(worst[b], std::acos(std::clamp<double>(glm::dot(u, v), -1, 1)) * 180 / M_PI);
    }
  }
  // The 3dsMax BVH folds the ASF's thorax into Chest2 (a zero offset to lowerneck), so
  // its collar bone is the top half of the upper back rather than the thorax: that one
  // bone is allowed the thorax's own turn, about 11 degrees at worst in this trial.
  for (int b = 0; b < engine::kBones; ++b) {
    const int j = engine::kBoneJoint[b];
    EXPECT_LT(worst[b], j == core::kCollar ? 12.0 : 3.0)
        << "bone " << core::kJointName[j] << ": degrees apart at worst";
  }
  // Both land at the same place in metres: the BVH's unit is recognised as CMU's.
  EXPECT_LT(glm::distance(amc.root_positions[500], bvh.root_positions[500]), 0.01f);
}

// Frames of the local extremes of the distance between the ankles: contact (widest)
// and passing (narrowest) poses of a walk.
std::vector<int> walk_extremes(const StandardClip& c) {
  std::vector<float> d(static_cast<size_t>(c.info.frame_count));
  for (int f = 0; f < c.info.frame_count; ++f) {
    const auto p = c.pose(f);
    const glm::vec3 v = p[core::kLeftFoot] - p[core::kRightFoot];
    d[static_cast<size_t>(f)] = std::hypot(v.x, v.z);
  }
  std::vector<int> out;
  const int w = 12;  // 0.1 s at 120 fps
  for (int f = w; f + w < c.info.frame_count; ++f) {
    bool max = true, min = true;
    for (int g = f - w; g <= f + w; ++g) {
      if (d[static_cast<size_t>(g)] > d[static_cast<size_t>(f)]) max = false;
      if (d[static_cast<size_t>(g)] < d[static_cast<size_t>(f)]) min = false;
    }
    if (max || min) out.push_back(f);
  }
  return out;
}

TEST(ResampleTest, AngleKeepsFewerPosesButTheWalksExtremes) {
  S2M_REQUIRE_SHARED_MOCAP();
  for (const auto& [subject, trial] : {std::pair{"07", "05"}, std::pair{"07", "03"}, std::pair{"05", "01"}}) {
    const StandardClip clip = build_standard_clip(read_cmu(subject, trial), {});
    core::ResampleParams time;
    time.method = core::ResampleMethod::kTime;
    const std::vector<int> t = resample(clip, time);
    const std::vector<int> a = resample(clip, core::ResampleParams{});
    SCOPED_TRACE(clip.info.name);
    EXPECT_NEAR(static_cast<double>(t.size()), clip.info.frame_count / 4.0, 2.0);  // 30 of 120 fps
    EXPECT_LT(a.size() * 2, t.size()) << a.size() << " angle snapshots vs " << t.size() << " at 30/s";
    const std::vector<int> extremes = walk_extremes(clip);
    EXPECT_GE(extremes.size(), 4u);
    for (int e : extremes) {
      int nearest = 1 << 30;
      for (int f : a) nearest = std::min(nearest, std::abs(f - e));
      EXPECT_LE(nearest, 12) << "no snapshot within 0.1 s of the extreme pose at frame " << e;
    }
  }
}

TEST(ResampleTest, TimeResamplingHonoursTheRate) {
  StandardClip clip;
  clip.info.fps = 120;
  clip.info.frame_count = 241;
  clip.rotations.assign(241 * kJoints, glm::quat(1, 0, 0, 0));
  clip.root_positions.assign(241, glm::vec3(0.0f));
  core::ResampleParams p;
  p.method = core::ResampleMethod::kTime;
  p.snapshot_rate = 10;
  const std::vector<int> t = resample(clip, p);
  ASSERT_EQ(t.size(), 21u);
  for (size_t i = 0; i < t.size(); ++i) EXPECT_EQ(t[i], static_cast<int>(i) * 12);
}

TEST(CollectionTest, IndexesAllOfTheSharedCorpus) {
  S2M_REQUIRE_SHARED_MOCAP();
  IndexOptions opt;
  std::vector<Rejected> rejected;
  const auto files = find_motion_files({testing::shared_mocap()}, opt, rejected);
  EXPECT_TRUE(rejected.empty());
  // What the corpus holds, counted here without the readers: every AMC (a frame is a line
  // holding one whole number) and every BVH (its Frames: line) is a clip.
  size_t amc = 0, bvh = 0;
  int64_t frames = 0;
  for (const auto& e : fs::recursive_directory_iterator(testing::shared_mocap())) {
    const std::string ext = e.path().extension().string();
    if (ext != ".amc" && ext != ".bvh") continue;
    std::ifstream in(e.path());
    std::string line;
    if (ext == ".amc") {
      ++amc;
      while (std::getline(in, line))
        if (!line.empty() && line.find_first_not_of("0123456789\r") == std::string::npos) ++frames;
    } else {
      ++bvh;
      while (std::getline(in, line))
        if (line.rfind("Frames:", 0) == 0) {
          frames += std::stoll(line.substr(7));
          break;
        }
    }
  }
  EXPECT_GE(amc, 111u);  // the first release's 111; 152 with SOURCES-2.md's subjects
  EXPECT_GE(bvh, 3u);
  EXPECT_EQ(files.size(), amc + bvh);
  const IndexResult r = index_files(files, opt, {});
  for (const Rejected& x : r.rejected) ADD_FAILURE() << x.reason;
  EXPECT_EQ(r.database.motion.clips.size(), amc + bvh);
  EXPECT_EQ(r.frames_read, frames);
  // Names stay unique: the BVH copies of 131_01..03 are told apart by their extension.
  std::set<std::string> names;
  for (const auto& c : r.database.motion.clips) EXPECT_TRUE(names.insert(c.name).second) << c.name;
  core::validate(r.database, "memory");
}

// Every motion file under `dir` indexed with the default options; `files` of them expected.
IndexResult index_folder(const fs::path& dir, size_t files) {
  IndexOptions opt;
  std::vector<Rejected> rejected;
  const auto found = find_motion_files({dir}, opt, rejected);
  EXPECT_EQ(found.size(), files);
  return index_files(found, opt, {});
}

TEST(CollectionTest, RejectsBadFilesAndIndexesTheRest) {
  testing::TempDir dir;
  fs::create_directories(dir.path() / "s");
  testing::write_text(dir.path() / "s" / "two.asf", kTwoBoneAsf);
  testing::write_text(dir.path() / "s" / "two_01.amc", ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\na 10\nb 5\n");
  testing::write_text(dir.path() / "s" / "two_02.amc", ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\na x\nb 5\n");
  const IndexResult r = index_folder(dir.path(), 2);
  // The two-bone skeleton has no name map, so both are rejected, each with its reason.
  ASSERT_EQ(r.rejected.size(), 2u);
  EXPECT_NE(r.rejected[0].reason.find("no name map fits"), std::string::npos) << r.rejected[0].reason;
  EXPECT_NE(r.rejected[1].reason.find("two_02.amc:5:"), std::string::npos) << r.rejected[1].reason;
}

// The fast path of parse_number gives the float std::from_chars gives, bit for bit, on
// every decimal it takes, and leaves the rest to from_chars.
TEST(ParseNumberTest, TheShortDecimalPathAgreesWithFromCharsBitForBit) {
  std::mt19937 rng(5);
  int wrong = 0;
  std::string first_wrong;
  auto check = [&](const std::string& tok) {
    float fast = 0, lib = 0, via = 0;
    const bool took = parse_short_decimal(tok, fast);
    const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), lib);
    const bool lib_ok = ec == std::errc() && ptr == tok.data() + tok.size() && !tok.empty();
    const bool parsed = parse_number(tok, via);
    const bool bad = (took && (!lib_ok || std::bit_cast<uint32_t>(fast) != std::bit_cast<uint32_t>(lib))) ||
                     parsed != lib_ok || (lib_ok && std::bit_cast<uint32_t>(via) != std::bit_cast<uint32_t>(lib));
    if (bad && wrong++ == 0) first_wrong = tok;
    return took;
  };
  int taken = 0;
  const int n = 1000000;
  for (int i = 0; i < n; ++i) {
    std::string tok = rng() % 2 ? "-" : "";
    const int whole = static_cast<int>(rng() % 8), frac = static_cast<int>(rng() % 12);
    for (int d = 0; d < std::max(1, whole); ++d) tok += static_cast<char>('0' + rng() % 10);
    if (frac > 0) tok += '.';
    for (int d = 0; d < frac; ++d) tok += static_cast<char>('0' + rng() % 10);
    taken += check(tok);
  }
  EXPECT_EQ(wrong, 0) << "first: " << first_wrong;
  EXPECT_GT(taken, n / 3);  // most of them: the path is used
  // The largest mantissa taken, one past it, and forms it must leave to from_chars.
  EXPECT_TRUE(check("16777216"));
  EXPECT_TRUE(check("-1.6777216"));
  EXPECT_TRUE(check("-0"));
  EXPECT_TRUE(check("0.0000000001"));
  for (const char* tok :
       {"16777217", "0.00000000001", "1e5", "1.", ".5", "-", "", "1.2.3", "1-2", "0x10", "inf", "12345678901234567890"})
    EXPECT_FALSE(check(tok)) << tok;
  EXPECT_EQ(wrong, 0) << "first: " << first_wrong;
}

// Motion files are parsed from a mapping of the file (indexer/text.h): the parser sees
// the bytes, an empty file parses as "", a folder is refused by name, and a file cut
// short while it is parsed is an error that says so (the bytes past its new end read as
// zeros instead of killing the indexer with SIGBUS).
TEST(CollectionTest, MotionFilesAreParsedInPlaceAndAFileCutShortMeanwhileIsAnError) {
  testing::TempDir dir;
  const fs::path file = dir.path() / "f.amc";
  const std::string text(3 * 4096 + 17, 'x');
  testing::write_text(file, text);
  EXPECT_EQ(parse_file(file, [](std::string_view t) { return std::string(t); }), text);

  // Every mapping slot taken (core/mapped_file.h): the file is read instead.
  {
    std::vector<std::shared_ptr<const core::MappedFile>> held;
    try {
      for (int i = 0; i < 1000; ++i) held.push_back(core::MappedFile::open(file));
    } catch (const core::InputError&) {
    }
    ASSERT_LT(held.size(), 1000u);
    EXPECT_EQ(parse_file(file, [](std::string_view t) { return std::string(t); }), text);
  }

  testing::write_text(dir.path() / "empty.amc", "");
  EXPECT_EQ(parse_file(dir.path() / "empty.amc", [](std::string_view t) { return t.size(); }), 0u);

  try {
    parse_file(dir.path(), [](std::string_view t) { return t.size(); });
    ADD_FAILURE() << "a folder was parsed";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
  }

  // The parser truncates the file, then reads on: it sees zeros, and whatever it returns
  // or throws, parse_file reports the change, naming the file.
  for (bool parser_throws : {false, true}) {
    testing::write_text(file, text);
    try {
      parse_file(file, [&](std::string_view t) {
        fs::resize_file(file, 100);
        const volatile char last = t.back();  // a page past the new end (volatile: read even when unused)
        if (parser_throws) throw core::InputError(file.string(), "unexpected byte");
        return last;
      });
      ADD_FAILURE() << "a file truncated while it was parsed was taken as read";
    } catch (const core::InputError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("changed"), std::string::npos) << m;
      EXPECT_NE(m.find("f.amc"), std::string::npos) << m;
    }
  }
}

// A rig in the wrong unit (the sample's ASF saying a unit is 0.01 of an inch's 1/0.45,
// not 1: a figure 80 m tall) is rescaled to the unit that makes a person, with a note, and
// the other clip is indexed beside it; forced to a unit that makes it too large (--units
// m: 17 m), it is refused with the joint, the frame and the reason, not stored wrapped
// around the 16-bit positions of the snapshot database.
TEST(CollectionTest, AFigureTooLargeForTheSnapshotPositionsIsRejectedNamingTheJoint) {
  testing::TempDir dir;
  const fs::path sample = testing::source_dir() / "data" / "sample";
  std::string asf = read_file(sample / "sample.asf");
  const size_t at = asf.find("length 0.45");
  ASSERT_NE(at, std::string::npos);
  fs::create_directories(dir.path() / "big");
  testing::write_text(dir.path() / "big" / "big.asf", asf.replace(at, 11, "length 0.01"));
  testing::write_text(dir.path() / "big" / "walk.amc", read_file(sample / "walk.amc"));
  fs::copy(sample / "sample.asf", dir.path() / "sample.asf");
  fs::copy(sample / "run.amc", dir.path() / "run.amc");
  const IndexResult rescaled = index_folder(dir.path(), 2);
  EXPECT_TRUE(rescaled.rejected.empty());
  ASSERT_EQ(rescaled.notes.size(), 1u);
  EXPECT_NE(rescaled.notes[0].file.find("walk.amc"), std::string::npos);
  EXPECT_NE(rescaled.notes[0].text.find("taken as"), std::string::npos) << rescaled.notes[0].text;
  IndexOptions metres;
  metres.build.bvh_units = BvhUnits::kMetres;
  std::vector<Rejected> unpaired;
  // --units m applies to both files (their numbers are the same; only big.asf's stated unit differs).
  const IndexResult r = index_files(find_motion_files({dir.path()}, metres, unpaired), metres, {});
  ASSERT_EQ(r.rejected.size(), 2u);
  for (const Rejected& x : r.rejected) {
    const std::string& why = x.reason;
    EXPECT_NE(why.find(".amc"), std::string::npos) << why;
    EXPECT_NE(why.find("frame 1: joint "), std::string::npos) << why;
    EXPECT_NE(why.find("farther than the 4.0 m a snapshot can hold"), std::string::npos) << why;
  }
  EXPECT_TRUE(r.database.motion.clips.empty());
  ASSERT_EQ(rescaled.database.motion.clips.size(), 2u);
}

TEST(CollectionTest, DescriptionsComeFromTheFolderOrAnyAbove) {
  // cmu-mocap-index.txt two folders above the motion files, as in ../shared/mocap; a
  // nearer descriptions.txt wins for the clips it names; --descriptions wins over both.
  testing::TempDir dir;
  fs::create_directories(dir.path() / "mocap" / "cmu");
  fs::copy(testing::source_dir() / "data" / "sample", dir.path() / "mocap" / "cmu" / "s");
  fs::remove(dir.path() / "mocap" / "cmu" / "s" / "descriptions.txt");
  testing::write_text(dir.path() / "mocap" / "cmu-mocap-index.txt",
                      "Title line\n\nwalk\tfar walk\nrun\tfar run\njump\tfar jump\n");
  testing::write_text(dir.path() / "mocap" / "cmu" / "descriptions.txt", "run\tnear run\n");
  IndexOptions opt;
  opt.descriptions = {{"jump", "given jump"}};
  std::vector<Rejected> rejected;
  const auto files = find_motion_files({dir.path() / "mocap" / "cmu"}, opt, rejected);
  const IndexResult r = index_files(files, opt, {});
  std::map<std::string, std::string> got;
  for (const auto& c : r.database.motion.clips) got[c.name] = c.description;
  EXPECT_EQ(got["walk"], "far walk");
  EXPECT_EQ(got["run"], "near run");
  EXPECT_EQ(got["jump"], "given jump");
  EXPECT_EQ(got["kick"], "");
  opt.find_descriptions = false;
  opt.descriptions.clear();
  for (const auto& c : index_files(files, opt, {}).database.motion.clips) EXPECT_EQ(c.description, "") << c.name;
}

TEST(CollectionTest, EveryCmuClipIsDescribed) {
  S2M_REQUIRE_SHARED_MOCAP();
  IndexOptions opt;
  std::vector<Rejected> rejected;
  // One subject's folder: the index file is in the folder above cmu/.
  const auto files = find_motion_files({testing::shared_mocap() / "cmu" / "16"}, opt, rejected);
  const IndexResult r = index_files(files, opt, {});
  ASSERT_EQ(r.database.motion.clips.size(), 11u);
  for (const auto& c : r.database.motion.clips) EXPECT_FALSE(c.description.empty()) << c.name;
  EXPECT_EQ(r.database.motion.clips[0].description, "jump");  // 16_01
}

TEST(NameMapTest, UserMapFileIsReadAndChecked) {
  testing::TempDir dir;
  testing::write_text(dir / "bad.json", "{\"joints\": {\"pelvis\": \"root\", \"tail\": \"x\"}}");
  try {
    read_name_map(dir / "bad.json");
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("\"tail\" is not a standard joint"), std::string::npos) << e.what();
  }
  testing::write_text(dir / "short.json", "{\"joints\": {\"pelvis\": \"root\"}}");
  EXPECT_THROW(read_name_map(dir / "short.json"), core::InputError);
  // The builtin CMU map written out as a user file, with one joint between two points.
  std::string text = "{\"name\": \"mine\", \"joints\": {";
  const NameMap& cmu = builtin_name_maps()[0];
  for (int j = 0; j < kJoints; ++j) {
    if (j) text += ", ";
    text += "\"" + std::string(core::kJointName[j]) + "\": ";
    text += j == core::kUpperSpine ? "{\"between\": [\"lowerback\", \"thorax\"], \"at\": 0.5}"
                                   : "\"" + cmu.joints[j].from + "\"";
  }
  text += "}}";
  testing::write_text(dir / "mine.json", text);
  const NameMap m = read_name_map(dir / "mine.json");
  EXPECT_EQ(m.name, "mine");
  EXPECT_EQ(m.joints[core::kUpperSpine].toward, "thorax");
  EXPECT_FLOAT_EQ(m.joints[core::kUpperSpine].at, 0.5f);
}

}  // namespace
}  // namespace s2m::indexer
