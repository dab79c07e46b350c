#include "app/result_json.h"

#include <cmath>

#include "engine/match/pose_math.h"
#include "engine/rank/action_labels.h"

namespace s2m::app {

namespace {

using nlohmann::json;

// The clip's action (engine/rank/action_labels.h, read from its description), null when none.
json action_json(const core::ClipInfo& clip) {
  const int label = engine::action_label(clip.description);
  return label < 0 ? json(nullptr) : json(engine::action_labels()[static_cast<size_t>(label)]);
}

// Round to 0.1 mm (0.0001 canvas units) so the JSON stays short.
double round4(double x) { return std::round(x * 1e4) / 1e4; }

json points_json(const std::array<glm::vec2, core::kJoints>& p, float y_sign) {
  json out = json::array();
  for (const glm::vec2& x : p) out.push_back({round4(x.x), round4(y_sign * x.y)});
  return out;
}

void add_camera(json& r, float yaw, float pitch, uint8_t labelling) {
  r["yaw"] = engine::yaw_degrees(yaw);
  r["pitch"] = engine::degrees(pitch);
  r["arms_swapped"] = (labelling & 1) != 0;
  r["legs_swapped"] = (labelling & 2) != 0;
}

void add_projection(json& r, const engine::Projection& p) {
  r["joints2d"] = points_json(p.joints, 1.0f);
  r["overlay"] = points_json(p.overlay, -1.0f);  // the canvas's y down
}

json sketch_json(const engine::Sketch2D& sketch) {
  json drawn = json::object();
  for (int j = 0; j < core::kJoints; ++j)
    if (sketch.present[j])
      drawn[std::string(core::kJointName[j])] = {round4(sketch.joints[j].x), round4(-sketch.joints[j].y)};
  return drawn;
}

// With several databases, which one a result comes from (the clip is named K:NAME).
void add_database(json& r, const engine::Collection& collection, int32_t database) {
  if (collection.size() == 1) return;
  r["database"] = collection.name(static_cast<size_t>(database));
  r["database_index"] = database;
}

json pose_json(const engine::Collection& collection, const engine::Query& query, const engine::SearchResult& result,
               size_t p, bool with_projections) {
  json results = json::array();
  const engine::PoseRanking& ranking = result.poses[p];
  for (size_t i = 0; i < ranking.hits.size(); ++i) {
    const engine::SnapshotHit& h = ranking.hits[i];
    const size_t s = static_cast<size_t>(h.snapshot);
    const core::Database& db = collection.database(static_cast<size_t>(h.database));
    const core::ClipInfo& clip = db.motion.clips[static_cast<size_t>(h.clip)];
    json r = {{"rank", i + 1},
              {"clip", collection.clip_name(static_cast<size_t>(h.database), h.clip)},
              {"description", clip.description},
              {"action", action_json(clip)},
              {"snapshot", h.snapshot},
              {"frame", db.snapshots.frame[s]},
              {"time", db.snapshots.time[s]},
              {"score", h.score}};
    // Degrees: the expected disagreement with the other results, and the estimated
    // pose error when the database has an error model (engine/rank/consensus.h).
    if (h.risk_deg >= 0) r["consensus_deg"] = h.risk_deg;
    r["error_estimate_deg"] = h.error_estimate_deg >= 0 ? json(h.error_estimate_deg) : json(nullptr);
    r["promoted"] = h.promoted;  // moved up by action variety to show another action
    add_camera(r, h.yaw, h.pitch, h.labelling);
    add_database(r, collection, h.database);
    if (with_projections) add_projection(r, h.projection);
    results.push_back(std::move(r));
  }
  const engine::Coverage cov = engine::coverage(query.poses[p].skeleton);
  json out = {{"pose", p},
              {"milliseconds", ranking.milliseconds},
              {"figure", {{"drawn", cov.drawn}, {"compared", cov.compared}, {"share", cov.share()}, {"parts", cov.parts}}},
              {"results", results}};
  if (with_projections) {
    out["sketch"] = sketch_json(query.poses[p].skeleton);
    // The part each stroke became, in drawing order: what the reader made of the drawing.
    json strokes = json::array();
    for (const engine::Stroke& s : query.poses[p].strokes)
      strokes.push_back({{"part", engine::to_string(s.part)}, {"given", s.part_given}});
    out["strokes"] = strokes;
  }
  return out;
}

json clip_json(const engine::Collection& collection, const engine::RankedClip& rc, size_t rank, bool any_curve,
               bool with_projections) {
  const engine::ClipMatch& m = rc.match;
  const core::Database& db = collection.database(static_cast<size_t>(rc.database));
  const core::ClipInfo& clip = db.motion.clips[static_cast<size_t>(m.clip)];
  json poses = json::array(), curves = json::array();
  for (size_t j = 0; j < m.poses.size(); ++j) {
    const engine::PoseHit& h = m.poses[j];
    const size_t s = static_cast<size_t>(h.snapshot);
    json x = {{"pose", j},
              {"snapshot", h.snapshot},
              {"frame", db.snapshots.frame[s]},
              {"time", db.snapshots.time[s]},
              {"score", h.score},
              {"time_weight", h.weight}};
    add_camera(x, h.yaw, h.pitch, h.labelling);
    if (with_projections) add_projection(x, rc.projections[j]);
    poses.push_back(std::move(x));
  }
  for (size_t c = 0; c < m.curves.size(); ++c) {
    const engine::CurveHit& h = m.curves[c];
    curves.push_back(
        {{"curve", c}, {"joint", joint_name(h.joint)}, {"score", h.score}, {"start", h.start}, {"end", h.end}});
  }
  json out = {{"rank", rank},
              {"clip", collection.clip_name(static_cast<size_t>(rc.database), m.clip)},
              {"description", clip.description},
              {"action", action_json(clip)},
              {"score", m.score},
              {"pose_score", m.pose_score},
              {"curve_score", any_curve ? json(m.curve_score) : json(nullptr)},
              {"poses", poses},
              {"curves", curves}};
  add_database(out, collection, rc.database);
  return out;
}

json curve_list(const engine::Query& query) {
  json out = json::array();
  for (const engine::Curve& c : query.curves)
    out.push_back({{"kind", engine::to_string(c.kind)},
                   {"joint", joint_name(c.joint)},
                   {"joint_inferred", c.joint_inferred},
                   {"pose", c.pose},
                   {"points", c.points.size()}});
  return out;
}

}  // namespace

std::string joint_name(int j) { return j >= 0 ? std::string(core::kJointName[static_cast<size_t>(j)]) : "-"; }

json search_json(const engine::Collection& collection, const engine::Query& query, const engine::SearchRequest& request,
                 const engine::SearchResult& result, bool with_projections) {
  const engine::Searcher& first = collection.searcher(0);
  json out = {{"backend", first.matcher().name()},
              {"cost", engine::to_string(request.cost.value_or(first.options().cost))}};
  if (collection.size() > 1) {
    out["databases"] = json::array();
    for (size_t k = 0; k < collection.size(); ++k) out["databases"].push_back(collection.name(k));
  }
  if (!request.text.empty()) {
    out["text"] = request.text;
    out["clips_searched"] = result.clips_searched;
    // What each word left, by description and by action label (engine::TextWord).
    out["text_words"] = json::array();
    for (const engine::TextWord& w : result.text_words)
      out["text_words"].push_back({{"word", w.word}, {"described", w.described}, {"labelled", w.labelled}});
  }
  out["poses"] = json::array();
  for (size_t p = 0; p < result.poses.size(); ++p)
    out["poses"].push_back(pose_json(collection, query, result, p, with_projections));
  if (!result.combined) return out;
  out["milliseconds"] = result.milliseconds;
  out["curve_backend"] = result.curve_backend.empty() ? json(nullptr) : json(result.curve_backend);
  out["time_sigma"] = request.time_sigma;
  out["curve_weight"] = request.curve_weight;
  out["curve_window"] = request.curve_window;
  out["curves"] = curve_list(query);
  out["results"] = json::array();
  for (size_t i = 0; i < result.clips.size(); ++i)
    out["results"].push_back(clip_json(collection, result.clips[i], i + 1, !query.curves.empty(), with_projections));
  return out;
}

}  // namespace s2m::app
