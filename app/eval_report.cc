#include "app/eval_report.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "core/error.h"
#include "core/skeleton.h"
#include "engine/rank/action_labels.h"
#include "engine/rank/consensus.h"

namespace s2m::app {

namespace {

using nlohmann::json;

json number_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

json errors_json(const engine::ErrorSummary& e) {
  return {{"median_deg", e.median}, {"share_under_15_deg", e.under_15}, {"share_under_20_deg", e.under_20}};
}

json interval_json(const engine::Interval& i) {
  if (!std::isfinite(i.lo) || !std::isfinite(i.hi)) return nullptr;
  return json::array({i.lo, i.hi});
}

json intervals_json(const engine::RowIntervals& c) {
  return {{"resamples", engine::kBootstrapResamples},
          {"top1_median_deg", interval_json(c.top1_median)},
          {"top1_share_under_15_deg", interval_json(c.top1_under_15)},
          {"top1_share_under_20_deg", interval_json(c.top1_under_20)},
          {"best_of_8_median_deg", interval_json(c.best8_median)},
          {"best_of_8_share_under_20_deg", interval_json(c.best8_under_20)},
          {"top1_over_floor", interval_json(c.top1_ratio)},
          {"best_of_8_over_floor", interval_json(c.best8_ratio)},
          {"action_first", interval_json(c.action_first)},
          {"action_first_4", interval_json(c.action_first4)},
          {"own_clip_first", interval_json(c.own_clip_first)}};
}

json label_json(const engine::LabelScore& l) {
  return {{"queries", l.queries}, {"first", l.top1}, {"first_4", l.top4}, {"chance", l.chance}, {"subjects", l.subjects}};
}

const char* part_names[] = {"spine", "head", "left_arm", "right_arm", "left_leg", "right_leg"};

}  // namespace

json eval_json(const EvalRun& run, const std::vector<engine::EvalRow>& rows) {
  const engine::EvalOptions& o = *run.options;
  json out;
  out["database"] = run.database;
  out["backend"] = run.backend;
  out["snapshots"] = run.snapshots;
  out["clips"] = run.clips;
  out["queries"] = o.queries;
  out["seed"] = o.seed;
  out["extremity_jitter"] = o.extremity_jitter;
  out["distort"] = o.distort;
  out["with_curve"] = run.with_curve.empty() ? json(nullptr) : json(run.with_curve);
  if (!run.curve_backend.empty()) {
    out["curve_backend"] = run.curve_backend;
    out["curve_duration"] = o.curve_duration;
    out["curve_weight"] = o.curve_weight;
    out["curve_window"] = o.curve_window;
  }
  out["protocol"] = o.leave_out.active() ? "leave-out" : "in-database";
  out["leave_out"] = run.leave_out.empty() ? json(nullptr) : json(run.leave_out);
  out["subject_of"] = o.subject_regex.empty() ? json(nullptr) : json(o.subject_regex);
  out["input"] = engine::to_string(o.input);
  out["key_poses"] = o.key_poses;
  out["key_pose_gap"] = o.key_poses > 1 ? json(o.key_pose_gap) : json(nullptr);
  out["poses"] = json::array();
  for (engine::EvalPoses p : o.poses) out["poses"].push_back(engine::to_string(p));
  if (engine::drawn_input(o.input)) {
    json drop = json::array();
    for (size_t p = 0; p < o.draw.drop.size(); ++p)
      if (o.draw.drop[p]) drop.push_back(part_names[p]);
    out["stroke_model"] = {{"wobble", o.wobble},
                           {"end_error", o.draw.end_error},
                           {"foreshortening", o.draw.foreshortening},
                           {"head_circle_share", o.draw.head_circle_share},
                           {"inward_share", o.draw.inward_share},
                           {"limbs_from_trunk", o.draw.limbs_from_trunk},
                           {"unnamed", o.unnamed_strokes || o.input == engine::EvalInput::kImage},
                           {"drop", drop}};
  }
  out["seconds"] = run.seconds;
  out["rows"] = json::array();
  for (const engine::EvalRow& r : rows) {
    json success = nullptr;
    if (r.own_clip_searched) {
      success = json::object();
      for (size_t n = 0; n < engine::kSuccessRanks.size(); ++n)
        success[std::to_string(engine::kSuccessRanks[n])] = r.success[n];
    }
    json per_label = json::object();
    for (size_t l = 0; l < r.per_label.size(); ++l)
      if (r.per_label[l].queries > 0) per_label[engine::action_labels()[l]] = label_json(r.per_label[l]);
    json action = label_json(r.action);
    action["per_label"] = per_label;
    const bool strokes = engine::drawn_input(r.input);
    out["rows"].push_back(
        {{"cost", engine::to_string(r.cost)},
         {"jitter", strokes ? json(nullptr) : json(r.jitter)},
         {"wobble", strokes ? json(r.jitter) : json(nullptr)},
         {"input", engine::to_string(r.input)},
         {"key_poses", r.key_poses},
         {"poses", engine::to_string(r.poses)},
         {"queries", r.queries},
         {"curve",
          r.curve_joint >= 0 ? json(std::string(core::kJointName[static_cast<size_t>(r.curve_joint)])) : json(nullptr)},
         {"share_with_curve", r.curve_share},
         {"success", success},
         {"median_pose_error_deg", r.median_pose_error},
         {"share_pose_error_under_15_deg", r.share_under_15},
         {"top1", errors_json(r.top1)},
         {"best_of_8", errors_json(r.best8)},
         {"floor", errors_json(r.floor)},
         {"top1_over_floor", number_or_null(r.top1_ratio)},
         {"best_of_8_over_floor", number_or_null(r.best8_ratio)},
         {"action", action},
         {"unreadable", r.unreadable},
         {"intervals_95", intervals_json(r.ci)}});
  }
  return out;
}

namespace {

// The columns that say which row it is; `curves`: with the curve column (--with-curve).
constexpr int kKeyWidth = 39, kCurveWidth = 12;

void row_key(const engine::EvalRow& r, bool curves) {
  std::printf("  %-14s %-7s %6.3f  %-6s", engine::to_string(r.poses), engine::to_string(r.input), r.jitter,
              engine::to_string(r.cost));
  if (curves)
    std::printf(" %-11s",
                r.curve_joint >= 0 ? std::string(core::kJointName[static_cast<size_t>(r.curve_joint)]).c_str() : "-");
}

void key_header(bool curves) {
  std::printf("  %-14s %-7s %6s  %-6s", "poses", "input", "noise", "cost");
  if (curves) std::printf(" %-11s", "curve");
}

std::string ratio(double x) {
  char b[32];
  std::snprintf(b, sizeof b, std::isfinite(x) ? "%.2fx" : "-", x);
  return b;
}

// An interval as "lo-hi" with `format` for each end (scaled by `scale`), "-" when it is NaN.
std::string span(const engine::Interval& i, const char* format, double scale = 1) {
  if (!std::isfinite(i.lo) || !std::isfinite(i.hi)) return "-";
  char lo[32], hi[32];
  std::snprintf(lo, sizeof lo, format, scale * i.lo);
  std::snprintf(hi, sizeof hi, format, scale * i.hi);
  return std::string(lo) + "-" + hi;
}

}  // namespace

void print_eval_tables(const EvalRun& run, const std::vector<engine::EvalRow>& rows) {
  const engine::EvalOptions& o = *run.options;
  const bool curves = !run.curve_backend.empty();
  std::printf("eval of %s: %zu snapshots of %zu clips, %d queries per row, seed %llu, %s backend\n",
              run.database.c_str(), run.snapshots, run.clips, o.queries, static_cast<unsigned long long>(o.seed),
              run.backend.c_str());
  if (o.key_poses > 1)
    std::printf("two key poses a query, %.2f s apart in the same clip, clips ranked by both (Equation 3.5); the "
                "measures read each clip's match of the first\n",
                o.key_pose_gap);
  if (o.leave_out.active())
    std::printf(
        "protocol: leave-out (%s): the searched database leaves out %s clips; queries are frames of "
        "those clips%s\n",
        run.leave_out.c_str(), o.leave_out.each ? "the query's own subject's" : "the listed subjects'",
        o.subject_regex.empty() ? "" : (", subject = first group of " + o.subject_regex).c_str());
  else
    std::printf("protocol: in-database: random snapshots (characteristic poses: frames) of the searched database\n");
  std::printf("cameras: yaw 0-360, pitch 0-45 degrees; ");
  if (engine::drawn_input(o.input))
    std::printf(
        "strokes (eval/draw_model.h): noise = wobble, ends +-%.0f%%, foreshortening %.2f, head a circle "
        "%.0f%%, limbs drawn inward %.0f%%%s%s",
        100 * o.draw.end_error, o.draw.foreshortening, 100 * o.draw.head_circle_share, 100 * o.draw.inward_share,
        o.draw.limbs_from_trunk ? ", limbs from the trunk" : "",
        o.unnamed_strokes ? ", given without their parts (read_parts recognises them)"
        : o.input == engine::EvalInput::kImage
            ? ", drawn in pencil on paper and read back as query --image reads it (engine/sketch/pencil.h)"
            : "");
  else
    std::printf("joints: noise = jitter");
  for (size_t p = 0; p < o.draw.drop.size(); ++p)
    if (o.draw.drop[p] && engine::drawn_input(o.input)) std::printf(", no %s", part_names[p]);
  if (o.extremity_jitter >= 0) std::printf(", hands and feet %.3f", o.extremity_jitter);
  if (o.distort > 0) std::printf(", bones scaled by up to +-%.0f%%", o.distort * 100);
  if (!run.curve_backend.empty())
    std::printf(
        "\ncurve rows: %s's trajectory over %.2f s around the query time, jittered alike at knots every %.2f s; "
        "final = (1 - %.2f) pose + %.2f curve; curves sought +-%.2f s around each clip's match, on %s",
        run.with_curve.c_str(), o.curve_duration, engine::kCurveKnotSeconds, o.curve_weight, o.curve_weight,
        o.curve_window, run.curve_backend.c_str());
  std::printf(
      "\n\npose error, degrees: the top result, the best of the first %d, and the floor (the best snapshot "
      "of the searched database)\n",
      engine::kBestOf);
  key_header(curves);
  std::printf("  %7s  %6s %6s %6s  %6s %6s %6s  %6s %6s %6s  %7s %7s\n", "queries", "top-1", "<15", "<20", "best-8",
              "<15", "<20", "floor", "<15", "<20", "1/floor", "8/floor");
  for (const engine::EvalRow& r : rows) {
    row_key(r, curves);
    std::printf("  %7d  %6.1f %5.1f%% %5.1f%%  %6.1f %5.1f%% %5.1f%%  %6.1f %5.1f%% %5.1f%%  %7s %7s\n", r.queries,
                r.top1.median, 100 * r.top1.under_15, 100 * r.top1.under_20, r.best8.median, 100 * r.best8.under_15,
                100 * r.best8.under_20, r.floor.median, 100 * r.floor.under_15, 100 * r.floor.under_20,
                ratio(r.top1_ratio).c_str(), ratio(r.best8_ratio).c_str());
  }
  std::printf(
      "\n95%% intervals of those figures (bootstrap: %d resamples of each row's queries; compare settings "
      "on one seed)\n",
      engine::kBootstrapResamples);
  key_header(curves);
  std::printf("  %11s  %13s  %13s  %11s  %13s  %11s  %11s\n", "top-1", "<15", "<20", "best-8", "<20", "1/floor",
              "8/floor");
  for (const engine::EvalRow& r : rows) {
    row_key(r, curves);
    std::printf("  %11s  %13s  %13s  %11s  %13s  %11s  %11s\n", span(r.ci.top1_median, "%.1f").c_str(),
                span(r.ci.top1_under_15, "%.1f%%", 100).c_str(), span(r.ci.top1_under_20, "%.1f%%", 100).c_str(),
                span(r.ci.best8_median, "%.1f").c_str(), span(r.ci.best8_under_20, "%.1f%%", 100).c_str(),
                span(r.ci.top1_ratio, "%.2f").c_str(), span(r.ci.best8_ratio, "%.2f").c_str());
  }
  bool any_success = false;
  for (const engine::EvalRow& r : rows) any_success |= r.own_clip_searched;
  if (any_success) {
    std::printf("\nown clip among the first n clips\n");
    key_header(curves);
    for (int n : engine::kSuccessRanks) std::printf("  top-%-3d", n);
    std::printf("  %13s\n", "top-1 95%");
    for (const engine::EvalRow& r : rows) {
      if (!r.own_clip_searched) continue;
      row_key(r, curves);
      for (double s : r.success) std::printf("  %5.1f%% ", 100 * s);
      std::printf("  %13s\n", span(r.ci.own_clip_first, "%.1f%%", 100).c_str());
    }
  }
  bool any_label = false;
  for (const engine::EvalRow& r : rows) any_label |= r.action.queries > 0;
  if (any_label) {
    std::printf(
        "\naction retrieval (engine/rank/action_labels.h): queries of labelled clips whose first result / any "
        "of the first %d has their label; chance: share of the searched clips with it\n",
        engine::kActionRanks);
    key_header(curves);
    std::printf("  %8s  %6s %7s %7s  %13s  %s\n", "labelled", "first", "first-4", "chance", "first-4 95%",
                "subjects with the label");
    for (const engine::EvalRow& r : rows) {
      if (r.action.queries == 0) continue;
      row_key(r, curves);
      std::printf("  %8d  %5.1f%%  %5.1f%%  %5.1f%%  %13s\n", r.action.queries, 100 * r.action.top1,
                  100 * r.action.top4, 100 * r.action.chance, span(r.ci.action_first4, "%.1f%%", 100).c_str());
      for (size_t l = 0; l < r.per_label.size(); ++l) {
        const engine::LabelScore& s = r.per_label[l];
        if (s.queries == 0) continue;
        std::printf("      %-*s  %8d  %5.1f%%  %5.1f%%  %5.1f%%  %13s  %d\n", kKeyWidth - 4 + (curves ? kCurveWidth : 0),
                    engine::action_labels()[l].c_str(), s.queries, 100 * s.top1, 100 * s.top4, 100 * s.chance, "",
                    s.subjects);
      }
    }
  }
  int unreadable = 0;
  for (const engine::EvalRow& r : rows) unreadable += r.unreadable;
  if (unreadable > 0)
    std::printf("\n%d queries the extractor could not read (counted as 180 degrees and no label match)\n", unreadable);
  for (const engine::EvalRow& r : rows)
    if (r.curve_joint >= 0)
      std::printf(
          "noise %.3f, %s: %.1f%% of the queries carried a curve (the others' %s moved less than %.0f%% of "
          "the figure's height on screen, and are ranked by the pose alone)\n",
          r.jitter, engine::to_string(r.cost), 100 * r.curve_share, run.with_curve.c_str(),
          100 * engine::kCurveMinPath);
  std::printf("%.1f s\n", run.seconds);
}

void add_trace_writer(engine::EvalOptions& opt, const std::string& path, const core::Database& db, std::ofstream& out) {
  out.open(path);
  if (!out) throw core::InputError(path, "cannot write the trace");
  out << "row,query,clip,frame,readable,top1_deg,best8_deg,floor_deg,score,risk_deg,spread_deg\n";
  auto previous = opt.trace;
  opt.trace = [&out, &db, previous](const engine::EvalTrace& t) {
    if (previous) previous(t);
    out << t.row << ',' << t.query << ',' << db.motion.clips[static_cast<size_t>(t.clip)].name << ',' << t.frame << ','
        << t.readable << ',' << t.top1 << ',' << t.best8 << ',' << t.floor << ',' << t.score << ',' << t.risk << ','
        << t.spread << '\n';
  };
}

void add_dump_writer(engine::EvalOptions& opt, const std::string& path, const core::Database& db, std::ofstream& out) {
  out.open(path);
  if (!out) throw core::InputError(path, "cannot write the dump");
  const nlohmann::json labels = engine::clip_action_labels(db.motion);
  out << nlohmann::json{{"labels", labels}, {"names", engine::action_labels()}}.dump() << '\n';
  auto previous = opt.trace;
  opt.trace = [&out, &db, previous](const engine::EvalTrace& t) {
    if (previous) previous(t);
    nlohmann::json j = {{"row", t.row},     {"query", t.query}, {"clip", t.clip},
                        {"frame", t.frame}, {"floor", t.floor}, {"readable", t.readable}};
    std::vector<int32_t> snaps;
    for (int32_t s : t.results)
      if (s >= 0) snaps.push_back(s);
    nlohmann::json res = nlohmann::json::array(), dist = nlohmann::json::array();
    for (size_t k = 0; k < snaps.size(); ++k) {
      const double err = engine::pose_error(*t.truth, db.snapshots.joints(static_cast<size_t>(snaps[k])));
      res.push_back({snaps[k], db.snapshots.clip[static_cast<size_t>(snaps[k])], t.scores[k], err});
      for (size_t m = k + 1; m < snaps.size(); ++m)
        dist.push_back(engine::pose_distance(db.snapshots, snaps[k], snaps[m]));
    }
    j["results"] = res;
    j["dist"] = dist;
    out << j.dump() << '\n';
  };
}

EvalOutcome run_evaluation(const core::Database& db, const engine::Collection& collection,
                           const engine::JointTracks* tracks, const engine::CurveMatcher* curves,
                           engine::EvalOptions& opt, const EvalRunSpec& spec) {
  std::vector<engine::CalibrationSample> calibration;
  if (spec.calibrate) {
    auto previous = opt.trace;
    opt.trace = [&calibration, previous](const engine::EvalTrace& t) {
      if (previous) previous(t);
      if (t.readable && t.spread >= 0) calibration.push_back({t.spread, t.score, t.top1});
    };
  }
  EvalOutcome out;
  const auto start = std::chrono::steady_clock::now();
  out.rows = tracks && curves ? engine::evaluate(collection, *tracks, *curves, opt) : engine::evaluate(collection, opt);
  EvalRun& run = out.run;
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.database = spec.database;
  run.backend = collection.searcher(0).matcher().name();
  run.curve_backend = curves ? curves->name() : "";
  run.snapshots = db.snapshots.size();
  run.clips = db.motion.clips.size();
  run.options = &opt;
  run.with_curve = opt.curve_joint >= 0 ? spec.with_curve : "";
  run.leave_out = spec.leave_out;
  if (spec.calibrate) {
    engine::ErrorModel model = engine::fit_error_model(calibration);
    model.database_id = engine::database_fingerprint(db.snapshots);
    model.fitted_on = "eval --leave-out " + run.leave_out + " --input " + spec.input + " --seed " +
                      std::to_string(opt.seed) + ": " + std::to_string(calibration.size()) + " queries";
    out.model_path = engine::calibration_path(spec.database);
    engine::write_error_model(out.model_path, model);
    out.model = model;
  }
  return out;
}

}  // namespace s2m::app
