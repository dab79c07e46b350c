#pragma once
// The method's accuracy test (section 5.2), and the harder tests built on it.
//
// In-database protocol (the paper's): a random snapshot seen from a random camera (yaw
// 0-360, pitch 0-45 degrees), drawn as jittered joints, is queried against the whole
// database; success at n when its own clip is among the first n clips.
//
// Cross-subject protocol (EvalOptions::leave_out): the searched database leaves out
// some subjects' clips (a mask over clips: nothing is re-indexed), and the queries are
// random frames (not only snapshots) of those clips, posed by forward kinematics from
// the motion database: a pose captured on another person. Its own clip cannot come back,
// so only the pose error and action measures below apply.
//
// Either protocol draws queries as joints (jitter, distortion) or as strokes
// (eval/draw_model.h), read by the real extractor (engine::extract_skeleton), and
// takes random poses or each action's characteristic ones (engine/rank/action_labels.h).
// Every row reports the top result's pose error, the best among the first 8, and the
// library floor (eval/pose_floor.h): the least pose error any snapshot of the searched
// database has against the query's true pose, i.e. the best the library allows.

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <glm/vec3.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/database.h"
#include "engine/match/curve.h"
#include "engine/match/curve_matcher.h"
#include "engine/match/matcher.h"
#include "engine/rank/consensus.h"
#include "engine/rank/ground.h"
#include "engine/rank/hubness.h"
#include "engine/search/collection.h"
#include "eval/draw_model.h"

namespace s2m::engine {

inline constexpr std::array<int, 6> kSuccessRanks = {1, 2, 4, 8, 16, 32};
inline constexpr int kBestOf = 8;       // the best pose error among the first kBestOf results
inline constexpr int kActionRanks = 4;  // action retrieval: the same label among the first kActionRanks
// Ratios to the floor's median are left out (NaN) below this many degrees: the query's
// own pose is in the searched database and the floor is rounding.
inline constexpr double kMinFloorForRatio = 0.1;

// kImage: the strokes drawn in pencil on paper and read back (EvalOptions::read_drawing).
enum class EvalInput { kJoints, kStrokes, kImage };
// Strokes or their drawing on paper: the stroke model's options apply.
inline bool drawn_input(EvalInput i) { return i != EvalInput::kJoints; }
enum class EvalPoses { kRandom, kCharacteristic };
const char* to_string(EvalInput i);
const char* to_string(EvalPoses p);

struct LeaveOut {
  bool each = false;                  // leave-one-subject-out: every query's own subject
  std::vector<std::string> subjects;  // else these subjects (see clip_subjects)
  bool active() const { return each || !subjects.empty(); }
};

// One query of one row as evaluate() measured it (EvalOptions::trace).
struct EvalTrace {
  size_t row = 0;  // index into evaluate()'s rows
  int query = 0;
  int32_t clip = -1, frame = 0;                 // the pose drawn: frame of clip
  bool readable = true;                         // false: the extractor or the matcher rejected the drawing
  std::vector<int32_t> results;                 // snapshots, best first (per clip), -1 padded
  std::vector<float> scores;                    // their scores
  const core::JointPositions* truth = nullptr;  // the pose drawn, valid during the callback
  double risk = -1;    // the first result's consensus risk, degrees (engine/rank/consensus.h); -1: off
  double spread = -1;  // the same under kSpreadTemperature, what the error model reads
  double score = 0;    // the first result's score (after the re-ranking)
  double top1 = 180, best8 = 180, floor = 180;  // pose errors, degrees
};

struct EvalOptions {
  int queries = 1000;
  std::vector<double> jitter = {0.01, 0.02, 0.05};  // fractions of the drawn figure's height
  double extremity_jitter = -1;                     // hands and feet; < 0: same as the others
  double distort = 0;                               // each drawn bone scaled by a factor in [1 - d, 1 + d]
  uint64_t seed = 1;
  // Each a row of its own, through the same search (SearchRequest::cost); the camera
  // search and the consensus are the collection's (SearcherOptions).
  std::vector<Cost> costs = {Cost::kPoints, Cost::kAngle};
  // How queries are drawn: joints use `jitter` (one row per level), strokes `wobble`
  // (one row per level) and `draw` for the rest of the stroke model (draw.wobble and
  // draw.distort are set from `wobble` and `distort`).
  EvalInput input = EvalInput::kJoints;
  std::vector<double> wobble = {0.01};
  DrawOptions draw;
  // kImage: the figure's strokes (canvas units, y down) drawn on paper from `seed` and
  // read back into a 2D skeleton in the same canvas units (y up, as Sketch2D); nullopt
  // when the reading fails. Set by the program from the image reader's library
  // (app/eval_command.cc: engine/sketch/image_library.h; engine/sketch/pencil.h, then image_strokes.h).
  std::function<std::optional<Sketch2D>(const std::vector<std::vector<glm::vec2>>& strokes, uint32_t seed)>
      read_drawing;
  // kStrokes: the strokes given without their parts, so the stroke reader recognises them
  // from the figure's shape (read_parts, the sketch pad's "any order" mode), as an image's
  // strokes are.
  bool unnamed_strokes = false;
  std::vector<EvalPoses> poses = {EvalPoses::kRandom};
  LeaveOut leave_out;
  std::string subject_regex;  // clip name -> subject, first capture group; empty: CMU naming
  // Ranking ablation (engine/rank/hubness.h): every score minus hub_weight times the
  // snapshot's typical similarity over `hub.references` drawings of the searched clips
  // (> 0 suppresses hubs as CSLS does, < 0 favours typical poses); 0: off.
  double hub_weight = 0;
  // Then places 2 to vary_actions go to actions not yet shown (engine/rank/consensus.h,
  // action variety); 0 or 1: off.
  int vary_actions = 0;
  HubnessOptions hub;
  // Strokes only: each query also draws a ground line under the support foot
  // (engine/rank/ground.h; the model in eval_measure.cc draw_ground), and the search uses it.
  bool ground = false;
  double ground_weight = kGroundWeight;
  // Two key poses (issue 26): each query also draws the pose key_pose_gap seconds later
  // in the same clip (the clip's last frame when it ends sooner), from the same camera
  // with the same stroke model (its own random numbers), and the search ranks clips by
  // both (Equation 3.5, the second pose's desired time key_pose_gap after the first).
  // The measures read each ranked clip's match of the first pose. 1: one pose.
  int key_poses = 1;
  double key_pose_gap = 0.5;
  std::function<void(const EvalTrace&)> trace;  // when set, called for every query of every row
  // --with-curve: each query also carries the trajectory of this standard joint from the
  // query's own clip (make_eval_curve), and every row is run again with it; -1: none.
  int curve_joint = -1;
  double curve_duration = 1.0;  // seconds of trajectory drawn, centred on the query's time
  double curve_weight = 0.01;   // w of Equation 3.6 (CombineOptions::curve_weight)
  double curve_window = 1.0;    // seconds either side of the matched time searched
};

// Pose errors of a row's queries, degrees.
struct ErrorSummary {
  double median = 0;
  double under_15 = 0;  // share under 15 degrees
  double under_20 = 0;
};

// A 95% interval of a row's figure: the 2.5th and 97.5th percentiles of it over
// kBootstrapResamples resamples of the row's queries, drawn with replacement (the same
// queries for every figure of a resample, so the ratios pair each query's top result
// with its own floor). It says how far the figure could move with other queries of the
// same kind; compare two settings on the same seed, whose queries are the same.
struct Interval {
  double lo = NAN, hi = NAN;
};
inline constexpr int kBootstrapResamples = 1000;

struct RowIntervals {
  Interval top1_median, top1_under_15, top1_under_20;
  Interval best8_median, best8_under_20;
  Interval top1_ratio, best8_ratio;
  Interval action_first, action_first4;  // over the queries of labelled clips
  Interval own_clip_first;               // in-database rows only
};

struct LabelScore {
  int queries = 0;    // queries of clips with this label
  double top1 = 0;    // share whose first result has the label
  double top4 = 0;    // share with the label among the first kActionRanks results
  double chance = 0;  // mean share of the searched clips that have the label
  int subjects = 0;   // subjects of the database with a clip of the label (ClipSubjects)
};

struct EvalRow {
  Cost cost;
  double jitter;  // the noise level: jitter for joints, wobble for strokes
  EvalInput input = EvalInput::kJoints;
  EvalPoses poses = EvalPoses::kRandom;
  int queries = 0;
  int key_poses = 1;       // key poses drawn per query (EvalOptions::key_poses)
  int curve_joint = -1;    // the joint whose trajectory the queries carried; -1: pose only
  double curve_share = 0;  // share of the queries that carried one (make_eval_curve)
  // Share of queries whose clip is in the first n; only when the query's own clip is
  // searched (not under leave-out).
  bool own_clip_searched = true;
  std::array<double, kSuccessRanks.size()> success{};
  double median_pose_error = 0;  // degrees, of the top result (= top1.median)
  double share_under_15 = 0;     // share with pose error < 15 degrees (= top1.under_15)
  ErrorSummary top1, best8, floor;
  double top1_ratio = 0, best8_ratio = 0;  // medians over the floor's median; NaN under kMinFloorForRatio
  // Action retrieval over the queries of labelled clips (action_labels.h).
  LabelScore action;
  std::vector<LabelScore> per_label;  // [action_labels() index]
  int unreadable = 0;                 // stroke queries the extractor rejected: 180 degrees, no label match
  RowIntervals ci;                    // 95% bootstrap intervals of the figures above
};

// Clip name -> subject: CMU naming by default (the name up to its first '_', the whole
// name when it has none: "16_07" is subject 16), else the first capture group of
// `regex` searched in the name. `names` sorted; of_clip[clip] indexes it. Throws
// std::invalid_argument for a bad regex or a clip it does not match.
struct ClipSubjects {
  std::vector<std::string> names;
  std::vector<int32_t> of_clip;
};
ClipSubjects clip_subjects(const core::MotionDb& motion, const std::string& regex);

// Median and shares under 15 and 20 degrees of `errors` (sorted in place).
ErrorSummary summarise_errors(std::vector<double>& errors);

// One row's measures per query, in query order, for bootstrap_intervals.
struct QueryMeasures {
  std::vector<double> top1, best8, floor;  // pose errors, degrees; the same length
  // Action retrieval: -1 when the query's clip has no label, else whether the first
  // result / any of the first kActionRanks has it (0 or 1).
  std::vector<int8_t> first, first4;
  std::vector<int8_t> own_first;  // -1: not measured (leave-out), else whether the own clip came first
};

// The 95% intervals (Interval) of the figures of a row with measures `m`, from
// kBootstrapResamples resamples drawn from `seed`; an interval is NaN where the row has
// no such figure (no labelled query, no own clip, a floor under kMinFloorForRatio).
RowIntervals bootstrap_intervals(const QueryMeasures& m, uint64_t seed);

// The 2D joints a user "drew" of `pose` seen from the camera at (yaw, pitch) (radians),
// y up, in screen metres: the projection, every bone scaled by a factor in
// [1 - distort, 1 + distort] (children carried along), then every joint moved by
// exactly jitter * the projected figure's height in a random direction (hands and feet
// by extremity_jitter when >= 0). Hand dummies are left out. Draws from `rng` in that
// order; `height` (optional) receives the projected figure's height.
Sketch2D draw_joints(const core::JointPositions& pose, float yaw, float pitch, double jitter, double extremity_jitter,
                     double distort, std::mt19937_64& rng, float* height = nullptr);

// One drawn test query: the true snapshot and the 2D joints the user "drew".
struct EvalQuery {
  int32_t snapshot;
  float yaw, pitch;  // radians
  float height;      // of the projected figure, screen metres: what jitter is a fraction of
  Sketch2D sketch;
};

// The query `index` of a run: the same seed gives the same queries for every cost and backend.
EvalQuery make_eval_query(const core::SnapshotDb& db, uint64_t seed, int index, double jitter, double extremity_jitter,
                          double distort);

// Mean angle in degrees between the 3D bone directions (the kBones compared bones) of
// two poses after the best rotation of `b` about the vertical axis and the best
// left/right labelling of `b`: blind to bone lengths, so it compares poses across
// subjects. The rotation is found on a 1-degree grid refined in 0.05-degree steps.
double pose_error(const core::JointPositions& a, const core::JointPositions& b);
// The same for one labelling `labelling` of b (bit 0: arms swapped, bit 1: legs swapped):
// pose_error is the least of the four.
double pose_error_labelled(const core::JointPositions& a, const core::JointPositions& b, int labelling);
// pose_error of two snapshots.
double pose_error(const core::SnapshotDb& db, int32_t a, int32_t b);

// Runs the test `options` describe: rows for each pose kind, noise level and cost, in
// that order. With no leave-out and joint input, the random-pose rows are the method's
// test exactly as make_eval_query draws it. Throws std::invalid_argument for options
// the database cannot serve (an unknown subject, naming the known ones; no labelled clip
// for characteristic poses; every subject left out).
//
// Every query is searched by `collection` (one database) as `query` searches it
// (Collection::search; the leave-out, the hubs' weight and the cost are request
// options), so the test measures what users run. Its searcher's options should have no
// error model: the trace's spread is then under kSpreadTemperature, what --calibrate fits.
std::vector<EvalRow> evaluate(const Collection& collection, const EvalOptions& options);

// The trajectory the user "drew" beside query `index` (q, made by make_eval_query with
// the same seed and index): `joint`'s track in the query snapshot's clip over `duration`
// seconds centred on its time (cut at the clip's ends), at 30 samples per second,
// projected by the query's camera, y up, and jittered like the pose but as a hand
// wobbles rather than as a seismograph: offsets of exactly jitter * q.height in random
// directions at knots every kCurveKnotSeconds, linear between them. Empty when the
// window holds fewer than two samples, or when the joint's projected path is shorter
// than kCurveMinPath figure heights: nobody draws a motion line for a part at rest, and
// such a "curve" would be the jitter's own shape.
inline constexpr double kCurveKnotSeconds = 0.25;
inline constexpr double kCurveMinPath = 0.15;
std::vector<glm::vec2> make_eval_curve(const core::Database& db, const JointTracks& tracks, const EvalQuery& q,
                                       uint64_t seed, int index, int joint, double duration, double jitter);

// The test of `evaluate` on the full database; with options.curve_joint >= 0, each
// (jitter, cost) row is followed by the same queries carrying the joint's trajectory,
// ranked by Equation 3.6 (engine/rank/combine.h) with curves matched by `curves`.
std::vector<EvalRow> evaluate(const Collection& collection, const JointTracks& tracks, const CurveMatcher& curves,
                              const EvalOptions& options);

}  // namespace s2m::engine
