// `eval`: the method's accuracy test (section 5.2) and the cross-subject, stroke-drawn
// tests built on it (eval/eval.h).

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>

#include "app/commands.h"
#include "app/eval_report.h"
#include "app/matching.h"
#include "core/database.h"
#include <nlohmann/json.hpp>

#include "engine/match/curve.h"
#include "engine/match/curve_matcher.h"
#include "engine/rank/action_labels.h"
#include "engine/rank/consensus.h"
#include "engine/sketch/image_library.h"
#include "eval/eval.h"

namespace s2m::app {

namespace {

struct EvalArgs {
  std::string database;
  int queries = 1000;
  std::vector<double> jitter = {0.01, 0.02, 0.05};
  double extremity_jitter = -1;
  double distort = 0;
  std::string cost = "both";
  uint64_t seed = 1;
  bool json = false;
  std::string with_curve;  // joint name, empty: none
  double curve_duration = 1.0, curve_weight = 0.01, curve_window = 1.0;
  std::vector<std::string> leave_out;
  std::string subject_of;
  double hub_weight = 0;
  int hub_references = 128;
  int vary_actions = 0;
  int key_poses = 1;
  double key_pose_gap = 0.5;
  std::string input = "joints";
  std::string trace;  // CSV file of every query, empty: none
  std::string dump;   // JSON lines of every query's results for ranking research, empty: none
  bool calibrate = false;
  bool ground = false;
  double ground_weight = engine::kGroundWeight;
  std::vector<double> wobble = {0.01};
  engine::DrawOptions draw;
  bool unnamed = false;
  std::vector<std::string> drop;
  std::vector<std::string> poses = {"random"};
  EngineArgs engine;
  // Flags that only mean something with another, to refuse them clearly.
  std::vector<CLI::Option*> stroke_only, joint_only;
  CLI::Option* subject_of_flag = nullptr;
};

std::string joined(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& x : v) out += (out.empty() ? "" : ",") + x;
  return out;
}

engine::EvalOptions eval_options(const EvalArgs& a) {
  engine::EvalOptions opt;
  opt.queries = a.queries;
  opt.jitter = a.jitter;
  opt.extremity_jitter = a.extremity_jitter;
  opt.distort = a.distort;
  opt.seed = a.seed;
  if (a.cost == "points") opt.costs = {engine::Cost::kPoints};
  if (a.cost == "angle") opt.costs = {engine::Cost::kAngle};
  opt.curve_duration = a.curve_duration;
  opt.curve_weight = a.curve_weight;
  opt.curve_window = a.curve_window;
  opt.input = a.input == "strokes" ? engine::EvalInput::kStrokes
              : a.input == "image" ? engine::EvalInput::kImage
                                   : engine::EvalInput::kJoints;
  for (CLI::Option* f : engine::drawn_input(opt.input) ? a.joint_only : a.stroke_only)
    if (f->count() > 0)
      throw std::invalid_argument(f->get_name() + " applies to --input " +
                                  (engine::drawn_input(opt.input) ? "joints" : "strokes or image"));
  if (opt.input == engine::EvalInput::kImage) opt.read_drawing = engine::image_functions().read_pencil_drawing;
  opt.wobble = a.wobble;
  opt.unnamed_strokes = a.unnamed;
  if (a.unnamed && opt.input != engine::EvalInput::kStrokes)
    throw core::UsageError("eval", "--unnamed applies to --input strokes (an image's strokes are always unnamed)");
  opt.ground = a.ground;
  opt.ground_weight = a.ground_weight;
  opt.draw = a.draw;
  for (const std::string& name : a.drop) {
    const std::optional<engine::Part> p = engine::parse_part(name);
    if (!p)
      throw std::invalid_argument("--drop " + name + ": not a part (head, left_arm, right_arm, left_leg, right_leg)");
    if (*p == engine::Part::kSpine)
      throw std::invalid_argument("--drop spine: the spine is always drawn (the stroke extractor needs it)");
    opt.draw.drop[static_cast<size_t>(*p)] = true;
  }
  opt.poses.clear();
  for (const std::string& p : a.poses) {
    const engine::EvalPoses kind =
        p == "characteristic" ? engine::EvalPoses::kCharacteristic : engine::EvalPoses::kRandom;
    if (std::find(opt.poses.begin(), opt.poses.end(), kind) == opt.poses.end()) opt.poses.push_back(kind);
  }
  for (const std::string& s : a.leave_out) {
    if (s == "each" && a.leave_out.size() > 1)
      throw std::invalid_argument("--leave-out each stands alone (leave-one-subject-out); or list subjects: 05,16");
    if (s == "each")
      opt.leave_out.each = true;
    else if (!s.empty())
      opt.leave_out.subjects.push_back(s);
  }
  if (a.subject_of_flag->count() > 0 && !opt.leave_out.active())
    throw std::invalid_argument("--subject-of names the subjects --leave-out leaves out; give --leave-out too");
  opt.subject_regex = a.subject_of;
  opt.hub_weight = a.hub_weight;
  opt.hub.references = a.hub_references;
  opt.vary_actions = a.vary_actions;
  opt.key_poses = a.key_poses;
  opt.key_pose_gap = a.key_pose_gap;
  return opt;
}

int run_eval(const EvalArgs& a) {
  engine::EvalOptions opt = eval_options(a);
  if (!a.with_curve.empty()) {
    opt.curve_joint = core::joint_from_name(a.with_curve);
    if (opt.curve_joint < 0 || opt.curve_joint == core::kLeftHandDummy || opt.curve_joint == core::kRightHandDummy)
      throw std::invalid_argument("--with-curve " + a.with_curve +
                                  ": not a standard joint (right_hand, left_foot, head, pelvis, ...)");
    if (opt.key_poses > 1)
      throw core::UsageError("eval", "--with-curve runs one key pose with its curve; it cannot be combined with "
                                     "--key-poses 2");
    if (opt.leave_out.active() || opt.input != engine::EvalInput::kJoints ||
        opt.poses != std::vector<engine::EvalPoses>{engine::EvalPoses::kRandom})
      throw std::invalid_argument(
          "--with-curve runs the in-database test with joints and random poses; it cannot be combined with "
          "--leave-out, --input strokes or --poses characteristic");
  }
  const core::Database db = core::read_database(a.database);
  // The search `query` runs, without an error model (what --calibrate fits reads the
  // spread under kSpreadTemperature).
  engine::SearcherOptions options = searcher_options(a.engine, engine::kSuccessRanks.back());
  options.ann = open_ann(a.engine, a.database, db.snapshots);
  const engine::Collection collection(db, a.database, options, stderr_notes(a.json));
  std::unique_ptr<engine::JointTracks> tracks;
  std::unique_ptr<engine::CurveMatcher> curves;
  if (opt.curve_joint >= 0) {
    tracks = std::make_unique<engine::JointTracks>(engine::build_joint_tracks(db.motion));
    curves = open_curve_matcher(*tracks, a.engine, a.json);
  }
  std::ofstream trace_out, dump_out;
  if (!a.trace.empty()) add_trace_writer(opt, a.trace, db, trace_out);
  if (!a.dump.empty()) add_dump_writer(opt, a.dump, db, dump_out);
  if (a.calibrate && !can_calibrate(opt, options))
    throw std::invalid_argument(
        "--calibrate fits the error estimate on leave-out queries of one cost with consensus re-ranking: give "
        "--leave-out (e.g. each), --cost points or angle, one key pose, and no --consensus 0");
  const EvalOutcome done = run_evaluation(db, collection, tracks.get(), curves.get(), opt,
                                          {a.database, a.with_curve, joined(a.leave_out), a.input, a.calibrate});
  const EvalRun& run = done.run;
  const std::vector<engine::EvalRow>& rows = done.rows;
  if (done.model) {
    const engine::ErrorModel& model = *done.model;
    std::fprintf(stderr,
                 "error model written to %s: %d queries; the estimate came within 5 degrees of the true error for "
                 "%.1f%% of them (median miss %.1f degrees), and ranks them by their true error with Spearman's "
                 "correlation %.3f (5-fold cross-validation)\n",
                 done.model_path.c_str(), model.queries, 100 * model.within_5, model.median_abs, model.rank_correlation);
  }
  if (a.json)
    std::cout << eval_json(run, rows).dump(2) << "\n";
  else
    print_eval_tables(run, rows);
  return 0;
}

}  // namespace

void add_eval_command(CLI::App& app, std::vector<Command>& out) {
  auto ea_ptr = std::make_shared<EvalArgs>();
  EvalArgs& ea = *ea_ptr;
  CLI::App* eval =
      app.add_subcommand("eval",
                         "The method's accuracy test (section 5.2): random poses drawn from random cameras, queried; "
                         "in the database or leaving subjects out, drawn as joints or as strokes");
  eval->add_option("database", ea.database, "Database file written by `index`")->required();
  eval->add_option("--queries", ea.queries, "Queries per row (pose kind, noise level and cost)")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  eval->add_option("--cost", ea.cost, "points, angle, or both side by side")
      ->check(CLI::IsMember({"points", "angle", "both"}))
      ->capture_default_str();
  eval->add_option("--seed", ea.seed, "Random seed: the same seed draws the same queries")->capture_default_str();
  eval->add_flag("--json", ea.json, "Print JSON (every field of every row) instead of tables");
  eval->add_option("--leave-out", ea.leave_out,
                   "Cross-subject test: subjects (e.g. 05,16,118) whose clips are left out of the searched database "
                   "and queried, as random frames; `each`: leave-one-subject-out, each query's own subject")
      ->delimiter(',');
  ea.subject_of_flag = eval->add_option("--subject-of", ea.subject_of,
                                        "Regular expression whose first capture group is a clip name's subject "
                                        "(default: CMU naming, the name up to its first '_': 16_07 is subject 16)");
  eval->add_option("--poses", ea.poses,
                   "random (frames drawn evenly; in the database: snapshots), characteristic (each labelled clip's "
                   "characteristic frames: highest foot of a kick, widest stride of a walk, ...), or both")
      ->delimiter(',')
      ->check(CLI::IsMember({"random", "characteristic"}))
      ->capture_default_str();
  eval->add_option("--input", ea.input,
                   "joints (2D joints, jittered), strokes (six strokes drawn like a person draws, read by the "
                   "stroke extractor; eval/draw_model.h) or image (those strokes drawn in pencil on paper, "
                   "engine/sketch/pencil.h, and read back as `query --image` reads a drawing)")
      ->check(CLI::IsMember({"joints", "strokes", "image"}))
      ->capture_default_str();
  eval->add_option("--distort", ea.distort, "Scale every drawn bone by a random factor within 1 +- this")
      ->check(CLI::Range(0.0, 0.9))
      ->capture_default_str();
  ea.joint_only.push_back(
      eval->add_option("--jitter", ea.jitter,
                       "Joints: jitter levels, one row each; each joint moves this fraction of the figure's height")
          ->delimiter(',')
          ->check(CLI::Range(0.0, 1.0))
          ->capture_default_str());
  ea.joint_only.push_back(eval->add_option("--extremity-jitter", ea.extremity_jitter,
                                           "Joints: jitter of hands and feet (default: as the others)")
                              ->check(CLI::Range(0.0, 1.0)));
  ea.stroke_only.push_back(
      eval->add_option("--wobble", ea.wobble,
                       "Strokes: wobble levels, one row each: a hand's smooth wobble, fractions of the figure's height")
          ->delimiter(',')
          ->check(CLI::Range(0.0, 0.5))
          ->capture_default_str());
  ea.stroke_only.push_back(eval->add_option("--end-error", ea.draw.end_error,
                                            "Strokes: ends overshoot or stop short by up to this share of the end "
                                            "segment")
                               ->check(CLI::Range(0.0, 0.9))
                               ->capture_default_str());
  ea.stroke_only.push_back(eval->add_option("--foreshortening", ea.draw.foreshortening,
                                            "Strokes: share of a foreshortened bone's lost length drawn anyway (0: the "
                                            "exact projection, 1: every bone at full length)")
                               ->check(CLI::Range(0.0, 1.0))
                               ->capture_default_str());
  ea.stroke_only.push_back(eval->add_option("--head-circle", ea.draw.head_circle_share,
                                            "Strokes: share of heads drawn as a circle (the others as an open line)")
                               ->check(CLI::Range(0.0, 1.0))
                               ->capture_default_str());
  ea.stroke_only.push_back(eval->add_option("--inward", ea.draw.inward_share,
                                            "Strokes: share of limbs drawn from the hand or foot towards the body")
                               ->check(CLI::Range(0.0, 1.0))
                               ->capture_default_str());
  ea.stroke_only.push_back(eval->add_flag(
      "--ground", ea.ground,
      "Each query also draws a ground line under the support foot, and the search uses it (engine/rank/ground.h)"));
  ea.stroke_only.push_back(
      eval->add_option("--ground-weight", ea.ground_weight, "Weight of the ground line's term (engine/rank/ground.h)")
          ->check(CLI::Range(0.0, 100.0))
          ->capture_default_str());
  ea.stroke_only.push_back(eval->add_flag("--limbs-from-trunk", ea.draw.limbs_from_trunk,
                                          "Strokes: arms start at the collar and legs at the pelvis (the extractor "
                                          "then reads the collar as the shoulder)"));
  ea.stroke_only.push_back(
      eval->add_option("--drop", ea.drop, "Strokes: parts not drawn, e.g. head,left_arm")->delimiter(','));
  ea.stroke_only.push_back(eval->add_flag("--unnamed", ea.unnamed,
                                          "Strokes: given without their parts, so the stroke reader recognises "
                                          "them from the figure's shape (the sketch pad's \"any order\" mode)"));
  eval->add_option("--with-curve", ea.with_curve,
                   "Also run every row with the queries carrying this joint's true trajectory (e.g. right_hand), "
                   "projected and jittered like the pose, and show both (in-database joints only)");
  eval->add_option("--curve-duration", ea.curve_duration, "Seconds of trajectory drawn, centred on the query's time")
      ->check(CLI::Range(0.1, 10.0))
      ->capture_default_str();
  add_curve_weight_flags(eval, ea.curve_weight, ea.curve_window);
  eval->add_option(
          "--hub-weight", ea.hub_weight,
          "Ranking ablation (engine/rank/hubness.h): subtract this times each snapshot's typical similarity over "
          "reference drawings of the searched clips (> 0 suppresses hubs as CSLS does, < 0 favours typical "
          "poses); 0: off")
      ->check(CLI::Range(-2.0, 2.0))
      ->capture_default_str();
  eval->add_option(
          "--vary-actions", ea.vary_actions,
          "Places 2 to N of a one-pose query's results go, each, to the best of the first 32 clips whose action "
          "(read from its description: engine/rank/action_labels.h) none above it has, so the first results show "
          "the drawing's different actions (engine/rank/consensus.h, action variety); 0: off")
      ->check(CLI::Range(0, engine::kVaryPool))
      ->capture_default_str();
  eval->add_option("--key-poses", ea.key_poses,
                   "Key poses drawn per query: 2 also draws the pose --key-pose-gap seconds later in the same clip, "
                   "from the same camera, and ranks clips by both (Equation 3.5), as an animator who draws a kick's "
                   "chamber and its extension")
      ->check(CLI::Range(1, 2))
      ->capture_default_str();
  eval->add_option("--key-pose-gap", ea.key_pose_gap, "Seconds from the first key pose to the second")
      ->check(CLI::Range(0.05, 5.0))
      ->capture_default_str();
  eval->add_flag("--calibrate", ea.calibrate,
                 "Fit the estimate of a result's pose error on these (leave-out) queries and write it beside the "
                 "database (DATABASE.calibration.json), where query and serve find it");
  eval->add_option("--trace", ea.trace, "Write every query's pose errors, score and consensus risk to this CSV file");
  eval->add_option("--dump", ea.dump,
                   "Write every query's results, their true pose errors and the pose distances between them to "
                   "this JSON-lines file (ranking research)");
  eval->add_option("--hub-references", ea.hub_references, "Reference drawings for --hub-weight")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  add_engine_flags(eval, ea.engine, false, false);
  out.push_back({eval, [ea_ptr] { return run_eval(*ea_ptr); }});
}

}  // namespace s2m::app
