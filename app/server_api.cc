#include "app/server_api.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <glm/vec3.hpp>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/pose.h"
#include "core/skeleton.h"
#include "engine/match/pose_math.h"
#include "indexer/name_map.h"

namespace s2m::app {

namespace {

using nlohmann::json;

double round4(double x) { return std::round(x * 1e4) / 1e4; }

// World joint positions of frame `f` of clip `c`.
core::JointPositions pose_at(const core::MotionDb& m, size_t c, int64_t f) {
  const int64_t g = m.clips[c].first_frame + f;
  core::JointPositions out;
  core::forward_kinematics(
      std::span<const glm::vec3, core::kJoints>(m.rest_offsets.data() + c * core::kJoints, core::kJoints),
      std::span<const glm::quat, core::kJoints>(m.rotations.data() + g * core::kJoints, core::kJoints),
      m.root_positions[static_cast<size_t>(g)], out);
  return out;
}

// Optional number field of the request body within [lo, hi].
double body_number(const json& body, const char* key, double fallback, double lo, double hi) {
  if (!body.is_object() || !body.contains(key)) return fallback;
  if (!body[key].is_number() || !(body[key].get<double>() >= lo && body[key].get<double>() <= hi)) {
    char range[64];
    std::snprintf(range, sizeof range, "%g to %g", lo, hi);
    throw core::InputError("query", std::string("\"") + key + "\" must be a number from " + range);
  }
  return body[key].get<double>();
}

// Optional whole-number field of the request body within [lo, hi].
int body_whole_number(const json& body, const char* key, int fallback, int lo, int hi) {
  if (!body.is_object() || !body.contains(key)) return fallback;
  const json& v = body[key];
  if (!v.is_number_integer() || v.get<int64_t>() < lo || v.get<int64_t>() > hi)
    throw core::InputError("query", std::string("\"") + key + "\" must be a whole number from " + std::to_string(lo) +
                                        " to " + std::to_string(hi));
  return static_cast<int>(v.get<int64_t>());
}

// The request's size against the limits, counted on the JSON before anything is
// computed; a body of the wrong shape is left to parse_query to name.
void check_limits(const json& body) {
  if (!body.is_object()) return;
  size_t total = 0;
  auto count = [&](const json& owner, const std::string& where) {
    if (!owner.is_object() || !owner.contains("points") || !owner["points"].is_array()) return;
    const size_t n = owner["points"].size();
    if (n > kMaxStrokePoints)
      throw RequestTooLarge("query", "stroke_points", kMaxStrokePoints,
                            where + ".points has " + std::to_string(n) + " points; the sketch pad takes at most " +
                                std::to_string(kMaxStrokePoints) + " per stroke or curve");
    total += n;
  };
  if (body.contains("poses") && body["poses"].is_array()) {
    const json& poses = body["poses"];
    if (poses.size() > kMaxKeyPoses)
      throw RequestTooLarge("query", "key_poses", kMaxKeyPoses,
                            "\"poses\" has " + std::to_string(poses.size()) +
                                " key poses; the sketch pad takes at most " + std::to_string(kMaxKeyPoses) +
                                " per request");
    for (size_t i = 0; i < poses.size(); ++i) {
      if (!poses[i].is_object() || !poses[i].contains("strokes") || !poses[i]["strokes"].is_array()) continue;
      const json& strokes = poses[i]["strokes"];
      for (size_t k = 0; k < strokes.size(); ++k)
        count(strokes[k], "poses[" + std::to_string(i) + "].strokes[" + std::to_string(k) + "]");
    }
  }
  if (body.contains("curves") && body["curves"].is_array()) {
    const json& curves = body["curves"];
    if (curves.size() > kMaxCurves)
      throw RequestTooLarge("query", "curves", kMaxCurves,
                            "\"curves\" has " + std::to_string(curves.size()) +
                                " curves; the sketch pad takes at most " + std::to_string(kMaxCurves) + " per request");
    for (size_t i = 0; i < curves.size(); ++i) count(curves[i], "curves[" + std::to_string(i) + "]");
  }
  if (total > kMaxPoints)
    throw RequestTooLarge("query", "points", kMaxPoints,
                          "the strokes and curves have " + std::to_string(total) +
                              " points together; the sketch pad takes at most " + std::to_string(kMaxPoints) +
                              " per request");
}

}  // namespace

json database_json(const engine::Collection& collection) {
  const engine::Searcher& first = collection.searcher(0);
  json clips = json::array(), files = json::array();
  std::string joined;
  for (size_t k = 0; k < collection.size(); ++k) {
    const core::Database& db = collection.database(k);
    joined += (k ? " + " : "") + collection.name(k);
    files.push_back(
        {{"name", collection.name(k)}, {"clips", db.motion.clips.size()}, {"snapshots", db.snapshots.size()}});
    for (size_t c = 0; c < db.motion.clips.size(); ++c) {
      const core::ClipInfo& clip = db.motion.clips[c];
      json x = {{"name", collection.clip_name(k, static_cast<int32_t>(c))},
                {"description", clip.description},
                {"duration", clip.duration()},
                {"fps", clip.fps},
                {"frame_count", clip.frame_count},
                {"snapshot_count", clip.snapshot_count}};
      if (collection.size() > 1) x["database_index"] = k;
      clips.push_back(std::move(x));
    }
  }
  json out = {{"database", joined},
              {"api_version", kApiVersion},
              {"generator", collection.database(0).generator},
              {"backend", first.matcher().name()},
              {"cost", engine::to_string(first.options().cost)},
              {"snapshots", collection.snapshot_count()},
              {"max_body_bytes", kMaxBodyBytes},
              {"max_top", engine::SearchRequest::kMaxTop},
              {"limits",
               {{"key_poses", kMaxKeyPoses},
                {"curves", kMaxCurves},
                {"stroke_points", kMaxStrokePoints},
                {"points", kMaxPoints},
                {"text_bytes", engine::SearchRequest::kMaxTextBytes}}},
              // What the engine can match: the page enables its curve tool and second
              // key-pose canvas from these.
              {"features", {{"curves", true}, {"multi_pose", "combined"}}},
              {"clips", clips}};
  if (collection.size() > 1) out["databases"] = files;
  return out;
}

json skeleton_json(const core::Database& db) {
  json joints = json::array();
  // Rest bone vectors averaged over the clips, metres: a typical figure for drawing.
  core::JointPositions rest{};
  const size_t clips = db.motion.clips.size();
  for (size_t c = 0; c < clips; ++c)
    for (int j = 0; j < core::kJoints; ++j) rest[j] += db.motion.rest_offsets[c * core::kJoints + j];
  for (int j = 0; j < core::kJoints; ++j) {
    const glm::vec3 r = clips ? rest[j] / static_cast<float>(clips) : glm::vec3(0.0f);
    joints.push_back({{"name", core::kJointName[j]},
                      {"parent", core::kParent[j]},
                      {"mirror", core::kMirror[j]},
                      {"weight", core::kMatchWeight[j]},
                      {"rest_offset", {round4(r.x), round4(r.y), round4(r.z)}}});
  }
  json bones = json::array();
  for (int b = 0; b < engine::kBones; ++b) bones.push_back({engine::kBoneParent[b], engine::kBoneJoint[b]});
  using namespace core;
  auto names = [](std::initializer_list<int> js) {
    json a = json::array();
    for (int j : js) a.push_back(kJointName[j]);
    return a;
  };
  // The joints each stroke gives (engine/sketch/query.h, section 3.3), in the drawing order.
  json parts = json::array({
      {{"part", "spine"}, {"joints", names({kPelvis, kLowerSpine, kUpperSpine, kCollar})}},
      {{"part", "head"}, {"joints", names({kLowerNeck, kUpperNeck, kHead})}},
      {{"part", "arm"}, {"joints", names({kLeftShoulder, kLeftElbow, kLeftHandDummy, kLeftHand})}},
      {{"part", "arm"}, {"joints", names({kRightShoulder, kRightElbow, kRightHandDummy, kRightHand})}},
      {{"part", "leg"}, {"joints", names({kLeftHip, kLeftKnee, kLeftFoot})}},
      {{"part", "leg"}, {"joints", names({kRightHip, kRightKnee, kRightFoot})}},
  });
  return {{"joints", joints}, {"compared_bones", bones}, {"parts", parts}};
}

json clip_json(const core::Database& db, size_t c) {
  const core::ClipInfo& clip = db.motion.clips[c];
  const double duration = clip.duration();
  const int64_t frames = static_cast<int64_t>(std::floor(duration * kPlaybackFps + 1e-9)) + 1;
  json positions = json::array();
  for (int64_t i = 0; i < frames; ++i) {
    // Positions between the two stored frames around i / 30 s, blended linearly: at
    // 120 fps stored frames are 8 ms apart, too close for slerp to look different.
    const double f = std::min(i / kPlaybackFps * clip.fps, static_cast<double>(clip.frame_count - 1));
    const int64_t f0 = static_cast<int64_t>(std::floor(f));
    const int64_t f1 = std::min<int64_t>(f0 + 1, clip.frame_count - 1);
    const float t = static_cast<float>(f - static_cast<double>(f0));
    const auto a = pose_at(db.motion, c, f0), b = pose_at(db.motion, c, f1);
    json frame = json::array();
    for (int j = 0; j < core::kJoints; ++j) {
      const glm::vec3 p = a[j] + t * (b[j] - a[j]);
      frame.push_back(round4(p.x));
      frame.push_back(round4(p.y));
      frame.push_back(round4(p.z));
    }
    positions.push_back(std::move(frame));
  }
  json snapshots = json::array();
  for (int32_t s = clip.first_snapshot; s < clip.first_snapshot + clip.snapshot_count; ++s)
    snapshots.push_back(db.snapshots.time[static_cast<size_t>(s)]);
  return {{"name", clip.name},
          {"description", clip.description},
          {"fps", kPlaybackFps},
          {"source_fps", clip.fps},
          {"source_frames", clip.frame_count},
          {"duration", duration},
          {"frame_count", frames},
          {"snapshot_times", snapshots},
          {"positions", positions}};
}

json blend_positions_json(const viewer::Animation& anim) {
  json joints = json::array(), parents = json::array();
  for (int j = 0; j < core::kJoints; ++j) {
    joints.push_back(core::kJointName[j]);
    parents.push_back(core::kParent[j]);
  }
  json positions = json::array();
  for (int f = 0; f < anim.frame_count(); ++f) {
    const auto p = anim.positions(f);
    json frame = json::array();
    for (int j = 0; j < core::kJoints; ++j) {
      frame.push_back(round4(p[j].x));
      frame.push_back(round4(p[j].y));
      frame.push_back(round4(p[j].z));
    }
    positions.push_back(std::move(frame));
  }
  return {{"fps", anim.fps},
          {"frame_count", anim.frame_count()},
          {"joints", joints},
          {"parents", parents},
          {"positions", positions}};
}

QueryRequest parse_query_request(const json& body) {
  check_limits(body);
  QueryRequest q;
  using Request = engine::SearchRequest;
  q.request.top = body_whole_number(body, "top", Request::kDefaultTop, 1, Request::kMaxTop);
  if (body.is_object() && body.contains("all_snapshots")) {
    if (!body["all_snapshots"].is_boolean()) throw core::InputError("query", "\"all_snapshots\" must be true or false");
    q.request.all_snapshots = body["all_snapshots"].get<bool>();
  }
  q.query = engine::parse_query(body, "query");
  q.request.time_sigma =
      body_number(body, "time_sigma", q.request.time_sigma, Request::kMinTimeSigma, Request::kMaxTimeSigma);
  q.request.curve_weight = body_number(body, "curve_weight", q.request.curve_weight, 0, 1);
  q.request.curve_window =
      body_number(body, "curve_window", q.request.curve_window, Request::kMinCurveWindow, Request::kMaxCurveWindow);
  if (body.is_object() && body.contains("text")) {
    if (!body["text"].is_string())
      throw core::InputError("query",
                             "\"text\" must be a string: words the clips' names, descriptions or actions "
                             "must contain");
    q.request.text = body["text"].get<std::string>();
  }
  // Places 2 to N go to actions not yet shown (engine/rank/consensus.h, action variety).
  q.request.vary_actions = body_whole_number(body, "vary_actions", 0, 0, engine::kVaryPool);
  q.request.check(q.query, "query");  // the bounds every front end shares
  return q;
}

}  // namespace s2m::app
