// The accuracy test's parts: the stroke model, action labels and characteristic frames,
// the library floor against brute force, and the protocols (leave-out masks, the floor
// below every result, the in-database test unchanged).

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <map>
#include <set>

#include "engine/match/cpu/cpu_matcher.h"
#include "engine/match/pose_math.h"
#include "engine/rank/action_labels.h"
#include "eval/draw_model.h"
#include "eval/eval.h"
#include "eval/pose_floor.h"
#include "indexer/collection.h"
#include "tests/synthetic.h"
#include "tests/test_util.h"

namespace s2m::engine {
namespace {

using core::kJoints;

// data/sample indexed in-process, once: eight clips, each its own subject.
const core::Database& sample() { return testing::sample_database(); }

int32_t clip_named(const core::Database& db, const std::string& name) {
  for (size_t c = 0; c < db.motion.clips.size(); ++c)
    if (db.motion.clips[c].name == name) return static_cast<int32_t>(c);
  ADD_FAILURE() << "no clip " << name;
  return 0;
}

core::JointPositions centred(const core::JointPositions& p) {
  core::JointPositions out;
  for (int j = 0; j < kJoints; ++j) out[j] = p[j] - p[core::kPelvis];
  return out;
}

// ---- action labels -----------------------------------------------------------------

int label_of(const std::string& description) {
  const int l = action_label(description);
  return l;
}

std::string label_name(const std::string& description) {
  const int l = label_of(description);
  return l < 0 ? "-" : action_labels()[static_cast<size_t>(l)];
}

TEST(ActionLabelTest, SampleDescriptionsAndCmuWording) {
  // Every sample clip, as data/sample/descriptions.txt describes it.
  std::map<std::string, std::string> want = {{"walk", "walk"},   {"run", "run"},   {"jump", "jump"}, {"kick", "kick"},
                                             {"punch", "punch"}, {"squat", "sit"}, {"sit", "sit"},   {"wave", "-"}};
  for (const core::ClipInfo& c : sample().motion.clips) {
    ASSERT_FALSE(c.description.empty()) << c.name << ": the indexer found no description";
    EXPECT_EQ(label_name(c.description), want.at(c.name)) << c.name << ": " << c.description;
  }
  // CMU's wording: first match wins, keywords start words, karate names.
  EXPECT_EQ(label_name("dance - small jetes, pirouette"), "dance");
  EXPECT_EQ(label_name("dancing bear (human subject)"), "dance");
  EXPECT_EQ(label_name("Mawashigeri"), "kick");
  EXPECT_EQ(label_name("Oiduki"), "punch");
  EXPECT_EQ(label_name("boxing"), "punch");
  EXPECT_EQ(label_name("Start Hop Stop"), "jump");
  EXPECT_EQ(label_name("walk, veer left"), "walk");
  EXPECT_EQ(label_name("walk forward, arms swinging"), "walk");
  EXPECT_EQ(label_name("Swing"), "golf");
  EXPECT_EQ(label_name("Baseball Pitch"), "throw");
  EXPECT_EQ(label_name("sidewalk chalk"), "-");
  EXPECT_EQ(label_name("Empi"), "-");
  EXPECT_EQ(label_name(""), "-");
}

TEST(ActionLabelTest, CharacteristicFramesAreTheActionsExtremes) {
  const core::Database& db = sample();
  struct Case {
    std::string clip;
    std::function<float(const core::JointPositions&)> measure;
  };
  using namespace core;
  const std::vector<Case> cases = {
      {"kick", [](const core::JointPositions& p) { return std::abs(p[kLeftFoot].y - p[kRightFoot].y); }},
      {"jump", [](const core::JointPositions& p) { return p[kPelvis].y; }},
      {"sit",
       [](const core::JointPositions& p) { return -(p[kPelvis].y - std::min(p[kLeftFoot].y, p[kRightFoot].y)); }},
      {"walk",
       [](const core::JointPositions& p) {
         return glm::length(glm::vec2(p[kLeftFoot].x - p[kRightFoot].x, p[kLeftFoot].z - p[kRightFoot].z));
       }},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.clip);
    const int32_t c = clip_named(db, k.clip);
    const std::vector<int32_t> frames =
        characteristic_frames(db.motion, c, action_label(db.motion.clips[c].description));
    ASSERT_FALSE(frames.empty());
    std::vector<float> m;
    for (int32_t f = 0; f < db.motion.clips[c].frame_count; ++f) m.push_back(k.measure(db.motion.frame_joints(c, f)));
    const auto lo = std::min_element(m.begin(), m.end()), hi = std::max_element(m.begin(), m.end());  // the first
    // The extreme frame itself is one of them, and every one is near the extreme.
    EXPECT_NE(std::find(frames.begin(), frames.end(), static_cast<int32_t>(hi - m.begin())), frames.end());
    for (int32_t f : frames) EXPECT_GE(m[static_cast<size_t>(f)], *lo + 0.8f * (*hi - *lo) - 1e-5f) << "frame " << f;
    // Peaks are at least the window apart.
    for (size_t i = 1; i < frames.size(); ++i) EXPECT_GT(frames[i] - frames[i - 1], 0);
  }
  EXPECT_TRUE(characteristic_frames(db.motion, 0, 0).empty());  // dance: none
}

// ---- subjects ------------------------------------------------------------------------

TEST(ClipSubjectsTest, CmuNamingAndPatterns) {
  core::MotionDb m;
  for (const char* n : {"16_07", "16_08", "05_01", "walk"}) {
    core::ClipInfo c;
    c.name = n;
    m.clips.push_back(c);
  }
  const ClipSubjects s = clip_subjects(m, "");
  EXPECT_EQ(s.names, (std::vector<std::string>{"05", "16", "walk"}));
  EXPECT_EQ(s.of_clip, (std::vector<int32_t>{1, 1, 0, 2}));
  core::MotionDb trials;
  trials.clips.assign(m.clips.begin(), m.clips.begin() + 3);
  const ClipSubjects t = clip_subjects(trials, "_(0([0-9]))$");
  EXPECT_EQ(t.names, (std::vector<std::string>{"01", "07", "08"})) << "the first group, not the second";
  try {
    clip_subjects(m, "^([0-9]+)_");
    ADD_FAILURE() << "walk does not match";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("clip walk does not match"), std::string::npos) << e.what();
  }
  EXPECT_THROW(clip_subjects(m, "^[0-9]+"), std::invalid_argument);  // no group
  EXPECT_THROW(clip_subjects(m, "(["), std::invalid_argument);
}

// ---- pose error and the floor ----------------------------------------------------------

TEST(PoseErrorTest, ArraysAgreeWithSnapshotsAndIgnoreHeadingAndLabels) {
  const core::Database db = testing::make_synthetic_database(31, 4, 12);
  for (int32_t a : {0, 7, 20})
    for (int32_t b : {3, 30})
      EXPECT_EQ(pose_error(db.snapshots, a, b), pose_error(db.snapshots.joints(a), db.snapshots.joints(b)));
  // The same pose turned about the vertical, and with left and right swapped.
  const core::JointPositions p = db.snapshots.joints(9);
  core::JointPositions turned, mirrored;
  const float c = std::cos(1.1f), s = std::sin(1.1f);
  for (int j = 0; j < kJoints; ++j) {
    turned[j] = glm::vec3(c * p[j].x + s * p[j].z, p[j].y, -s * p[j].x + c * p[j].z);
    mirrored[j] = p[relabel(j, 3)];
  }
  EXPECT_LT(pose_error(p, turned), 0.05);
  EXPECT_LT(pose_error(p, mirrored), 0.05);
  EXPECT_GT(pose_error_labelled(p, mirrored, 0), 1.0) << "labelling 0 alone does not undo the swap";
}

// Brute force: pose_error on every searched snapshot.
double brute_floor(const core::SnapshotDb& db, const core::JointPositions& truth,
                   const std::vector<uint8_t>& excluded) {
  double best = 180;
  for (size_t s = 0; s < db.size(); ++s)
    if (excluded.empty() || !excluded[static_cast<size_t>(db.clip[s])])
      best = std::min(best, pose_error(truth, db.joints(static_cast<int32_t>(s))));
  return best;
}

TEST(PoseFloorTest, EqualsBruteForce) {
  const uint64_t seed = 20260511;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const core::Database synthetic = testing::make_synthetic_database(static_cast<uint32_t>(seed), 6, 30);
  for (const core::Database* db : {&sample(), &synthetic}) {
    const PoseFloor floor(db->snapshots);
    const size_t clips = db->motion.clips.size();
    int pruned = 0;
    for (int q = 0; q < 12; ++q) {
      // A random frame, and a random mask that leaves its own clip out half the time.
      const int32_t c = static_cast<int32_t>(std::min<double>(u(rng) * clips, clips - 1));
      const int32_t f = static_cast<int32_t>(u(rng) * (db->motion.clips[c].frame_count - 1));
      const core::JointPositions truth = centred(db->motion.frame_joints(c, f));
      std::vector<uint8_t> excluded;
      if (q % 2) {
        excluded.assign(clips, 0);
        excluded[static_cast<size_t>(c)] = 1;
        excluded[static_cast<size_t>((c + 1) % clips)] = u(rng) < 0.5;
      }
      const FloorResult got = floor.floor(truth, excluded);
      EXPECT_EQ(got.error, brute_floor(db->snapshots, truth, excluded)) << "query " << q;
      ASSERT_GE(got.snapshot, 0);
      EXPECT_EQ(got.error, pose_error(truth, db->snapshots.joints(got.snapshot)));
      if (!excluded.empty()) {
        EXPECT_NE(db->snapshots.clip[static_cast<size_t>(got.snapshot)], c);
      }
      pruned += got.evaluated < static_cast<int>(db->snapshots.size()) * 4;
    }
    EXPECT_GT(pruned, 0) << "the bounds never ruled a pair out";
  }
  std::vector<uint8_t> all(synthetic.motion.clips.size(), 1);
  EXPECT_EQ(PoseFloor(synthetic.snapshots).floor(synthetic.snapshots.joints(0), all).snapshot, -1);
}

TEST(PoseFloorTest, AngleBoundConstantIsBelowTheTrueMinimum) {
  double least = INFINITY;
  for (int i = 0; i < 200000; ++i) {
    const double x = -1 + 2.0 * i / 200000;
    least = std::min(least, std::acos(x) / (2 - 2 * x));
  }
  EXPECT_LT(kAngleBound, least);
  EXPECT_GT(kAngleBound, least - 0.001);
}

// ---- the stroke model -----------------------------------------------------------------

// The sample walk's frame 40 seen from (yaw, pitch).
core::JointPositions walk_pose(int frame = 40) {
  return (sample().motion).frame_joints(clip_named(sample(), "walk"), frame);
}

DrawOptions exact_drawing() {
  DrawOptions o;
  o.wobble = 0;
  o.distort = 0;
  o.end_error = 0;
  o.foreshortening = 0;
  o.inward_share = 0;
  return o;
}

TEST(DrawModelTest, SameSeedSameStrokesWithTheirParts) {
  DrawOptions o;
  o.distort = 0.2;
  const DrawnFigure a = draw_figure(walk_pose(), 0.7f, 0.3f, o, 42), b = draw_figure(walk_pose(), 0.7f, 0.3f, o, 42);
  const DrawnFigure c = draw_figure(walk_pose(), 0.7f, 0.3f, o, 43);
  ASSERT_EQ(a.strokes.size(), 6u);
  const Part order[] = {Part::kSpine, Part::kHead, Part::kLeftArm, Part::kRightArm, Part::kLeftLeg, Part::kRightLeg};
  bool differ = false;
  for (size_t s = 0; s < 6; ++s) {
    EXPECT_EQ(a.strokes[s].part, order[s]);
    ASSERT_EQ(a.strokes[s].canvas_points, b.strokes[s].canvas_points) << "stroke " << s;
    differ |= a.strokes[s].canvas_points != c.strokes[s].canvas_points;
  }
  EXPECT_TRUE(differ) << "another seed draws the same strokes";
  EXPECT_FLOAT_EQ(a.height, kCanvasHeight);
}

TEST(DrawModelTest, ExactDrawingExtractsNearTheTrueJoints) {
  using namespace core;
  for (int frame : {10, 40, 75})
    for (float yaw : {0.3f, 1.9f, 4.0f})
      for (double circle : {0.0, 1.0}) {
        SCOPED_TRACE("frame " + std::to_string(frame) + " yaw " + std::to_string(yaw) + " circle " +
                     std::to_string(circle));
        DrawOptions o = exact_drawing();
        o.head_circle_share = circle;
        const DrawnFigure fig = draw_figure(walk_pose(frame), yaw, 0.4f, o, 7);
        const Sketch2D s = extract_skeleton(fig.strokes, "test");
        const float h = fig.height;
        auto off = [&](int j) { return glm::distance(glm::vec2(s.joints[j].x, -s.joints[j].y), fig.truth[j]) / h; };
        // Stroke ends land on their joints.
        for (int j : {kPelvis, kCollar, kLeftShoulder, kRightShoulder, kLeftHip, kRightHip, kLeftHand, kRightHand,
                      kLeftFoot, kRightFoot})
          EXPECT_LT(off(j), 1e-3f) << kJointName[j];
        // Elbows and knees at the bend (33 samples along the stroke), or at half the limb.
        for (int j : {kLeftElbow, kRightElbow, kLeftKnee, kRightKnee}) EXPECT_LT(off(j), 0.06f) << kJointName[j];
        // The spine's inner joints are spaced evenly along it by the extractor.
        for (int j : {kLowerSpine, kUpperSpine}) EXPECT_LT(off(j), 0.05f) << kJointName[j];
        if (circle > 0) {
          // A circle from chin to crown: the chin is the upper neck, the head its centre.
          EXPECT_LT(off(kUpperNeck), 0.02f);
          const glm::vec2 centre = 0.5f * (fig.truth[kUpperNeck] + fig.truth[kHead]);
          EXPECT_LT(glm::distance(glm::vec2(s.joints[kHead].x, -s.joints[kHead].y), centre) / h, 0.01f);
        } else {
          EXPECT_LT(off(kHead), 1e-3f);
          // Spaced evenly from the collar to the crown by the extractor, as the spine.
          for (int j : {kLowerNeck, kUpperNeck}) EXPECT_LT(off(j), 0.06f) << kJointName[j];
        }
      }
}

TEST(DrawModelTest, WobbleIsSmoothAndOfTheGivenSize) {
  DrawOptions o = exact_drawing();
  const DrawnFigure still = draw_figure(walk_pose(), 1.0f, 0.2f, o, 9);
  o.wobble = 0.02;
  const DrawnFigure shaky = draw_figure(walk_pose(), 1.0f, 0.2f, o, 9);
  const float amplitude = 0.02f * kCanvasHeight;
  float largest = 0, steepest = 0;
  for (size_t s = 0; s < still.strokes.size(); ++s) {
    const auto& a = still.strokes[s].canvas_points;
    const auto& b = shaky.strokes[s].canvas_points;
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      largest = std::max(largest, glm::distance(a[i], b[i]));
      if (i > 0) steepest = std::max(steepest, glm::distance(b[i] - a[i], b[i - 1] - a[i - 1]));
    }
  }
  EXPECT_LE(largest, amplitude * 1.001f);
  EXPECT_GT(largest, amplitude * 0.8f);
  // Points are kStrokeStep figure heights apart and knots kWobbleKnot: a hand, not noise.
  EXPECT_LT(steepest, 0.25f * amplitude);
}

TEST(DrawModelTest, DroppedPartsAreMissingAndTheOthersUnchanged) {
  DrawOptions o;
  const DrawnFigure all = draw_figure(walk_pose(), 2.0f, 0.1f, o, 5);
  o.drop[static_cast<size_t>(Part::kHead)] = o.drop[static_cast<size_t>(Part::kLeftArm)] = true;
  const DrawnFigure some = draw_figure(walk_pose(), 2.0f, 0.1f, o, 5);
  ASSERT_EQ(some.strokes.size(), 4u);
  std::set<Part> parts;
  for (const Stroke& s : some.strokes) {
    parts.insert(s.part);
    for (const Stroke& t : all.strokes)
      if (t.part == s.part) {
        EXPECT_EQ(s.canvas_points, t.canvas_points);
      }
  }
  EXPECT_EQ(parts.count(Part::kHead) + parts.count(Part::kLeftArm), 0u);
  const Sketch2D sk = extract_skeleton(some.strokes, "test");
  EXPECT_FALSE(sk.present[core::kHead]);
  EXPECT_FALSE(sk.present[core::kLeftHand]);
  EXPECT_TRUE(sk.present[core::kRightHand]);
}

TEST(DrawModelTest, ForeshortenedBonesAreDrawnLongerAsPeopleDo) {
  using namespace core;
  const core::JointPositions p = centred(walk_pose());
  for (float yaw : {0.5f, 2.5f}) {
    const Camera cam = camera_axes(yaw, 0.6f);
    std::array<float, 3> length{};  // drawn right upper arm, canvas units, at foreshortening 0, 0.3, 1
    const double shares[] = {0.0, 0.3, 1.0};
    float scale = 0;
    for (int i = 0; i < 3; ++i) {
      DrawOptions o = exact_drawing();
      o.foreshortening = shares[i];
      const DrawnFigure fig = draw_figure(p, yaw, 0.6f, o, 1);
      length[i] = glm::distance(fig.drawn[kRightElbow], fig.drawn[kRightShoulder]);
      scale = fig.scale;
      // The arm stroke runs through the drawn joints, from the shoulder.
      EXPECT_EQ(fig.strokes[3].part, Part::kRightArm);
      EXPECT_LT(glm::distance(fig.strokes[3].canvas_points.front(), fig.drawn[kRightShoulder]), 1e-3f);
    }
    const glm::vec3 bone = p[kRightElbow] - p[kRightShoulder];
    const float full = glm::length(bone),
                projected = glm::length(glm::vec2(glm::dot(cam.ex, bone), glm::dot(cam.ey, bone)));
    EXPECT_NEAR(length[0], scale * projected, 1e-3f * scale);
    EXPECT_NEAR(length[1], scale * (projected + 0.3f * (full - projected)), 1e-3f * scale);
    EXPECT_NEAR(length[2], scale * full, 1e-3f * scale);
  }
}

// ---- the protocols ------------------------------------------------------------------------

EvalOptions small_run(EvalInput input) {
  EvalOptions o;
  o.queries = 12;
  o.seed = 3;
  o.costs = {Cost::kPoints};
  o.jitter = {0.02};
  o.input = input;
  return o;
}
constexpr int kSmallRunIterations = 3;  // of the camera search, for small_run's rows

// The search the accuracy test runs (Collection::search), on the CPU backend.
std::unique_ptr<Collection> eval_search(const core::Database& db, int iterations = CameraSearch{}.iterations) {
  SearcherOptions so;
  so.backend = Backend::kCpu;
  so.max_results = kSuccessRanks.back();
  so.search.iterations = iterations;
  return std::make_unique<Collection>(db, "test", so);
}

TEST(EvalProtocolTest, LeftOutClipsNeverComeBack) {
  const core::Database& db = sample();
  for (EvalInput input : {EvalInput::kJoints, EvalInput::kStrokes}) {
    SCOPED_TRACE(to_string(input));
    // Leave-one-subject-out: every sample clip is its own subject.
    EvalOptions o = small_run(input);
    o.leave_out.each = true;
    o.poses = {EvalPoses::kRandom, EvalPoses::kCharacteristic};
    std::set<int32_t> queried;
    int traced = 0;
    o.trace = [&](const EvalTrace& t) {
      ++traced;
      queried.insert(t.clip);
      for (int32_t s : t.results)
        if (s >= 0) {
          EXPECT_NE(db.snapshots.clip[static_cast<size_t>(s)], t.clip) << "query " << t.query;
        }
    };
    const std::vector<EvalRow> rows = evaluate(*eval_search(db, kSmallRunIterations), o);
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_EQ(traced, 24);
    EXPECT_GT(queried.size(), 3u);
    for (const EvalRow& r : rows) EXPECT_FALSE(r.own_clip_searched);
    // A list: queries come only from the listed subjects, and none of theirs is returned.
    o.leave_out = {.each = false, .subjects = {"walk", "run"}};
    const std::set<int32_t> out = {clip_named(db, "walk"), clip_named(db, "run")};
    o.trace = [&](const EvalTrace& t) {
      EXPECT_TRUE(out.count(t.clip)) << db.motion.clips[static_cast<size_t>(t.clip)].name;
      for (int32_t s : t.results)
        if (s >= 0) {
          EXPECT_FALSE(out.count(db.snapshots.clip[static_cast<size_t>(s)]));
        }
    };
    evaluate(*eval_search(db, kSmallRunIterations), o);
  }
}

TEST(EvalProtocolTest, UnnamedStrokesAreReadByTheirShape) {
  // --unnamed: the same figures, their parts left for the stroke reader to recognise.
  // Where it reads a figure, it reads the one drawn (the sample's standing figures), so
  // no query is lost that the named strokes read and the errors stay those of the named.
  const core::Database& db = sample();
  EvalOptions o = small_run(EvalInput::kStrokes);
  o.draw.end_error = 0;
  o.draw.inward_share = 0;
  std::vector<double> named_top1;
  o.trace = [&](const EvalTrace& t) { named_top1.push_back(t.readable ? t.top1 : -1); };
  const EvalRow named = evaluate(*eval_search(db, kSmallRunIterations), o).at(0);
  o.unnamed_strokes = true;
  std::vector<double> unnamed_top1;
  o.trace = [&](const EvalTrace& t) { unnamed_top1.push_back(t.readable ? t.top1 : -1); };
  const EvalRow unnamed = evaluate(*eval_search(db, kSmallRunIterations), o).at(0);
  ASSERT_EQ(named_top1.size(), unnamed_top1.size());
  EXPECT_GE(unnamed.unreadable, named.unreadable);
  int both = 0;
  for (size_t q = 0; q < named_top1.size(); ++q) {
    if (named_top1[q] < 0 || unnamed_top1[q] < 0) continue;
    ++both;
    EXPECT_NEAR(unnamed_top1[q], named_top1[q], 1e-6) << "query " << q;
  }
  EXPECT_GT(both, 0);
  std::printf("named: %d of %d unread; unnamed: %d unread, %d read by both, the same errors\n", named.unreadable,
              named.queries, unnamed.unreadable, both);
}

TEST(EvalProtocolTest, FloorIsAtMostEveryResult) {
  const core::Database& db = sample();
  for (bool leave_out : {false, true}) {
    EvalOptions o = small_run(EvalInput::kStrokes);
    o.leave_out.each = leave_out;
    o.distort = 0.2;
    int readable = 0;
    o.trace = [&](const EvalTrace& t) {
      if (!t.readable) return;
      ++readable;
      EXPECT_LE(t.floor, t.best8) << "query " << t.query;
      EXPECT_LE(t.best8, t.top1) << "query " << t.query;
    };
    const std::vector<EvalRow> rows = evaluate(*eval_search(db, kSmallRunIterations), o);
    EXPECT_GT(readable, 10);
    for (const EvalRow& r : rows) {
      EXPECT_LE(r.floor.median, r.best8.median);
      EXPECT_LE(r.best8.median, r.top1.median);
      EXPECT_EQ(r.queries, o.queries);
    }
    if (leave_out) {
      EXPECT_GT(rows[0].floor.median, kMinFloorForRatio) << "the left-out clip's own snapshots were searched";
    }
  }
}

TEST(EvalProtocolTest, InDatabaseJointsAreTheMethodsTest) {
  // The method's test as eval always ran it, written out: the new protocol must give
  // exactly these numbers for the same seed.
  const core::Database db = testing::make_synthetic_database(77, 8, 25);
  const auto matcher = make_cpu_matcher(db.snapshots, db.motion.clips.size());
  EvalOptions o = small_run(EvalInput::kJoints);
  o.jitter = {0.01, 0.05};
  o.costs = {Cost::kPoints, Cost::kAngle};
  o.distort = 0.1;
  const std::vector<EvalRow> rows = evaluate(*eval_search(db, kSmallRunIterations), o);
  ASSERT_EQ(rows.size(), 4u);
  size_t n = 0;
  for (double jitter : o.jitter)
    for (Cost cost : o.costs) {
      MatchOptions mo;
      mo.cost = cost;
      mo.search.iterations = kSmallRunIterations;
      std::array<double, kSuccessRanks.size()> success{};
      std::vector<double> errors;
      for (int i = 0; i < o.queries; ++i) {
        const EvalQuery q = make_eval_query(db.snapshots, o.seed, i, jitter, o.extremity_jitter, o.distort);
        const MatchResults r = matcher->match(q.sketch, kSuccessRanks.back(), mo);
        int rank = kSuccessRanks.back() + 1;
        for (size_t k = 0; k < r.size(); ++k)
          if (r.snapshot[k] >= 0 && db.snapshots.clip[static_cast<size_t>(r.snapshot[k])] ==
                                        db.snapshots.clip[static_cast<size_t>(q.snapshot)]) {
            rank = static_cast<int>(k) + 1;
            break;
          }
        for (size_t m = 0; m < kSuccessRanks.size(); ++m) success[m] += rank <= kSuccessRanks[m];
        errors.push_back(r.snapshot[0] >= 0 ? pose_error(db.snapshots, q.snapshot, r.snapshot[0]) : 180.0);
      }
      const EvalRow& row = rows[n++];
      EXPECT_EQ(row.cost, cost);
      EXPECT_EQ(row.jitter, jitter);
      for (size_t m = 0; m < kSuccessRanks.size(); ++m) EXPECT_EQ(row.success[m], success[m] / o.queries);
      std::sort(errors.begin(), errors.end());
      EXPECT_EQ(row.median_pose_error, 0.5 * (errors[5] + errors[6]));
      EXPECT_LT(row.floor.median, 0.1) << "the query's own snapshot is searched";
      EXPECT_TRUE(std::isnan(row.top1_ratio));
    }
}

TEST(EvalProtocolTest, CharacteristicPosesComeFromLabelledClipsAtTheirPeaks) {
  const core::Database& db = sample();
  EvalOptions o = small_run(EvalInput::kJoints);
  o.queries = 20;
  o.poses = {EvalPoses::kCharacteristic};
  std::map<int32_t, std::vector<int32_t>> peaks;
  o.trace = [&](const EvalTrace& t) {
    const int label = action_label(db.motion.clips[static_cast<size_t>(t.clip)].description);
    ASSERT_GE(label, 0) << db.motion.clips[static_cast<size_t>(t.clip)].name << " has no label";
    if (!peaks.count(t.clip)) peaks[t.clip] = characteristic_frames(db.motion, t.clip, label);
    EXPECT_NE(std::find(peaks[t.clip].begin(), peaks[t.clip].end(), t.frame), peaks[t.clip].end());
  };
  const std::vector<EvalRow> rows = evaluate(*eval_search(db, kSmallRunIterations), o);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].action.queries, 20);
  int per_label = 0;
  for (const LabelScore& l : rows[0].per_label) per_label += l.queries;
  EXPECT_EQ(per_label, 20);
  EXPECT_GT(rows[0].action.chance, 0);
}

TEST(EvalProtocolTest, SameSeedSameRows) {
  const core::Database& db = sample();
  EvalOptions o = small_run(EvalInput::kStrokes);
  o.leave_out.each = true;
  const std::vector<EvalRow> a = evaluate(*eval_search(db, kSmallRunIterations), o),
                             b = evaluate(*eval_search(db, kSmallRunIterations), o);
  o.seed = 4;
  const std::vector<EvalRow> c = evaluate(*eval_search(db, kSmallRunIterations), o);
  EXPECT_EQ(a[0].top1.median, b[0].top1.median);
  EXPECT_EQ(a[0].floor.median, b[0].floor.median);
  EXPECT_EQ(a[0].action.top1, b[0].action.top1);
  EXPECT_NE(a[0].floor.median, c[0].floor.median);
}

// ---- bootstrap intervals ------------------------------------------------------------

TEST(BootstrapTest, ConstantMeasuresHaveNoSpread) {
  QueryMeasures m;
  m.top1.assign(50, 18.0), m.best8.assign(50, 15.0), m.floor.assign(50, 12.0);
  const RowIntervals c = bootstrap_intervals(m, 3);
  EXPECT_EQ(c.top1_median.lo, 18.0);
  EXPECT_EQ(c.top1_median.hi, 18.0);
  EXPECT_EQ(c.top1_under_20.lo, 1.0);
  EXPECT_EQ(c.top1_under_15.hi, 0.0);
  EXPECT_DOUBLE_EQ(c.top1_ratio.lo, 1.5);
  EXPECT_DOUBLE_EQ(c.best8_ratio.hi, 1.25);
  // Nothing was measured for actions or the own clip: no interval, not a made-up one.
  EXPECT_TRUE(std::isnan(c.action_first4.lo));
  EXPECT_TRUE(std::isnan(c.own_clip_first.hi));
}

TEST(BootstrapTest, ASharesIntervalIsTheBinomialOne) {
  // 400 queries, half of them under 20 degrees: the normal approximation gives
  // 0.5 +- 1.96 sqrt(0.25 / 400) = 0.451-0.549.
  QueryMeasures m;
  for (int i = 0; i < 400; ++i) {
    m.top1.push_back(i % 2 ? 25.0 : 10.0);
    m.best8.push_back(10.0);
    m.floor.push_back(8.0);
    m.first.push_back(i % 4 == 0 ? -1 : i % 2);  // 300 labelled, 200 of them found first
    m.first4.push_back(i % 4 == 0 ? -1 : 1);
    m.own_first.push_back(-1);
  }
  const RowIntervals c = bootstrap_intervals(m, 11);
  EXPECT_NEAR(c.top1_under_20.lo, 0.451, 0.012);
  EXPECT_NEAR(c.top1_under_20.hi, 0.549, 0.012);
  EXPECT_LT(c.top1_median.lo, c.top1_median.hi);
  EXPECT_GE(c.top1_median.lo, 10.0);
  EXPECT_LE(c.top1_median.hi, 25.0);
  // 2/3 +- 1.96 sqrt(2/9 / 300) = 0.613-0.720, over the labelled queries only.
  EXPECT_NEAR(c.action_first.lo, 0.613, 0.014);
  EXPECT_NEAR(c.action_first.hi, 0.720, 0.014);
  EXPECT_EQ(c.action_first4.lo, 1.0);
  EXPECT_TRUE(std::isnan(c.own_clip_first.lo));
  // The same seed resamples the same queries.
  const RowIntervals again = bootstrap_intervals(m, 11);
  EXPECT_EQ(again.top1_under_20.lo, c.top1_under_20.lo);
  EXPECT_EQ(again.action_first.hi, c.action_first.hi);
}

TEST(BootstrapTest, RatiosPairEachQueryWithItsOwnFloor) {
  // Every query's top result is exactly 1.2 times its own floor, the floors spread
  // widely: paired resamples give 1.2 every time, unpaired ones would not.
  QueryMeasures m;
  for (int i = 0; i < 200; ++i) {
    const double floor = 5.0 + i * 0.1;
    m.floor.push_back(floor);
    m.top1.push_back(1.2 * floor);
    m.best8.push_back(floor);
  }
  const RowIntervals c = bootstrap_intervals(m, 5);
  EXPECT_NEAR(c.top1_ratio.lo, 1.2, 1e-9);
  EXPECT_NEAR(c.top1_ratio.hi, 1.2, 1e-9);
  EXPECT_NEAR(c.best8_ratio.lo, 1.0, 1e-9);
  EXPECT_GT(c.top1_median.hi - c.top1_median.lo, 1.0);
}

TEST(BootstrapTest, MismatchedMeasuresAreRefused) {
  QueryMeasures m;
  m.top1 = {1, 2, 3}, m.best8 = {1, 2}, m.floor = {1, 2, 3};
  EXPECT_THROW(bootstrap_intervals(m, 1), std::invalid_argument);
  EXPECT_TRUE(std::isnan(bootstrap_intervals(QueryMeasures{}, 1).top1_median.lo));
}

TEST(EvalProtocolTest, RowsCarryIntervalsAroundTheirFigures) {
  const core::Database& db = sample();
  EvalOptions o = small_run(EvalInput::kStrokes);
  o.leave_out.each = true;
  const std::vector<EvalRow> rows = evaluate(*eval_search(db, kSmallRunIterations), o);
  ASSERT_FALSE(rows.empty());
  for (const EvalRow& r : rows) {
    EXPECT_LE(r.ci.top1_median.lo, r.top1.median);
    EXPECT_GE(r.ci.top1_median.hi, r.top1.median);
    EXPECT_LE(r.ci.best8_median.lo, r.best8.median);
    EXPECT_GE(r.ci.best8_median.hi, r.best8.median);
    EXPECT_LE(r.ci.top1_under_20.lo, r.top1.under_20);
    EXPECT_GE(r.ci.top1_under_20.hi, r.top1.under_20);
    EXPECT_TRUE(std::isnan(r.ci.own_clip_first.lo)) << "no own clip under leave-out";
  }
  o.leave_out.each = false;
  o.input = EvalInput::kJoints;
  for (const EvalRow& r : evaluate(*eval_search(db, kSmallRunIterations), o)) {
    const double own = r.success[0];
    EXPECT_LE(r.ci.own_clip_first.lo, own);
    EXPECT_GE(r.ci.own_clip_first.hi, own);
  }
}

TEST(EvalProtocolTest, BadOptionsAreNamed) {
  const core::Database& db = sample();
  EvalOptions o = small_run(EvalInput::kJoints);
  o.leave_out.subjects = {"walk", "118"};
  try {
    evaluate(*eval_search(db, kSmallRunIterations), o);
    ADD_FAILURE() << "an unknown subject was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("\"118\""), std::string::npos) << m;
    EXPECT_NE(m.find("jump, kick, punch, run, sit, squat, walk, wave"), std::string::npos) << m;
  }
  o.leave_out.subjects = {"jump", "kick", "punch", "run", "sit", "squat", "walk", "wave"};
  EXPECT_THROW(evaluate(*eval_search(db, kSmallRunIterations), o), std::invalid_argument);  // nothing left to search
  o.leave_out.subjects = {"wave"};
  o.poses = {EvalPoses::kCharacteristic};
  EXPECT_THROW(evaluate(*eval_search(db, kSmallRunIterations), o), std::invalid_argument);  // wave has no label
}

// ---- on the CMU corpus ------------------------------------------------------------------------

TEST(CmuEvalTest, LeaveOneSubjectOutWithStrokes) {
  S2M_REQUIRE_SHARED_MOCAP();
  const auto cmu = testing::shared_mocap() / "cmu";
  indexer::IndexOptions opt;
  std::vector<indexer::Rejected> rejected;
  const auto files = indexer::find_motion_files({cmu / "07", cmu / "09", cmu / "16"}, opt, rejected);
  const core::Database db = indexer::index_files(files, opt, {}).database;
  // cmu-mocap-index.txt lives two folders above the files.
  for (const core::ClipInfo& c : db.motion.clips) EXPECT_FALSE(c.description.empty()) << c.name;
  const ClipSubjects subjects = clip_subjects(db.motion, "");
  EXPECT_EQ(subjects.names, (std::vector<std::string>{"07", "09", "16"}));
  EvalOptions o = small_run(EvalInput::kStrokes);
  o.leave_out.each = true;
  o.distort = 0.2;
  o.poses = {EvalPoses::kRandom, EvalPoses::kCharacteristic};
  o.trace = [&](const EvalTrace& t) {
    const int32_t own = subjects.of_clip[static_cast<size_t>(t.clip)];
    for (int32_t s : t.results)
      if (s >= 0) {
        EXPECT_NE(subjects.of_clip[static_cast<size_t>(db.snapshots.clip[static_cast<size_t>(s)])], own);
      }
    if (t.readable) {
      EXPECT_LE(t.floor, t.top1);
    }
  };
  const std::vector<EvalRow> rows = evaluate(*eval_search(db, kSmallRunIterations), o);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].action.queries, o.queries) << "every characteristic query is of a labelled clip";
}

}  // namespace
}  // namespace s2m::engine

namespace s2m::engine {
namespace {

// Two key poses: each query also draws the pose key_pose_gap seconds later, and the
// search ranks clips by both (the combined ranking, no consensus), so two exact poses of
// a clip find that clip.
TEST(EvalProtocolTest, TwoKeyPosesRankClipsByBoth) {
  const core::Database& db = testing::sample_database();
  EvalOptions o;
  o.queries = 12;
  o.seed = 5;
  o.costs = {Cost::kPoints};
  o.jitter = {0.0};
  o.key_poses = 2;
  o.key_pose_gap = 0.4;
  std::vector<EvalTrace> traces;
  o.trace = [&](const EvalTrace& t) { traces.push_back(t); };
  SearcherOptions so;
  so.backend = Backend::kCpu;
  so.max_results = kSuccessRanks.back();
  const Collection collection(db, "test", so);
  const std::vector<EvalRow> rows = evaluate(collection, o);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].key_poses, 2);
  EXPECT_GE(rows[0].success[0], 11.0 / 12) << "two exact poses of a clip do not find it first";
  ASSERT_EQ(traces.size(), 12u);
  for (const EvalTrace& t : traces) {
    EXPECT_TRUE(t.readable);
    EXPECT_EQ(t.risk, -1) << "query " << t.query << ": a one-pose search (consensus ran)";
    std::set<int32_t> clips;
    for (int32_t s : t.results)
      if (s >= 0) clips.insert(db.snapshots.clip[static_cast<size_t>(s)]);
    EXPECT_EQ(clips.size(), std::count_if(t.results.begin(), t.results.end(), [](int32_t s) { return s >= 0; }))
        << "a clip ranked twice";
  }
  // One key pose, the same queries: consensus ran.
  o.key_poses = 1;
  traces.clear();
  evaluate(collection, o);
  EXPECT_GE(traces.at(0).risk, 0);
}

}  // namespace
}  // namespace s2m::engine

namespace s2m::engine {
namespace {

// Each label says how many subjects hold it: leaving one out leaves the others to find.
TEST(EvalProtocolTest, EachLabelCountsTheSubjectsThatHoldIt) {
  const core::Database& db = testing::sample_database();  // every clip its own subject
  EvalOptions o;
  o.queries = 8;
  o.costs = {Cost::kPoints};
  o.jitter = {0.02};
  o.poses = {EvalPoses::kCharacteristic};
  o.leave_out.each = true;
  SearcherOptions so;
  so.backend = Backend::kCpu;
  so.max_results = kSuccessRanks.back();
  const EvalRow row = evaluate(Collection(db, "test", so), o).at(0);
  std::map<std::string, int> want;  // label -> clips with it (each clip is a subject here)
  for (int l : clip_action_labels(db.motion))
    if (l >= 0) ++want[action_labels()[static_cast<size_t>(l)]];
  ASSERT_GE(want["sit"], 2) << "the sample's sit and squat";
  for (size_t l = 0; l < row.per_label.size(); ++l)
    EXPECT_EQ(row.per_label[l].subjects, want[action_labels()[l]]) << action_labels()[l];
}

}  // namespace
}  // namespace s2m::engine
