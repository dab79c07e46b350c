// sketch2mocap.evaluate: the accuracy test as `eval --json` runs it (app/eval_command.cc),
// its flags as keywords (python/sketch2mocap/__init__.py), the same JSON (app/eval_report.h)
// as a dict. The options are built here as eval_command.cc builds them from the flags.

#include <algorithm>
#include <chrono>
#include <fstream>
#include <memory>

#include "app/eval_report.h"
#include "binding.h"
#include "core/error.h"
#include "engine/match/curve.h"
#include "engine/match/curve_matcher.h"
#include "engine/rank/consensus.h"
#include "engine/sketch/image_library.h"
#include "eval/eval.h"

namespace s2m::python {

namespace {

// The value of an optional keyword (None: not given, the default kept), checked within
// [lo, hi]; `given` collects the names of those given.
template <typename T>
void maybe(const py::dict& s, const char* key, T& out, double lo, double hi, std::vector<std::string>& given) {
  const py::object v = s[py::str(key)];
  if (v.is_none()) return;
  out = v.cast<T>();
  check_range(key, static_cast<double>(out), lo, hi);
  given.emplace_back(key);
}

void maybe_list(const py::dict& s, const char* key, std::vector<double>& out, double lo, double hi,
                std::vector<std::string>& given) {
  const py::object v = s[py::str(key)];
  if (v.is_none()) return;
  out = py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v) ? std::vector<double>{v.cast<double>()}
                                                                     : v.cast<std::vector<double>>();
  if (out.empty()) throw core::UsageError(key, "give at least one level");
  for (double x : out) check_range(key, x, lo, hi);
  given.emplace_back(key);
}

bool flag(const py::dict& s, const char* key, std::vector<std::string>& given) {
  const bool on = setting<bool>(s, key);
  if (on) given.emplace_back(key);
  return on;
}

std::vector<std::string> words(const py::object& v) {
  // "05,16" or ["05", "16"], as the flags' comma lists.
  std::vector<std::string> out;
  if (v.is_none()) return out;
  if (py::isinstance<py::str>(v)) {
    std::string s = v.cast<std::string>(), w;
    for (char c : s + ",") {
      if (c == ',') {
        if (!w.empty()) out.push_back(w);
        w.clear();
      } else {
        w += c;
      }
    }
    return out;
  }
  for (const py::handle x : v) out.push_back(py::str(x).cast<std::string>());
  return out;
}

std::string joined(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& x : v) out += (out.empty() ? "" : ",") + x;
  return out;
}

struct Settings {
  engine::EvalOptions opt;
  std::string cost, input, with_curve, trace, dump;
  std::vector<std::string> leave_out;
  bool calibrate = false;
};

Settings read_settings(const py::dict& s) {
  Settings out;
  engine::EvalOptions& opt = out.opt;
  std::vector<std::string> joint_only, stroke_only, other;
  opt.queries = setting<int>(s, "queries");
  check_range("queries", opt.queries, 1, 1000000);
  out.cost = setting<std::string>(s, "cost");
  if (out.cost == "points")
    opt.costs = {engine::Cost::kPoints};
  else if (out.cost == "angle")
    opt.costs = {engine::Cost::kAngle};
  else if (out.cost != "both")
    throw core::UsageError("cost", "must be \"points\", \"angle\" or \"both\", not \"" + out.cost + "\"");
  opt.seed = setting<uint64_t>(s, "seed");
  out.input = setting<std::string>(s, "input");
  if (out.input != "joints" && out.input != "strokes" && out.input != "image")
    throw core::UsageError("input", "must be \"joints\", \"strokes\" or \"image\", not \"" + out.input + "\"");
  opt.input = out.input == "strokes" ? engine::EvalInput::kStrokes
              : out.input == "image" ? engine::EvalInput::kImage
                                     : engine::EvalInput::kJoints;
  // The ranges of eval's flags; joint-only and stroke-only keywords refused with the other input.
  maybe_list(s, "jitter", opt.jitter, 0, 1, joint_only);
  maybe(s, "extremity_jitter", opt.extremity_jitter, 0, 1, joint_only);
  maybe(s, "distort", opt.distort, 0, 0.9, other);
  maybe_list(s, "wobble", opt.wobble, 0, 0.5, stroke_only);
  maybe(s, "end_error", opt.draw.end_error, 0, 0.9, stroke_only);
  maybe(s, "foreshortening", opt.draw.foreshortening, 0, 1, stroke_only);
  maybe(s, "head_circle", opt.draw.head_circle_share, 0, 1, stroke_only);
  maybe(s, "inward", opt.draw.inward_share, 0, 1, stroke_only);
  opt.ground = flag(s, "ground", stroke_only);
  maybe(s, "ground_weight", opt.ground_weight, 0, 100, stroke_only);
  opt.draw.limbs_from_trunk = flag(s, "limbs_from_trunk", stroke_only);
  opt.unnamed_strokes = flag(s, "unnamed", stroke_only);
  const std::vector<std::string> drop = words(s["drop"]);
  if (!drop.empty()) stroke_only.emplace_back("drop");
  const auto& refused = engine::drawn_input(opt.input) ? joint_only : stroke_only;
  if (!refused.empty())
    throw core::UsageError(
        refused[0],
        "applies to input=\"" + std::string(engine::drawn_input(opt.input) ? "joints" : "strokes or image") + "\"");
  if (opt.unnamed_strokes && opt.input != engine::EvalInput::kStrokes)
    throw core::UsageError("unnamed", "applies to input=\"strokes\" (an image's strokes are always unnamed)");
  for (const std::string& name : drop) {
    const std::optional<engine::Part> p = engine::parse_part(name);
    if (!p) throw core::UsageError("drop", name + ": not a part (head, left_arm, right_arm, left_leg, right_leg)");
    if (*p == engine::Part::kSpine)
      throw core::UsageError("drop", "spine: the spine is always drawn (the stroke extractor needs it)");
    opt.draw.drop[static_cast<size_t>(*p)] = true;
  }
  opt.poses.clear();
  for (const std::string& p : words(s["poses"])) {
    if (p != "random" && p != "characteristic")
      throw core::UsageError("poses", "must be \"random\", \"characteristic\" or both, not \"" + p + "\"");
    const engine::EvalPoses kind =
        p == "characteristic" ? engine::EvalPoses::kCharacteristic : engine::EvalPoses::kRandom;
    if (std::find(opt.poses.begin(), opt.poses.end(), kind) == opt.poses.end()) opt.poses.push_back(kind);
  }
  if (opt.poses.empty()) throw core::UsageError("poses", "give \"random\", \"characteristic\" or both");
  out.leave_out = words(s["leave_out"]);
  for (const std::string& x : out.leave_out) {
    if (x == "each" && out.leave_out.size() > 1)
      throw core::UsageError("leave_out", "\"each\" stands alone (leave-one-subject-out); or list subjects: 05,16");
    if (x == "each")
      opt.leave_out.each = true;
    else
      opt.leave_out.subjects.push_back(x);
  }
  if (const py::object r = s["subject_of"]; !r.is_none()) {
    if (!opt.leave_out.active())
      throw core::UsageError("subject_of", "names the subjects leave_out leaves out; give leave_out too");
    opt.subject_regex = r.cast<std::string>();
  }
  maybe(s, "hub_weight", opt.hub_weight, -2, 2, other);
  maybe(s, "hub_references", opt.hub.references, 1, 100000, other);
  opt.vary_actions = setting<int>(s, "vary_actions");
  check_range("vary_actions", opt.vary_actions, 0, engine::kVaryPool);
  maybe(s, "curve_duration", opt.curve_duration, 0.1, 10, other);
  maybe(s, "curve_weight", opt.curve_weight, 0, 1, other);
  maybe(s, "curve_window", opt.curve_window, 0.1, 5, other);
  opt.key_poses = setting<int>(s, "key_poses");
  check_range("key_poses", opt.key_poses, 1, 2);
  maybe(s, "key_pose_gap", opt.key_pose_gap, 0.05, 5, other);
  if (const py::object c = s["with_curve"]; !c.is_none()) {
    out.with_curve = c.cast<std::string>();
    opt.curve_joint = core::joint_from_name(out.with_curve);
    if (opt.curve_joint < 0 || opt.curve_joint == core::kLeftHandDummy || opt.curve_joint == core::kRightHandDummy)
      throw core::UsageError("with_curve",
                             out.with_curve + ": not a standard joint (right_hand, left_foot, head, ...)");
    if (opt.key_poses > 1)
      throw core::UsageError("with_curve", "runs one key pose with its curve; it cannot be combined with key_poses=2");
    if (opt.leave_out.active() || opt.input != engine::EvalInput::kJoints ||
        opt.poses != std::vector<engine::EvalPoses>{engine::EvalPoses::kRandom})
      throw core::UsageError("with_curve",
                             "runs the in-database test with joints and random poses; it cannot be combined with "
                             "leave_out, input=\"strokes\" or poses=\"characteristic\"");
  }
  out.calibrate = setting<bool>(s, "calibrate");
  if (const py::object t = s["trace"]; !t.is_none()) out.trace = py::str(t).cast<std::string>();
  if (const py::object t = s["dump"]; !t.is_none()) out.dump = py::str(t).cast<std::string>();
  return out;
}

py::object evaluate(const DatabasePtr& d, const py::dict& s) {
  Settings st = read_settings(s);
  engine::EvalOptions& opt = st.opt;
  const app::EngineArgs e = engine_args(s, false);
  if (opt.input == engine::EvalInput::kImage) {
    share_symbols();  // libs2m_image.so resolves core and engine against this module
    opt.read_drawing = engine::image_functions().read_pencil_drawing;
  }
  const core::Database& db = d->db;
  nlohmann::json out;
  {
    py::gil_scoped_release release;
    // The search `query` runs, without an error model, as eval builds it.
    engine::SearcherOptions options = app::searcher_options(e, engine::kSuccessRanks.back());
    options.ann = app::open_ann(e, d->path, db.snapshots);
    const engine::Collection collection(db, d->path, options, [](const std::string&) {});
    std::unique_ptr<engine::JointTracks> tracks;
    std::unique_ptr<engine::CurveMatcher> curves;
    if (opt.curve_joint >= 0) {
      tracks = std::make_unique<engine::JointTracks>(engine::build_joint_tracks(db.motion));
      curves = app::open_curve_matcher(*tracks, e, true);
    }
    std::ofstream trace_out, dump_out;
    if (!st.trace.empty()) app::add_trace_writer(opt, st.trace, db, trace_out);
    if (!st.dump.empty()) app::add_dump_writer(opt, st.dump, db, dump_out);
    if (st.calibrate && !app::can_calibrate(opt, options))
      throw core::UsageError("calibrate",
                             "fits the error estimate on leave-out queries of one cost with consensus re-ranking: "
                             "give leave_out (e.g. \"each\"), cost \"points\" or \"angle\", one key pose, and "
                             "consensus above 1");
    const app::EvalOutcome done = app::run_evaluation(db, collection, tracks.get(), curves.get(), opt,
                                                      {d->path, st.with_curve, joined(st.leave_out), st.input,
                                                       st.calibrate});
    if (done.model) d->forget_searches();  // the next search reads the new error model
    const app::EvalRun& run = done.run;
    const std::vector<engine::EvalRow>& rows = done.rows;
    out = app::eval_json(run, rows);
    d->db.check_file();
  }
  return to_python(out);
}

}  // namespace

void register_evaluate(py::module_& m) { m.def("_evaluate", &evaluate, py::arg("db"), py::arg("settings")); }

}  // namespace s2m::python
