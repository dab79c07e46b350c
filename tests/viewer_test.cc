// The viewer (issue 5): timelines, blending (Yoo 2012, section 3.5), BVH export and
// previews. Blends are checked on synthetic clips built here (exact answers) and on the
// sample collection (real-looking motion).

#include <gif_lib.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <sstream>

#include "core/error.h"
#include "core/pose.h"
#include "indexer/builder.h"
#include "indexer/collection.h"
#include "indexer/readers.h"
#include "tests/synthetic.h"
#include "tests/test_util.h"
#include "viewer/blend.h"
#include "viewer/bvh_export.h"
#include "viewer/render.h"
#include "app/timeline_io.h"
#include "viewer/timeline.h"

namespace s2m::testing {
namespace {

using core::kJoints;
using viewer::Animation;
using viewer::ResolvedRange;

constexpr double kDeg = 180.0 / M_PI;

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// The sample collection indexed in-process, once.
const core::Database& sample_db() {
  static const core::Database db = [] {
    indexer::IndexOptions opt;
    opt.jobs = 2;
    std::vector<indexer::Rejected> rejected;
    const auto files = indexer::find_motion_files({source_dir() / "data" / "sample"}, opt, rejected);
    indexer::IndexResult r = indexer::index_files(files, opt, {});
    EXPECT_TRUE(r.rejected.empty());
    return std::move(r.database);
  }();
  return db;
}

// The same written to a file, for the command-line tests.
const std::filesystem::path& sample_db_file() {
  static TempDir dir;
  static const std::filesystem::path p = [] {
    const std::filesystem::path f = dir / "sample.s2m";
    core::write_database(sample_db(), f);
    return f;
  }();
  return p;
}

std::vector<ResolvedRange> resolve(const core::MotionDb& db, const std::vector<std::string>& specs, double fps = 30,
                                   double transition = 0.4) {
  viewer::Timeline t;
  for (const std::string& s : specs) t.ranges.push_back(app::parse_clip_range(s));
  return viewer::resolve_timeline(t, db, fps, transition);
}

Animation blend(const core::MotionDb& db, const std::vector<std::string>& specs, double fps = 30,
                double transition = 0.4) {
  viewer::BlendOptions opt;
  opt.fps = fps;
  return viewer::blend(db, resolve(db, specs, fps, transition), opt);
}

// Largest turn of one joint between output frames k and k + 1, degrees.
double turn_deg(const Animation& a, int k, int j) {
  return viewer::rotation_angle(a.pose(k)[j], a.pose(k + 1)[j]) * kDeg;
}

// A motion database of clips that each hold one pose for `frames` frames at 30 fps,
// the root walking along +x at 1 m/s.
core::MotionDb constant_pose_db(const std::vector<std::array<glm::quat, kJoints>>& poses, int frames) {
  const core::Database synthetic = make_synthetic_database(1, 1, 2);
  core::MotionDb db;
  for (size_t c = 0; c < poses.size(); ++c) {
    core::ClipInfo info;
    info.name = "pose_" + std::to_string(c);
    info.fps = 30;
    info.frame_count = frames;
    info.first_frame = db.total_frames();
    db.clips.push_back(info);
    db.rest_offsets.insert(db.rest_offsets.end(), synthetic.motion.rest_offsets.begin(),
                           synthetic.motion.rest_offsets.begin() + kJoints);
    for (int f = 0; f < frames; ++f) {
      db.rotations.insert(db.rotations.end(), poses[c].begin(), poses[c].end());
      db.root_positions.push_back(glm::vec3(f / 30.0f, 0.95f, 0.0f));
    }
    db.mean_pose.insert(db.mean_pose.end(), poses[c].begin(), poses[c].end());
  }
  return db;
}

std::array<glm::quat, kJoints> random_pose(uint32_t seed, float max_angle) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  std::array<glm::quat, kJoints> p;
  for (int j = 0; j < kJoints; ++j) {
    const glm::vec3 axis = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(0, 0, 1e-3f));
    p[j] = glm::angleAxis(max_angle * std::abs(u(rng)), axis);
  }
  p[core::kPelvis] = glm::angleAxis(0.3f * u(rng), glm::vec3(1, 0, 0));  // upright-ish, heading 0
  return p;
}

// ---- timelines -------------------------------------------------------------------

TEST(ViewerTimeline, ParsesClipRangesInSecondsAndFrames) {
  const viewer::ClipRange a = app::parse_clip_range("walk:0.5-2");
  EXPECT_EQ(a.clip, "walk");
  ASSERT_TRUE(a.start && a.end);
  EXPECT_DOUBLE_EQ(a.start->value, 0.5);
  EXPECT_FALSE(a.start->frames);
  EXPECT_DOUBLE_EQ(a.end->value, 2.0);
  EXPECT_FALSE(a.at);
  const viewer::ClipRange b = app::parse_clip_range("131_01:60f-240f@1.5");
  EXPECT_EQ(b.clip, "131_01");
  EXPECT_TRUE(b.start->frames);
  EXPECT_DOUBLE_EQ(b.end->value, 240);
  ASSERT_TRUE(b.at);
  EXPECT_DOUBLE_EQ(b.at->value, 1.5);
  const viewer::ClipRange whole = app::parse_clip_range("jump");
  EXPECT_EQ(whole.clip, "jump");
  EXPECT_FALSE(whole.start);

  // Frames are converted with the clip's own rate (the sample is at 120 fps).
  const auto r = resolve(sample_db().motion, {"walk:60f-240f", "run:0.5-1.5@2"});
  ASSERT_EQ(r.size(), 2u);
  EXPECT_DOUBLE_EQ(r[0].start, 0.5);
  EXPECT_DOUBLE_EQ(r[0].end, 2.0);
  EXPECT_DOUBLE_EQ(r[1].at, 2.0);
  // Without @AT a range starts --transition seconds before the previous one ends.
  const auto f = resolve(sample_db().motion, {"walk:0-1", "run:0-1"}, 30, 0.25);
  EXPECT_DOUBLE_EQ(f[1].at, 0.75);
}

TEST(ViewerTimeline, ReadsTimelineJsonAndQueryOutput) {
  const viewer::Timeline t = app::parse_timeline_json(
      R"({"fps": 24, "transition": 0.3, "bind_pose": "mean", "camera": {"yaw": 40, "pitch": 12},
          "ranges": [{"clip": "walk", "start": 0.5, "end": "180f"}, {"clip": "run", "at": "36f"}]})",
      "t.json");
  EXPECT_EQ(*t.fps, 24);
  EXPECT_EQ(*t.bind_pose, "mean");
  EXPECT_NEAR(t.camera->yaw, 40 * M_PI / 180, 1e-12);  // radians inside
  ASSERT_EQ(t.ranges.size(), 2u);
  EXPECT_TRUE(t.ranges[0].end->frames);
  const auto r = viewer::resolve_timeline(t, sample_db().motion, 24, 0.3);
  EXPECT_DOUBLE_EQ(r[0].end, 1.5);
  EXPECT_DOUBLE_EQ(r[1].at, 1.5);  // 36 output frames at 24 fps
  // Written and read back, the same timeline.
  const viewer::Timeline back = app::parse_timeline_json(app::timeline_to_json(t), "back.json");
  EXPECT_EQ(back.ranges.size(), 2u);
  EXPECT_EQ(back.ranges[1].at->value, 36);
  EXPECT_TRUE(back.ranges[1].at->frames);

  const std::string query = R"({"poses": [{"pose": 0, "results": [
      {"rank": 1, "clip": "walk", "time": 0.2, "yaw": 31.5, "pitch": 8.0},
      {"rank": 2, "clip": "run", "time": 1.0, "yaw": 10, "pitch": 0},
      {"rank": 3, "clip": "jump", "time": 1.0, "yaw": 0, "pitch": 0}]}]})";
  const viewer::Timeline qt = app::timeline_from_query(nlohmann::json::parse(query), "q.json", 2, 1.0);
  ASSERT_EQ(qt.ranges.size(), 2u);
  EXPECT_EQ(qt.ranges[1].clip, "run");
  EXPECT_NEAR(qt.camera->yaw, 31.5 * M_PI / 180, 1e-12);
  const auto qr = viewer::resolve_timeline(qt, sample_db().motion, 30, 0.4);
  EXPECT_DOUBLE_EQ(qr[0].start, 0.0);  // 0.2 - 1.0, cut to the clip
  EXPECT_DOUBLE_EQ(qr[0].end, 1.2);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ViewerTimeline, BadTimelinesGetClearErrors) {
  const core::MotionDb& db = sample_db().motion;
  const std::string unknown = error_of([&] { resolve(db, {"walk_9:0-1"}); });
  EXPECT_NE(unknown.find("--clip walk_9:0-1: unknown clip \"walk_9\" (the database has 8 clips: "), std::string::npos)
      << unknown;
  EXPECT_NE(unknown.find("walk"), std::string::npos);
  const std::string outside = error_of([&] { resolve(db, {"walk:1.0-9.0"}); });
  EXPECT_NE(outside.find("range 1-9 (1-9 s) is outside clip walk (0-"), std::string::npos) << outside;
  const std::string backwards = error_of([&] { resolve(db, {"walk:2-1"}); });
  EXPECT_NE(backwards.find("end 1 s is before start 2 s"), std::string::npos) << backwards;
  const std::string empty = error_of([&] { viewer::resolve_timeline({}, db, 30, 0.4); });
  EXPECT_NE(empty.find("empty timeline"), std::string::npos) << empty;
  const std::string inside = error_of([&] { resolve(db, {"walk:0-2@0", "run:0-0.5@0.5"}); });
  EXPECT_NE(inside.find("lies inside range walk 0-2 s"), std::string::npos) << inside;
  const std::string three = error_of([&] { resolve(db, {"walk:0-2@0", "run:0-1@1.5", "jump:0-1@1.8"}); });
  EXPECT_NE(three.find("overlap at once"), std::string::npos) << three;
  EXPECT_NE(error_of([] { app::parse_clip_range("walk:1.5"); }).find("expected NAME:START-END"), std::string::npos);
  EXPECT_NE(error_of([] { app::parse_clip_range("walk:a-2"); }).find("\"a\" is not a time"), std::string::npos);
  EXPECT_NE(error_of([] {
              app::parse_timeline_json("{\"ranges\": [{\"start\": 1}]}", "t.json");
            }).find("t.json: ranges[0]: each range needs \"clip\""),
            std::string::npos);
  EXPECT_NE(error_of([] { app::timeline_from_query(nlohmann::json::parse("{\"poses\": []}"), "q.json", 3, 1); }).find("no results"),
            std::string::npos);
}

// ---- blending --------------------------------------------------------------------

TEST(BlendTest, SingleUnblendedRangeReproducesTheSourceClipExactly) {
  const core::Database syn = make_synthetic_database(7, 2, 40);
  const Animation a = blend(syn.motion, {"synthetic_1"}, 30);
  const core::ClipInfo& c = syn.motion.clips[1];
  ASSERT_EQ(a.frame_count(), c.frame_count);
  for (int f = 0; f < c.frame_count; ++f) {
    const size_t src = static_cast<size_t>(c.first_frame + f);
    EXPECT_EQ(a.root_positions[static_cast<size_t>(f)], syn.motion.root_positions[src]) << "frame " << f;
    for (int j = 0; j < kJoints; ++j) EXPECT_EQ(a.pose(f)[j], syn.motion.rotations[src * kJoints + j]);
  }
  // A real clip at its own 120 fps, and a part of it given in frames.
  const core::MotionDb& db = sample_db().motion;
  const int walk = core::find_clip(db, "walk", "test");
  const core::ClipInfo& w = db.clips[static_cast<size_t>(walk)];
  const Animation b = blend(db, {"walk:100f-300f"}, w.fps);
  ASSERT_EQ(b.frame_count(), 201);
  for (int f = 0; f < b.frame_count(); ++f) {
    const size_t src = static_cast<size_t>(w.first_frame + 100 + f);
    ASSERT_EQ(b.root_positions[static_cast<size_t>(f)], db.root_positions[src]) << "frame " << f;
    for (int j = 0; j < kJoints; ++j) ASSERT_EQ(b.pose(f)[j], db.rotations[src * kJoints + j]);
  }
}

// The transition's own contribution: with both clips holding one pose, smoothstep over
// D seconds at F fps turns joint j by at most 1.5 / (D F) of the angle between the two
// poses per frame, and reaches that rate in the middle.
TEST(BlendTest, TransitionTurnsNoJointFasterThanTheSmoothstepBound) {
  const auto pa = random_pose(3, 2.0f), pb = random_pose(4, 2.0f);
  const core::MotionDb db = constant_pose_db({pa, pb}, 60);
  const double d = 0.5, fps = 30;
  const Animation a = blend(db, {"pose_0:0-1.5", "pose_1:0-1.5"}, fps, d);
  ASSERT_EQ(a.seams.size(), 1u);
  EXPECT_EQ(a.seams[0].kind, viewer::SeamKind::kTransition);
  EXPECT_DOUBLE_EQ(a.seams[0].start, 1.0);
  EXPECT_DOUBLE_EQ(a.seams[0].end, 1.5);
  for (int j = 1; j < kJoints; ++j) {
    const double delta = viewer::rotation_angle(pa[j], pb[j]) * kDeg;
    const double bound = 1.5 * delta / (d * fps);
    double fastest = 0;
    for (int k = 0; k + 1 < a.frame_count(); ++k) fastest = std::max(fastest, turn_deg(a, k, j));
    EXPECT_LE(fastest, bound * 1.001 + 1e-3) << core::kJointName[j] << ": poses " << delta << " degrees apart";
    EXPECT_GE(fastest, bound * 0.95) << core::kJointName[j];  // the blend really happens at the seam
  }
  EXPECT_LT(viewer::rotation_angle(a.pose(30)[5], pa[5]), 1e-6);  // before the overlap: A
  EXPECT_LT(viewer::rotation_angle(a.pose(45)[5], pb[5]), 1e-6);  // after it: B
}

// The stated bound on real motion. At a seam between ranges A and B, blended over D
// seconds (the overlap, or the gap) at F frames per second, no joint j other than the
// root turns between two output frames by more than
//     1.1 max(vA_j, vB_j) + 1.5 delta_j / (D F) + 0.5 degrees,
// where vX_j is the fastest turn of joint j in range X alone at the output rate and
// delta_j the largest angle between A's and B's rotation of j over the seam (for a gap,
// between A's last and B's first pose): the sources' own motion plus smoothstep's
// steepest slope, with 10% for the curvature of slerp. (The root's rotation is checked
// with its heading in RootIsConnectedAcrossSeams.) On the sample's walk, run and jump at
// 30 fps with 0.4 s transitions and a 0.4 s gap the seams peak at 15, 20 and 12 degrees
// per frame, next to run and jump strides of 20 and 39; cut end to end they jump 63-86.
struct SeamCheck {
  double worst_margin_deg = 1e9;  // smallest (bound - turn) over the seam frames
  double fastest_deg = 0;         // fastest turn over the seam frames
};

std::vector<SeamCheck> check_seams(const core::MotionDb& db, const std::vector<std::string>& specs, double transition,
                                   const std::vector<std::string>& solo_specs) {
  const double fps = 30;
  const Animation a = blend(db, specs, fps, transition);
  const auto ranges = resolve(db, specs, fps, transition);
  // Each range alone, placed where it plays in the blend (holding its first pose before).
  std::vector<Animation> solo;
  std::vector<std::array<double, kJoints>> speed;
  for (size_t i = 0; i < ranges.size(); ++i) {
    char at[32];
    std::snprintf(at, sizeof at, "@%.6f", ranges[i].at);
    solo.push_back(blend(db, {solo_specs[i] + at}, fps));
    std::array<double, kJoints> v{};
    for (int k = static_cast<int>(std::ceil(ranges[i].at * fps)); k + 1 < solo.back().frame_count(); ++k)
      for (int j = 0; j < kJoints; ++j) v[j] = std::max(v[j], turn_deg(solo.back(), k, j));
    speed.push_back(v);
  }
  std::vector<SeamCheck> out;
  for (const viewer::Seam& s : a.seams) {
    SeamCheck c;
    const Animation &sa = solo[static_cast<size_t>(s.from)], &sb = solo[static_cast<size_t>(s.to)];
    const double d = s.end - s.start;
    const int k0 = static_cast<int>(std::floor(s.start * fps + 1e-6)),
              k1 = static_cast<int>(std::ceil(s.end * fps - 1e-6));
    for (int j = 1; j < kJoints; ++j) {
      double delta = 0;
      if (s.kind == viewer::SeamKind::kTransition) {
        for (int k = k0; k <= std::min(k1, sa.frame_count() - 1); ++k)
          delta = std::max<double>(delta, viewer::rotation_angle(sa.pose(k)[j], sb.pose(k)[j]) * kDeg);
      } else {
        delta = viewer::rotation_angle(sa.pose(sa.frame_count() - 1)[j], sb.pose(k1)[j]) * kDeg;
      }
      const double bound = 1.1 * std::max(speed[static_cast<size_t>(s.from)][j], speed[static_cast<size_t>(s.to)][j]) +
                           (d > 0 ? 1.5 * delta / (d * fps) : 1e9) + 0.5;
      for (int k = std::max(0, k0 - 1); k <= k1 && k + 1 < a.frame_count(); ++k) {
        const double turn = turn_deg(a, k, j);
        c.fastest_deg = std::max(c.fastest_deg, turn);
        c.worst_margin_deg = std::min(c.worst_margin_deg, bound - turn);
        EXPECT_LE(turn, bound) << core::kJointName[j] << " between frames " << k << " and " << k + 1 << " (seam "
                               << s.start << "-" << s.end << " s)";
      }
    }
    out.push_back(c);
  }
  return out;
}

TEST(BlendTest, SeamsTurnNoJointFasterThanTheSourcesPlusTheTransition) {
  const core::MotionDb& db = sample_db().motion;
  const std::vector<std::string> specs = {"walk:0.5-2.5", "run:0.2-1.6", "jump:0.3-2.0@3.4", "walk:1-2.5"};
  const std::vector<std::string> solo = {"walk:0.5-2.5", "run:0.2-1.6", "jump:0.3-2.0", "walk:1-2.5"};
  const Animation a = blend(db, specs, 30, 0.4);
  ASSERT_EQ(a.seams.size(), 3u);
  EXPECT_EQ(a.seams[0].kind, viewer::SeamKind::kTransition);
  EXPECT_EQ(a.seams[1].kind, viewer::SeamKind::kInterpolation);
  EXPECT_EQ(a.seams[2].kind, viewer::SeamKind::kTransition);
  const std::vector<SeamCheck> seams = check_seams(db, specs, 0.4, solo);
  for (size_t i = 0; i < seams.size(); ++i)
    RecordProperty("seam_" + std::to_string(i) + "_deg_per_frame", std::to_string(seams[i].fastest_deg));
  // Cut end to end instead, the seams turn joints far faster than either source.
  const Animation cut = blend(db, solo, 30, 0.0);
  ASSERT_EQ(cut.seams.size(), 3u);
  for (const viewer::Seam& s : cut.seams) {
    EXPECT_EQ(s.kind, viewer::SeamKind::kCut);
    const int k = static_cast<int>(std::lround(s.start * 30)) - 1;
    double jump = 0;
    for (int j = 1; j < kJoints; ++j) jump = std::max(jump, turn_deg(cut, k, j));
    EXPECT_GT(jump, 45.0) << "the cut at " << s.start << " s";
  }
}

// Root: continuous in position and heading across every seam, never back to the origin,
// height as captured.
TEST(BlendTest, RootIsConnectedAcrossSeams) {
  const core::MotionDb& db = sample_db().motion;
  // Each range starts where its clip starts, at the origin facing +z: unaligned they
  // would jump back there.
  const Animation a = blend(db, {"walk:0-2", "walk:0-2", "run:0-1.5@3.8", "walk:0-2"}, 30, 0.5);
  // The sources' own fastest root motion per output frame.
  double src_step = 0, src_turn = 0;
  for (const char* name : {"walk", "run"}) {
    const Animation s = blend(db, {name}, 30);
    for (int k = 0; k + 1 < s.frame_count(); ++k) {
      glm::vec3 d = s.root_positions[static_cast<size_t>(k) + 1] - s.root_positions[static_cast<size_t>(k)];
      src_step = std::max<double>(src_step, glm::length(d));
      src_turn = std::max<double>(
          src_turn,
          std::abs(std::remainder(viewer::heading(s.pose(k + 1)[0]) - viewer::heading(s.pose(k)[0]), 2 * M_PI)));
    }
  }
  double step = 0, turn = 0;
  for (int k = 0; k + 1 < a.frame_count(); ++k) {
    const glm::vec3 d = a.root_positions[static_cast<size_t>(k) + 1] - a.root_positions[static_cast<size_t>(k)];
    step = std::max<double>(step, glm::length(d));
    turn = std::max<double>(
        turn, std::abs(std::remainder(viewer::heading(a.pose(k + 1)[0]) - viewer::heading(a.pose(k)[0]), 2 * M_PI)));
  }
  EXPECT_LE(step, 1.5 * src_step + 0.01) << "root jumps " << step << " m in one frame";
  EXPECT_LE(turn, 1.5 * src_turn + 1.0 / kDeg) << "root turns " << turn * kDeg << " degrees in one frame";
  // It travels: the last frame is far from where the clips start.
  const glm::vec3 end = a.root_positions.back();
  EXPECT_GT(std::hypot(end.x, end.z), 4.0);
  // Vertical position is kept: in the solo part of the fourth range the height is the
  // source's at the same clip time.
  const core::ClipInfo& w = db.clips[static_cast<size_t>(core::find_clip(db, "walk", "test"))];
  const ResolvedRange last = resolve(db, {"walk:0-2", "walk:0-2", "run:0-1.5@3.8", "walk:0-2"}, 30, 0.5)[3];
  for (int k = static_cast<int>(std::ceil((last.at + 0.6) * 30)); k < a.frame_count(); ++k) {
    const double tau = k / 30.0 - last.at;
    const int f = static_cast<int>(std::lround(tau * w.fps));
    EXPECT_NEAR(a.root_positions[static_cast<size_t>(k)].y, db.root_positions[static_cast<size_t>(w.first_frame + f)].y,
                2e-3);
  }
}

core::MotionDb negated(const core::MotionDb& db, int clip, const std::function<bool(int)>& flip) {
  core::MotionDb out = db;
  const core::ClipInfo& c = out.clips[static_cast<size_t>(clip)];
  for (int f = 0; f < c.frame_count; ++f)
    if (flip(f))
      for (int j = 0; j < kJoints; ++j) {
        glm::quat& r = out.rotations[static_cast<size_t>(c.first_frame + f) * kJoints + j];
        r = -r;
      }
  return out;
}

TEST(BlendTest, QuaternionSignFlipAcrossASeamIsHandled) {
  // The shortest path: slerp towards -b is slerp towards b.
  const glm::quat qa = glm::angleAxis(0.3f, glm::vec3(0, 1, 0)), qb = glm::angleAxis(1.1f, glm::vec3(0, 1, 0));
  EXPECT_LT(viewer::rotation_angle(viewer::slerp_shortest(qa, -qb, 0.5f), glm::angleAxis(0.7f, glm::vec3(0, 1, 0))),
            1e-5);
  // Clip 1 is clip 0 with every quaternion negated: the same motion. Blending clip 0
  // into clip 1 at the same clip times must give clip 0 back, smooth through the seam.
  const core::Database syn = make_synthetic_database(11, 1, 90);
  core::MotionDb db = syn.motion;
  db.clips.push_back(db.clips[0]);
  db.clips[1].name = "negated";
  db.clips[1].first_frame = db.total_frames();
  for (int f = 0; f < 90; ++f) {
    for (int j = 0; j < kJoints; ++j) db.rotations.push_back(-db.rotations[static_cast<size_t>(f) * kJoints + j]);
    db.root_positions.push_back(db.root_positions[static_cast<size_t>(f)]);
  }
  db.rest_offsets.insert(db.rest_offsets.end(), db.rest_offsets.begin(), db.rest_offsets.begin() + kJoints);
  db.mean_pose.insert(db.mean_pose.end(), db.mean_pose.begin(), db.mean_pose.begin() + kJoints);
  const Animation a = blend(db, {"synthetic_0:0-1.6", "negated:1.0-2.9@1.0"}, 30);
  ASSERT_EQ(a.seams[0].kind, viewer::SeamKind::kTransition);
  ASSERT_EQ(a.frame_count(), 88);
  for (int k = 0; k < a.frame_count(); ++k) {
    for (int j = 0; j < kJoints; ++j)
      ASSERT_LT(viewer::rotation_angle(a.pose(k)[j], db.rotations[static_cast<size_t>(k) * kJoints + j]), 1e-4)
          << core::kJointName[j] << " frame " << k;
    ASSERT_LT(glm::length(a.root_positions[static_cast<size_t>(k)] - db.root_positions[static_cast<size_t>(k)]), 1e-4)
        << "frame " << k;
  }
  // Across a gap the interpolation takes the short way too.
  const Animation g = blend(db, {"synthetic_0:0-1", "negated:1.0-2.0@1.5"}, 30);
  ASSERT_EQ(g.seams[0].kind, viewer::SeamKind::kInterpolation);
  for (int k = 0; k + 1 < g.frame_count(); ++k)
    for (int j = 0; j < kJoints; ++j) ASSERT_LT(turn_deg(g, k, j), 20.0) << core::kJointName[j] << " frame " << k;

  // Stored frames flip sign inside a clip (the indexer keeps w >= 0): sampling between
  // them at another rate takes the short way as well.
  const core::MotionDb flipped = negated(syn.motion, 0, [](int f) { return f % 2 == 1; });
  const Animation x = blend(syn.motion, {"synthetic_0"}, 47), y = blend(flipped, {"synthetic_0"}, 47);
  ASSERT_EQ(x.frame_count(), y.frame_count());
  for (int k = 0; k < x.frame_count(); ++k)
    for (int j = 0; j < kJoints; ++j) ASSERT_LT(viewer::rotation_angle(x.pose(k)[j], y.pose(k)[j]), 1e-4);
}

TEST(BlendTest, GapsInterpolateFromTheLastPoseToTheFirst) {
  const auto pa = random_pose(5, 1.5f), pb = random_pose(6, 1.5f);
  const core::MotionDb db = constant_pose_db({pa, pb}, 31);  // 1 s each
  const Animation a = blend(db, {"pose_0:0-1", "pose_1:0-1@1.5"}, 30);
  ASSERT_EQ(a.seams.size(), 1u);
  EXPECT_EQ(a.seams[0].kind, viewer::SeamKind::kInterpolation);
  EXPECT_DOUBLE_EQ(a.seams[0].start, 1.0);
  EXPECT_DOUBLE_EQ(a.seams[0].end, 1.5);
  ASSERT_EQ(a.frame_count(), 76);  // 2.5 s at 30 fps
  for (int j = 1; j < kJoints; ++j) {
    EXPECT_LT(viewer::rotation_angle(a.pose(30)[j], pa[j]), 1e-6);
    EXPECT_LT(viewer::rotation_angle(a.pose(45)[j], pb[j]), 1e-6);
    // Half way through the gap, half way between the poses.
    EXPECT_LT(viewer::rotation_angle(a.pose(37)[j], viewer::slerp_shortest(pa[j], pb[j], 0.5f)) * kDeg,
              0.1 * viewer::rotation_angle(pa[j], pb[j]) * kDeg + 1e-3);
  }
  // The root keeps walking through the gap at the clips' 1 m/s: it arrives 0.5 m on.
  EXPECT_NEAR(a.root_positions[45].x - a.root_positions[30].x, 0.5, 0.02);
  EXPECT_NEAR(a.root_positions[45].x, 1.5, 0.02);
  for (int k = 30; k < 45; ++k) EXPECT_GT(a.root_positions[static_cast<size_t>(k) + 1].x, a.root_positions[k].x);
}

// The blend is as long as the timeline: its last frame is the output frame nearest the
// timeline's end. Times written to the millisecond end a hair before or after a frame
// (the sketch pad marks In and Out on output frames and keeps milliseconds); flooring
// lost that frame (a 3.333 s timeline gave 100 frames, 3.30 s).
TEST(BlendTest, LastFrameIsTheOneNearestTheTimelinesEnd) {
  const core::Database syn = make_synthetic_database(13, 2, 150);  // 5 s each at 30 fps
  const struct {
    std::vector<std::string> ranges;
    double end;
    int frames;
  } cases[] = {
      {{"synthetic_0:0-3.333"}, 3.333, 101},                          // 99.99 frames: 3.333 s, not 3.30
      {{"synthetic_0:2.567-3.7"}, 1.133, 35},                         // In at frame 77, Out at 111: 34 frames long
      {{"synthetic_0:0-3.3334"}, 3.3334, 101},                        // just past a frame
      {{"synthetic_0:0-3.3"}, 3.3, 100},                              // on a frame
      {{"synthetic_0:0-3.349"}, 3.349, 101},                          // under half a frame on
      {{"synthetic_0:0-3.351"}, 3.351, 102},                          // over half a frame on
      {{"synthetic_0:0.2-1.0", "synthetic_1:0.5-1.533"}, 1.433, 44},  // 0.4 s overlap: 0.4 + 1.033
      {{"synthetic_0"}, 149 / 30.0, 150},                             // a whole clip: its frames
  };
  for (const auto& c : cases) {
    const std::vector<ResolvedRange> r = resolve(syn.motion, c.ranges);
    ASSERT_NEAR(r.back().out_end(), c.end, 1e-9) << c.ranges.back();
    const Animation a = blend(syn.motion, c.ranges, 30);
    EXPECT_EQ(a.frame_count(), c.frames) << c.ranges.back();
    EXPECT_LE(std::abs(a.duration() - c.end), 0.5 / 30 + 1e-9) << c.ranges.back() << ": " << a.duration() << " s";
  }
  // The frame past a range's end holds its last pose: 3.3333 s samples the clip at 3.333 s,
  // 0.99 of the way from its frame 99 to its frame 100.
  const Animation a = blend(syn.motion, {"synthetic_0:0-3.333"}, 30);
  const size_t f99 = static_cast<size_t>(syn.motion.clips[0].first_frame + 99);
  const glm::vec3 want =
      syn.motion.root_positions[f99] + 0.99f * (syn.motion.root_positions[f99 + 1] - syn.motion.root_positions[f99]);
  EXPECT_LT(glm::length(a.root_positions[100] - want), 1e-5);
}

TEST(BlendTest, RetargetsEveryClipToOneSkeleton) {
  core::Database syn = make_synthetic_database(21, 2, 30);
  // Clip 1: a taller subject (bones 1.2 times longer) whose arms hang down in its rest
  // pose (an A-pose instead of a T-pose).
  glm::vec3* rest1 = syn.motion.rest_offsets.data() + kJoints;
  for (int j = 0; j < kJoints; ++j) rest1[j] *= 1.2f;
  const glm::quat down = glm::angleAxis(-0.8f, glm::vec3(0, 0, 1));
  for (int j : {core::kLeftElbow, core::kLeftHandDummy, core::kLeftHand}) rest1[j] = down * rest1[j];
  viewer::BlendOptions opt;
  opt.skeleton_clip = 0;
  const auto ranges = resolve(syn.motion, {"synthetic_1"});
  const Animation a = viewer::blend(syn.motion, ranges, opt);
  for (int j = 0; j < kJoints; ++j) EXPECT_EQ(a.rest_offsets[j], syn.motion.rest_offsets[static_cast<size_t>(j)]);
  // Every bone points where the source's bone points; the root path is scaled to the
  // shorter legs.
  const core::ClipInfo& c = syn.motion.clips[1];
  for (int f = 0; f < a.frame_count(); f += 7) {
    std::array<glm::vec3, kJoints> src;
    core::forward_kinematics(
        std::span<const glm::vec3, kJoints>(rest1, kJoints),
        std::span<const glm::quat, kJoints>(
            syn.motion.rotations.data() + static_cast<size_t>(c.first_frame + f) * kJoints, kJoints),
        syn.motion.root_positions[static_cast<size_t>(c.first_frame + f)], src);
    const auto out = a.positions(f);
    for (int j = 1; j < kJoints; ++j) {
      const int p = core::kParent[j];
      const glm::vec3 ds = glm::normalize(src[j] - src[p]), dout = glm::normalize(out[j] - out[p]);
      EXPECT_GT(glm::dot(ds, dout), 1 - 1e-5) << core::kJointName[j] << " frame " << f;
    }
    EXPECT_NEAR(glm::length(out[core::kPelvis] - src[core::kPelvis] / 1.2f), 0, 1e-4);
  }
}

// ---- BVH export ------------------------------------------------------------------

TEST(BvhExportTest, HierarchyHasAJointAtEveryStandardPointAndOneBranchPerChild) {
  const auto h = viewer::bvh_hierarchy();
  ASSERT_EQ(h.size(), 27u);
  EXPECT_EQ(h[0].name, "pelvis");
  for (int j = 0; j < kJoints; ++j) {
    int found = 0;
    for (const auto& b : h) found += b.name == core::kJointName[j];
    EXPECT_EQ(found, 1) << core::kJointName[j];
  }
  int ends = 0;
  for (const auto& b : h) ends += b.end_site;
  EXPECT_EQ(ends, 5);  // head, feet, hands
}

// Writes the animation as BVH, reads it with the indexer, and compares every joint of
// every frame.
void expect_round_trip(const Animation& a, const std::string& what) {
  const std::string text = viewer::format_bvh(a);
  const indexer::RawClip raw = indexer::parse_bvh(text, what + ".bvh");
  const indexer::StandardClip back = indexer::build_standard_clip(raw, {});
  EXPECT_EQ(back.map_name, "sketch2mocap");
  EXPECT_NEAR(back.info.fps, a.fps, 1e-9);
  ASSERT_EQ(back.info.frame_count, a.frame_count());
  double worst = 0;
  for (int f = 0; f < a.frame_count(); ++f) {
    const auto want = a.positions(f), got = back.pose(f);
    for (int j = 0; j < kJoints; ++j) worst = std::max<double>(worst, glm::length(want[j] - got[j]));
  }
  EXPECT_LT(worst, 1e-4) << what << ": joints differ by up to " << worst << " m";
}

TEST(BvhExportTest, RoundTripThroughOurReaderGivesTheSameJointPositions) {
  // Synthetic clips turn every joint a lot, the pelvis all the way round.
  const core::Database syn = make_synthetic_database(5, 3, 60);
  expect_round_trip(blend(syn.motion, {"synthetic_0", "synthetic_1:0.5-1.9", "synthetic_2@3.5"}), "synthetic");
  expect_round_trip(blend(sample_db().motion, {"walk:0-2", "run:0-1.5", "jump"}, 30), "sample");
  // Near gimbal lock of the Z X Y order (x = 90 degrees).
  auto p = random_pose(9, 1.0f);
  p[core::kLeftKnee] =
      glm::angleAxis(static_cast<float>(M_PI / 2), glm::vec3(1, 0, 0)) * glm::angleAxis(0.4f, glm::vec3(0, 1, 0));
  p[core::kLeftElbow] = glm::angleAxis(static_cast<float>(M_PI / 2 - 1e-4), glm::vec3(1, 0, 0));
  expect_round_trip(blend(constant_pose_db({p}, 5), {"pose_0"}), "gimbal");
}

TEST(BvhExportTest, MeanBindPoseBecomesTheRestPoseAndKeepsTheMotion) {
  const core::MotionDb& db = sample_db().motion;
  viewer::BlendOptions opt;
  opt.bind_pose = viewer::BindPose::kMean;
  const Animation a = viewer::blend(db, resolve(db, {"walk:0-1.5", "squat:0.5-2"}), opt);
  expect_round_trip(a, "mean-bind");
  // The file's rest pose is the walk's mean pose: the reader's rest offsets are the
  // mean pose's bone vectors.
  const indexer::StandardClip back =
      indexer::build_standard_clip(indexer::parse_bvh(viewer::format_bvh(a), "m.bvh"), {});
  const int walk = core::find_clip(db, "walk", "test");
  std::array<glm::quat, kJoints> mean;
  std::copy_n(db.mean_pose.begin() + walk * kJoints, kJoints, mean.begin());
  mean[core::kPelvis] = glm::quat(1, 0, 0, 0);
  std::array<glm::vec3, kJoints> bind;
  core::forward_kinematics(a.rest_offsets, mean, glm::vec3(0.0f), bind);
  for (int j = 1; j < kJoints; ++j)
    EXPECT_LT(glm::length(back.rest_offsets[j] - (bind[j] - bind[core::kParent[j]])), 1e-5) << core::kJointName[j];
  // ... which is not the T-pose: the arms hang.
  EXPECT_GT(glm::length(back.rest_offsets[core::kLeftElbow] - a.rest_offsets[core::kLeftElbow]), 0.05);
}

// Blender's own importer (bpy.ops.import_anim.bvh) on our file: joint count, frame
// count and where the joints are (Blender turns y up into z up: (x, y, z) -> (x, -z, y)).
TEST(BvhExportTest, ImportsIntoBlender) {
  // scripts/install-deps.sh installs Debian's Blender; CI sets S2M_REQUIRE_BLENDER so that
  // a missing one fails instead of skipping.
  if (std::system("command -v blender >/dev/null 2>&1") != 0) {
    if (std::getenv("S2M_REQUIRE_BLENDER")) FAIL() << "blender is not on PATH (scripts/install-deps.sh installs it)";
    GTEST_SKIP() << "skipped: blender is not on PATH (install Blender to check the BVH import)";
  }
  TempDir dir;
  const Animation a = blend(sample_db().motion, {"walk:0-2", "run:0-1.5"}, 30);
  viewer::write_bvh(a, dir / "blend.bvh");
  const std::vector<int> frames = {0, a.frame_count() / 2, a.frame_count() - 1};
  const std::string script = R"(
import bpy, json, sys
bpy.ops.wm.read_factory_settings(use_empty=True)
# Debian 12's Blender 3.4 runs Python 3.11, and its BVH importer still opens the file
# with mode 'rU' (io_anim_bvh/import_bvh.py, read_bvh); Python 3.11 removed the 'U'
# (a no-op since Python 3) and refuses the mode. The importer's module gets an open()
# that drops the 'U'; the file is read exactly as before.
import builtins, io_anim_bvh.import_bvh as import_bvh
import_bvh.open = lambda file, mode='r', *a, **k: builtins.open(file, mode.replace('U', ''), *a, **k)
bpy.ops.import_anim.bvh(filepath=sys.argv[-2], update_scene_fps=True, update_scene_duration=True)
arm = [o for o in bpy.context.scene.objects if o.type == 'ARMATURE'][0]
act = arm.animation_data.action
keys = int(round(act.frame_range[1] - act.frame_range[0])) + 1
out = {'bones': len(arm.data.bones), 'keys': keys, 'fps': bpy.context.scene.render.fps, 'heads': {}}
for f in json.loads(sys.argv[-1]):
    bpy.context.scene.frame_set(int(act.frame_range[0]) + f)
    out['heads'][str(f)] = {b.name: list(arm.matrix_world @ b.head) for b in arm.pose.bones}
print('S2M_BLENDER ' + json.dumps(out))
)";
  write_text(dir / "check.py", script);
  std::string list = "[";
  for (size_t i = 0; i < frames.size(); ++i) list += (i ? "," : "") + std::to_string(frames[i]);
  list += "]";
  const std::string cmd = "blender --background --factory-startup --python-exit-code 1 --python " +
                          q(dir / "check.py") + " -- " + q(dir / "blend.bvh") + " '" + list + "' 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) output.append(buf, n);
  ASSERT_EQ(::pclose(pipe), 0) << output;
  const size_t at = output.find("S2M_BLENDER ");
  ASSERT_NE(at, std::string::npos) << output;
  const nlohmann::json r = nlohmann::json::parse(output.substr(at + 12, output.find('\n', at) - at - 12));
  EXPECT_EQ(r["bones"].get<int>(), 27);
  EXPECT_EQ(r["keys"].get<int>(), a.frame_count());
  EXPECT_EQ(r["fps"].get<int>(), 30);
  double moved = 0;
  for (int f : frames) {
    const auto p = a.positions(f);
    for (int j = 0; j < kJoints; ++j) {
      const auto& h = r["heads"][std::to_string(f)][std::string(core::kJointName[j])];
      const glm::vec3 got(h[0].get<float>(), h[1].get<float>(), h[2].get<float>());
      EXPECT_LT(glm::length(got - glm::vec3(p[j].x, -p[j].z, p[j].y)), 1e-3) << core::kJointName[j] << " frame " << f;
    }
    moved = std::max<double>(moved, glm::length(p[core::kPelvis] - a.positions(0)[core::kPelvis]));
  }
  EXPECT_GT(moved, 1.0);  // a plausible motion: the figure travels
}

// ---- rendering -------------------------------------------------------------------

Animation short_walk() { return blend(sample_db().motion, {"walk:0-1", "run:0-1"}, 15, 0.3); }

TEST(RenderTest, ContactSheetPngHasTheRequestedSize) {
  TempDir dir;
  viewer::RenderOptions opt;
  opt.width = 900;
  opt.height = 500;
  EXPECT_EQ(viewer::render_contact_sheet(short_walk(), dir / "sheet.png", opt, 6), 6);
  const cv::Mat img = cv::imread((dir / "sheet.png").string());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 900);
  EXPECT_EQ(img.rows, 500);
}

TEST(RenderTest, VideoHasOneFramePerAnimationFrame) {
  TempDir dir;
  const Animation a = short_walk();
  viewer::RenderOptions opt;
  opt.width = 320;
  opt.height = 240;
  EXPECT_EQ(viewer::render_video(a, dir / "preview.mp4", opt), a.frame_count());
  cv::VideoCapture cap((dir / "preview.mp4").string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(cap.isOpened());
  int frames = 0;
  cv::Mat f;
  while (cap.read(f)) {
    EXPECT_EQ(f.cols, 320);
    EXPECT_EQ(f.rows, 240);
    ++frames;
  }
  EXPECT_EQ(frames, a.frame_count());
  EXPECT_NEAR(cap.get(cv::CAP_PROP_FPS), 15, 0.01);
}

TEST(RenderTest, GifHasOneImagePerFrameAndPlaysAtTheAnimationsRate) {
  TempDir dir;
  const Animation a = short_walk();
  viewer::RenderOptions opt;
  opt.width = 200;
  opt.height = 160;
  EXPECT_EQ(viewer::render_gif(a, dir / "preview.gif", opt), a.frame_count());
  int err = 0;
  GifFileType* gif = DGifOpenFileName((dir / "preview.gif").string().c_str(), &err);
  ASSERT_NE(gif, nullptr) << GifErrorString(err);
  ASSERT_EQ(DGifSlurp(gif), GIF_OK);
  EXPECT_EQ(gif->SWidth, 200);
  EXPECT_EQ(gif->SHeight, 160);
  EXPECT_EQ(gif->ImageCount, a.frame_count());
  int total_cs = 0;
  for (int i = 0; i < gif->ImageCount; ++i) {
    GraphicsControlBlock gcb;
    ASSERT_EQ(DGifSavedExtensionToGCB(gif, i, &gcb), GIF_OK);
    total_cs += gcb.DelayTime;
  }
  EXPECT_NEAR(total_cs, 100.0 * a.frame_count() / a.fps, 1.0);
  DGifCloseFile(gif, &err);
}

TEST(RenderTest, ReferenceSheetIsAnA4PageAt150DpiWithPencilLines) {
  TempDir dir;
  viewer::RenderOptions opt;
  opt.width = viewer::kA4Width150;
  opt.height = viewer::kA4Height150;
  for (viewer::EdgeFilter e : {viewer::EdgeFilter::kCanny, viewer::EdgeFilter::kSobel}) {
    opt.edges = e;
    EXPECT_EQ(viewer::render_reference_sheet(short_walk(), dir / "ref.png", opt, 6), 6);
    const cv::Mat img = cv::imread((dir / "ref.png").string(), cv::IMREAD_GRAYSCALE);
    ASSERT_EQ(img.cols, 1240);
    ASSERT_EQ(img.rows, 1754);
    const double dark = cv::countNonZero(img < 150) / static_cast<double>(img.total());
    EXPECT_GT(dark, 0.003);  // strokes were drawn
    EXPECT_LT(dark, 0.2);    // and it is still mostly paper
  }
}

// Facing the camera (yaw 0, pitch 0: the camera looks along -z at a figure facing +z),
// the figure's left side (blue) is on the right of the picture, as a person facing you.
TEST(RenderTest, LeftLimbsAppearOnTheRightWhenTheFigureFacesTheCamera) {
  core::MotionDb db = constant_pose_db({random_pose(1, 0.0f)}, 3);
  for (int f = 0; f < 3; ++f) db.rotations[static_cast<size_t>(f) * kJoints] = glm::quat(1, 0, 0, 0);
  const Animation a = blend(db, {"pose_0"});
  viewer::RenderOptions opt;
  opt.yaw = 0;
  opt.pitch = 0;
  opt.labels = false;
  const viewer::FigureRenderer r(a, opt);
  cv::Mat img;
  r.draw(0, img, {400, 400});
  double blue_x = 0, red_x = 0;
  int blue = 0, red = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b c = img.at<cv::Vec3b>(y, x);
      if (c[0] > 150 && c[2] < 110) blue_x += x, ++blue;
      if (c[2] > 150 && c[0] < 110) red_x += x, ++red;
    }
  ASSERT_GT(blue, 100);
  ASSERT_GT(red, 100);
  EXPECT_GT(blue_x / blue, 220);
  EXPECT_LT(red_x / red, 180);
}

// ---- the command line ------------------------------------------------------------

TEST(ViewerCli, BlendsTheSampleQueryAndRendersItsPreview) {
  TempDir dir;
  const CommandResult query =
      run_app("query " + q(sample_db_file()) + " " + q(source_dir() / "data" / "sketches" / "walk.json") +
              " --json --top 3 --backend cpu");
  ASSERT_EQ(query.exit_code, 0) << query.output;
  write_text(dir / "query.json", query.output);
  const CommandResult b = run_app("blend " + q(sample_db_file()) + " --from-query " + q(dir / "query.json") +
                                  " --top 3 -o " + q(dir / "blend.bvh") + " --save-timeline " + q(dir / "t.json"));
  ASSERT_EQ(b.exit_code, 0) << b.output;
  EXPECT_NE(b.output.find("blended 3 ranges"), std::string::npos) << b.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "blend.bvh"));
  const indexer::StandardClip back = indexer::build_standard_clip(indexer::read_bvh(dir / "blend.bvh"), {});
  EXPECT_GT(back.info.frame_count, 30);
  // The preview from the BVH with the query's camera, and from the saved timeline.
  const CommandResult r = run_app("render " + q(dir / "blend.bvh") + " --from-query " + q(dir / "query.json") + " -o " +
                                  q(dir / "blend.png") + " --size 800x400");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(the query's)"), std::string::npos) << r.output;
  const cv::Mat img = cv::imread((dir / "blend.png").string());
  EXPECT_EQ(img.cols, 800);
  EXPECT_EQ(img.rows, 400);
  const CommandResult s = run_app("render " + q(sample_db_file()) + " --timeline " + q(dir / "t.json") + " -o " +
                                  q(dir / "sheet.png") + " --sheet --frames 6");
  ASSERT_EQ(s.exit_code, 0) << s.output;
  EXPECT_EQ(cv::imread((dir / "sheet.png").string()).cols, 1240);
  const CommandResult g = run_app("render " + q(sample_db_file()) + " --clip walk:0-1 --fps 10 -o " +
                                  q(dir / "walk.gif") + " --size 160x120");
  ASSERT_EQ(g.exit_code, 0) << g.output;
  EXPECT_NE(g.output.find("11 frames"), std::string::npos) << g.output;
}

TEST(ViewerCli, BadTimelinesFailCleanly) {
  TempDir dir;
  const std::string db = q(sample_db_file());
  const std::string out = " -o " + q(dir / "x.bvh");
  const CommandResult unknown = run_app("blend " + db + " --clip walk_9:0-1" + out);
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_NE(unknown.output.find("error: --clip walk_9:0-1: unknown clip \"walk_9\" (the database has 8 clips: "),
            std::string::npos)
      << unknown.output;
  const CommandResult outside = run_app("blend " + db + " --clip walk:1.0-9.0" + out);
  EXPECT_EQ(outside.exit_code, 1);
  EXPECT_NE(outside.output.find("is outside clip walk (0-"), std::string::npos) << outside.output;
  const CommandResult backwards = run_app("blend " + db + " --clip walk:2-1" + out);
  EXPECT_EQ(backwards.exit_code, 1);
  EXPECT_NE(backwards.output.find("end 1 s is before start 2 s"), std::string::npos) << backwards.output;
  const CommandResult empty = run_app("blend " + db + out);
  EXPECT_EQ(empty.exit_code, 2);  // a usage error (tests/exit_code_test.cc)
  EXPECT_NE(empty.output.find("which ranges? give --clip"), std::string::npos) << empty.output;
  write_text(dir / "bad.json", "{\"ranges\": [{\"clip\": \"walk\", \"end\": \"x\"}]}");
  const CommandResult bad_file = run_app("blend " + db + " --timeline " + q(dir / "bad.json") + out);
  EXPECT_EQ(bad_file.exit_code, 1);
  EXPECT_NE(bad_file.output.find("bad.json: ranges[0].end: \"x\" is not a time"), std::string::npos) << bad_file.output;
  const CommandResult bad_ext = run_app("render " + db + " --clip walk -o " + q(dir / "x.txt"));
  EXPECT_EQ(bad_ext.exit_code, 2);
  EXPECT_NE(bad_ext.output.find("render writes .mp4"), std::string::npos) << bad_ext.output;
  const CommandResult no_range = run_app("render " + db + " -o " + q(dir / "x.png"));
  EXPECT_EQ(no_range.exit_code, 2);
  EXPECT_NE(no_range.output.find("which part of the database?"), std::string::npos) << no_range.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.bvh"));
}

}  // namespace
}  // namespace s2m::testing
