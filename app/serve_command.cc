// `serve`: the sketch pad. One process keeps the database loaded and the matcher warm
// and answers the page (web/, embedded in the binary) over HTTP on loopback:
//   GET  /                  the page (index.html, app.js, style.css)
//   POST /api/query         sketch JSON as for `query` -> ranked results per key pose, and
//                           one combined ranking for several key poses or curves
//   GET  /api/clip?name=N   a clip's frames as standard-skeleton joint positions, 30 fps
//   POST /api/blend         a timeline of clip ranges -> the merged animation as BVH
//   GET  /api/database      the clips
//   GET  /api/skeleton      the standard skeleton
// Every answer of the API is JSON except the BVH; errors are {"error": "..."} with a
// 4xx status. One line per request goes to stderr; SIGINT or SIGTERM stops listening and
// exits 0. The README documents the fields.

#include <httplib.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <pthread.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "app/commands.h"
#include "app/matching.h"
#include "app/web_resources.h"
#include "core/database.h"
#include "core/error.h"
#include "core/pose.h"
#include "core/skeleton.h"
#include "engine/combine.h"
#include "engine/curve.h"
#include "engine/curve_matcher.h"
#include "engine/matcher.h"
#include "engine/pose_math.h"
#include "engine/query.h"
#include "viewer/blend.h"
#include "viewer/bvh_export.h"
#include "viewer/timeline.h"

namespace s2m::app {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Limits, in the user's terms.
constexpr size_t kMaxBodyBytes = 1 << 20;  // 1 MiB: a sketch of a few thousand points is ~100 KiB
constexpr int kMaxTop = 100;               // results per key pose
constexpr double kPlaybackFps = 30.0;      // /api/clip frames per second
constexpr double kMaxBlendSeconds = 600;   // a blend's output, so a far "at" cannot fill the memory
constexpr size_t kMaxBlendRanges = 200;
constexpr double kDefaultTransition = 0.4;  // seconds of overlap for ranges without "at"

struct ServeArgs {
  std::string database;
  std::string host = "127.0.0.1";
  int port = 8080;
  int threads = 16;
  std::string web_dir;
  EngineArgs engine;
};

// A 4xx answer: the handler throws, the dispatcher writes {"error": message}.
struct HttpError : std::runtime_error {
  int status;
  HttpError(int s, const std::string& message) : std::runtime_error(message), status(s) {}
};

void send_json(httplib::Response& res, const json& j, int status = 200) {
  res.status = status;
  res.set_content(j.dump(), "application/json");
}

json parse_body(const httplib::Request& req) {
  if (req.body.empty()) throw HttpError(400, "the request has no body; send JSON");
  try {
    return json::parse(req.body);
  } catch (const json::parse_error& e) {
    throw HttpError(400, std::string("the request body is not valid JSON: ") + e.what());
  }
}

// Round to 0.1 mm (0.0001 canvas units) so the JSON stays short.
double round4(double x) { return std::round(x * 1e4) / 1e4; }

std::string content_type(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".ico") return "image/x-icon";
  return "application/octet-stream";
}

class SketchPadServer {
 public:
  explicit SketchPadServer(const ServeArgs& a)
      : args_(a), db_(core::read_database(a.database)), options_(match_options(a.engine, false)) {
    matcher_ = open_matcher(db_, a.engine, false, kMaxTop);
    for (size_t c = 0; c < db_.motion.clips.size(); ++c) clip_index_[db_.motion.clips[c].name] = c;
    if (!a.web_dir.empty()) {
      std::error_code ec;
      web_root_ = fs::canonical(a.web_dir, ec);
      if (ec || !fs::is_directory(web_root_)) throw core::InputError(a.web_dir, "--web: not a folder");
    }
    for (const EmbeddedFile& f : web_resources()) embedded_[std::string(f.path)] = &f;
    database_json_ = make_database_json().dump();
    skeleton_json_ = make_skeleton_json().dump();
  }

  const core::Database& db() const { return db_; }
  const engine::Matcher& matcher() const { return *matcher_; }

  void install(httplib::Server& svr) {
    svr.Post("/api/query", guarded([this](const auto& q, auto& r) { query(q, r); }));
    svr.Post("/api/blend", guarded([this](const auto& q, auto& r) { blend(q, r); }));
    svr.Get("/api/clip", guarded([this](const auto& q, auto& r) { clip(q, r); }));
    svr.Get("/api/database",
            guarded([this](const auto&, auto& r) { r.set_content(database_json_, "application/json"); }));
    svr.Get("/api/skeleton",
            guarded([this](const auto&, auto& r) { r.set_content(skeleton_json_, "application/json"); }));
    for (const char* path : {"/api/query", "/api/blend"})
      svr.Get(path, guarded([](const auto&, auto&) -> void { throw HttpError(405, "use POST with a JSON body"); }));
    svr.Get("/api/.*", guarded([](const auto& q, auto&) -> void {
              throw HttpError(
                  404, "no such API endpoint: " + q.path + " (query, clip, blend, database, skeleton: see the README)");
            }));
    svr.Get("/.*", guarded([this](const auto& q, auto& r) { page(q, r); }));
  }

 private:
  // Turns HttpError and bad input into a 4xx JSON answer; anything else is our bug: 500.
  template <class F>
  static httplib::Server::Handler guarded(F f) {
    return [f](const httplib::Request& req, httplib::Response& res) {
      try {
        f(req, res);
      } catch (const HttpError& e) {
        send_json(res, {{"error", e.what()}}, e.status);
      } catch (const core::InputError& e) {
        send_json(res, {{"error", e.what()}}, 400);
      } catch (const std::exception& e) {
        send_json(res, {{"error", std::string("internal error: ") + e.what()}}, 500);
      }
    };
  }

  // ---- /api/query ----------------------------------------------------------------

  // Optional number field of the request body within [lo, hi].
  static double body_number(const json& body, const char* key, double fallback, double lo, double hi) {
    if (!body.is_object() || !body.contains(key)) return fallback;
    if (!body[key].is_number() || !(body[key].get<double>() >= lo && body[key].get<double>() <= hi)) {
      char range[64];
      std::snprintf(range, sizeof range, "%g to %g", lo, hi);
      throw HttpError(400, std::string("\"") + key + "\" must be a number from " + range);
    }
    return body[key].get<double>();
  }

  void query(const httplib::Request& req, httplib::Response& res) {
    const json body = parse_body(req);
    if (body.is_object() && body.contains("top") && !body["top"].is_number_integer())
      throw HttpError(400, "\"top\" must be a whole number from 1 to " + std::to_string(kMaxTop));
    const int top = static_cast<int>(body_number(body, "top", 10, 1, kMaxTop));
    bool all_snapshots = false;
    if (body.is_object() && body.contains("all_snapshots")) {
      if (!body["all_snapshots"].is_boolean()) throw HttpError(400, "\"all_snapshots\" must be true or false");
      all_snapshots = body["all_snapshots"].get<bool>();
    }
    const engine::Query q = engine::parse_query(body, "query");
    const bool combined = q.poses.size() > 1 || !q.curves.empty();
    if (combined && all_snapshots)
      throw HttpError(400, "\"all_snapshots\" lists one key pose's snapshots; this query has several poses or curves");
    engine::MatchOptions opt = options_;
    opt.per_clip = !all_snapshots;
    engine::SearchOptions so;
    so.match = opt;
    so.time_sigma = body_number(body, "time_sigma", so.time_sigma, 0.01, 60);
    so.curve_weight = body_number(body, "curve_weight", so.curve_weight, 0, 1);
    so.curve_window = body_number(body, "curve_window", so.curve_window, 0.1, 5);
    const bool any_curve = !q.curves.empty();
    bool any_trajectory = false;
    for (const engine::Curve& c : q.curves) any_trajectory |= c.kind == engine::CurveKind::kTrajectory;
    json answer = {{"backend", matcher_->name()}, {"cost", engine::to_string(opt.cost)}};
    {
      // Each match already uses every core (CPU) or the one queue (Vulkan): running them
      // one at a time costs no throughput and keeps each answer's latency short.
      std::lock_guard<std::mutex> lock(match_mutex_);
      if (any_curve) open_curves(any_trajectory);
      answer["poses"] = match_poses(db_, *matcher_, q, opt, top);
      if (combined) {
        const auto start = std::chrono::steady_clock::now();
        const auto ranked =
            engine::search_clips(db_, *matcher_, tracks_.get(), any_trajectory ? curves_.get() : nullptr, q, so);
        answer["milliseconds"] =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
        answer["results"] = combined_results(db_, ranked, any_curve, top);
        answer["curves"] = curve_list(q);
        answer["curve_backend"] = any_trajectory ? json(curves_->name()) : json(nullptr);
        answer["time_sigma"] = so.time_sigma;
        answer["curve_weight"] = so.curve_weight;
        answer["curve_window"] = so.curve_window;
      }
    }
    for (size_t p = 0; p < q.poses.size(); ++p) {
      const engine::Sketch2D& sketch = q.poses[p].skeleton;
      json drawn = json::object();
      for (int j = 0; j < core::kJoints; ++j)
        if (sketch.present[j])
          drawn[std::string(core::kJointName[j])] = {round4(sketch.joints[j].x), round4(-sketch.joints[j].y)};
      answer["poses"][p]["sketch"] = drawn;
      for (json& r : answer["poses"][p]["results"]) add_projection(sketch, r);
    }
    if (combined)
      for (json& r : answer["results"])
        for (json& hit : r["poses"]) add_projection(q.poses[hit["pose"].get<size_t>()].skeleton, hit);
    send_json(res, answer);
  }

  // The joint tracks and the curve matcher, made on the first query with curves (under
  // match_mutex_): the tracks hold every joint of every clip, memory a sketch pad without
  // curves does not need.
  void open_curves(bool trajectory) {
    if (!tracks_) tracks_ = std::make_unique<engine::JointTracks>(engine::build_joint_tracks(db_.motion));
    if (trajectory && !curves_) {
      engine::Backend backend;
      engine::parse_backend(args_.engine.backend, backend);
      std::string note;
      curves_ = engine::make_curve_matcher(*tracks_, backend, &note);
      if (!note.empty()) std::fprintf(stderr, "note: %s\n", note.c_str());
    }
  }

  // Adds to a result the matched snapshot seen through its matched camera:
  //   "joints2d": [[x, y] x 21], metres, x right, y up, pelvis at the origin;
  //   "overlay":  [[x, y] x 21], canvas units, y down: the same figure scaled and moved
  //               (least squares over the drawn joints) to lie over the sketch.
  void add_projection(const engine::Sketch2D& sketch, json& r) const {
    const size_t s = r["snapshot"].get<size_t>();
    const float yaw = r["yaw"].get<float>() * static_cast<float>(M_PI / 180);
    const float pitch = r["pitch"].get<float>() * static_cast<float>(M_PI / 180);
    const int combo = (r["arms_swapped"].get<bool>() ? 1 : 0) | (r["legs_swapped"].get<bool>() ? 2 : 0);
    const engine::Camera cam = engine::camera_axes(yaw, pitch);
    std::array<glm::vec2, core::kJoints> p2;
    const float* x = db_.snapshots.positions.data() + s * core::kJoints * 3;
    for (int j = 0; j < core::kJoints; ++j) {
      const glm::vec3 P(x[j * 3], x[j * 3 + 1], x[j * 3 + 2]);
      p2[j] = glm::vec2(glm::dot(cam.ex, P), glm::dot(cam.ey, P));
    }
    // Snapshot joint j was compared with sketch joint relabel(j, combo) (pose_math.h).
    glm::vec2 pm(0.0f), qm(0.0f);
    int n = 0;
    for (int j = 0; j < core::kJoints; ++j) {
      const int k = engine::relabel(j, combo);
      if (!sketch.present[k]) continue;
      pm += p2[j];
      qm += sketch.joints[k];
      ++n;
    }
    float scale = 0;
    if (n > 0) {
      pm /= static_cast<float>(n);
      qm /= static_cast<float>(n);
      float num = 0, den = 0;
      for (int j = 0; j < core::kJoints; ++j) {
        const int k = engine::relabel(j, combo);
        if (!sketch.present[k]) continue;
        num += glm::dot(p2[j] - pm, sketch.joints[k] - qm);
        den += glm::dot(p2[j] - pm, p2[j] - pm);
      }
      scale = den > 0 && num > 0 ? num / den : 0;
    }
    json joints = json::array(), overlay = json::array();
    for (int j = 0; j < core::kJoints; ++j) {
      joints.push_back({round4(p2[j].x), round4(p2[j].y)});
      const glm::vec2 o = qm + scale * (p2[j] - pm);
      overlay.push_back({round4(o.x), round4(-o.y)});
    }
    r["joints2d"] = joints;
    r["overlay"] = overlay;
  }

  // ---- /api/clip -----------------------------------------------------------------

  size_t find_clip(const std::string& name) const {
    const auto it = clip_index_.find(name);
    if (it != clip_index_.end()) return it->second;
    std::string known;
    for (size_t c = 0; c < db_.motion.clips.size() && c < 10; ++c) known += (c ? ", " : "") + db_.motion.clips[c].name;
    if (db_.motion.clips.size() > 10) known += ", ...";
    throw HttpError(404, "no clip named \"" + name + "\" in the database (clips: " + known + ")");
  }

  // World joint positions of frame `f` of clip `c`.
  std::array<glm::vec3, core::kJoints> pose_at(size_t c, int64_t f) const {
    const core::ClipInfo& clip = db_.motion.clips[c];
    const int64_t g = clip.first_frame + f;
    std::array<glm::vec3, core::kJoints> out;
    core::forward_kinematics(
        std::span<const glm::vec3, core::kJoints>(db_.motion.rest_offsets.data() + c * core::kJoints, core::kJoints),
        std::span<const glm::quat, core::kJoints>(db_.motion.rotations.data() + g * core::kJoints, core::kJoints),
        db_.motion.root_positions[static_cast<size_t>(g)], out);
    return out;
  }

  void clip(const httplib::Request& req, httplib::Response& res) const {
    if (!req.has_param("name")) throw HttpError(400, "needs ?name=CLIP");
    const size_t c = find_clip(req.get_param_value("name"));
    const core::ClipInfo& clip = db_.motion.clips[c];
    const double duration = clip.frame_count > 1 ? (clip.frame_count - 1) / clip.fps : 0.0;
    const int64_t frames = static_cast<int64_t>(std::floor(duration * kPlaybackFps + 1e-9)) + 1;
    json positions = json::array();
    for (int64_t i = 0; i < frames; ++i) {
      // Positions between the two stored frames around i / 30 s, blended linearly: at
      // 120 fps stored frames are 8 ms apart, too close for slerp to look different.
      const double f = std::min(i / kPlaybackFps * clip.fps, static_cast<double>(clip.frame_count - 1));
      const int64_t f0 = static_cast<int64_t>(std::floor(f));
      const int64_t f1 = std::min<int64_t>(f0 + 1, clip.frame_count - 1);
      const float t = static_cast<float>(f - static_cast<double>(f0));
      const auto a = pose_at(c, f0), b = pose_at(c, f1);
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
      snapshots.push_back(db_.snapshots.time[static_cast<size_t>(s)]);
    send_json(res, {{"name", clip.name},
                    {"description", clip.description},
                    {"fps", kPlaybackFps},
                    {"source_fps", clip.fps},
                    {"source_frames", clip.frame_count},
                    {"duration", duration},
                    {"frame_count", frames},
                    {"snapshot_times", snapshots},
                    {"positions", positions}});
  }

  // ---- /api/blend -----------------------------------------------------------------

  // The body is a timeline as `blend --timeline` reads it (viewer/timeline.h); the
  // answer is the BVH file.
  void blend(const httplib::Request& req, httplib::Response& res) const {
    if (req.body.empty()) throw HttpError(400, "the request has no body; send a timeline JSON");
    const viewer::Timeline t = viewer::parse_timeline_json(req.body, "timeline");
    if (t.ranges.size() > kMaxBlendRanges)
      throw HttpError(400, "a timeline has at most " + std::to_string(kMaxBlendRanges) + " ranges (this one has " +
                               std::to_string(t.ranges.size()) + ")");
    for (const viewer::ClipRange& r : t.ranges) find_clip(r.clip);  // unknown clip: 404
    viewer::BlendOptions opt;
    opt.fps = t.fps.value_or(30.0);
    if (!(opt.fps >= 1 && opt.fps <= 240)) throw HttpError(400, "\"fps\" must be between 1 and 240");
    const double transition = t.transition.value_or(kDefaultTransition);
    if (!(transition >= 0 && transition <= 10)) throw HttpError(400, "\"transition\" must be 0 to 10 seconds");
    if (t.skeleton) opt.skeleton_clip = static_cast<int>(find_clip(*t.skeleton));
    if (t.bind_pose && *t.bind_pose != "rest" && *t.bind_pose != "mean")
      throw HttpError(400, "\"bind_pose\" must be \"rest\" or \"mean\", not \"" + *t.bind_pose + "\"");
    if (t.bind_pose == "mean") opt.bind_pose = viewer::BindPose::kMean;
    const std::vector<viewer::ResolvedRange> ranges = viewer::resolve_timeline(t, db_.motion, opt.fps, transition);
    double end = 0;
    for (const auto& r : ranges) end = std::max(end, r.out_end());
    if (end > kMaxBlendSeconds)
      throw HttpError(400, "the blend would last " + std::to_string(static_cast<int>(end)) +
                               " s; the sketch pad makes at most " +
                               std::to_string(static_cast<int>(kMaxBlendSeconds)) + " s");
    const viewer::Animation anim = viewer::blend(db_.motion, ranges, opt);
    res.set_header("Content-Disposition", "attachment; filename=\"blend.bvh\"");
    res.set_content(viewer::format_bvh(anim), "text/plain; charset=utf-8");
  }

  // ---- /api/database, /api/skeleton ------------------------------------------------

  json make_database_json() const {
    json clips = json::array();
    for (const core::ClipInfo& c : db_.motion.clips)
      clips.push_back({{"name", c.name},
                       {"description", c.description},
                       {"duration", c.frame_count > 1 ? (c.frame_count - 1) / c.fps : 0.0},
                       {"fps", c.fps},
                       {"frame_count", c.frame_count},
                       {"snapshot_count", c.snapshot_count}});
    return {{"database", fs::path(args_.database).filename().string()},
            {"generator", db_.generator},
            {"backend", matcher_->name()},
            {"cost", engine::to_string(options_.cost)},
            {"snapshots", db_.snapshots.size()},
            {"max_body_bytes", kMaxBodyBytes},
            {"max_top", kMaxTop},
            // What the engine can match: the page enables its curve tool and second
            // key-pose canvas from these.
            {"features", {{"curves", true}, {"multi_pose", "combined"}}},
            {"clips", clips}};
  }

  json make_skeleton_json() const {
    json joints = json::array();
    // Rest bone vectors averaged over the clips, metres: a typical figure for drawing.
    std::array<glm::vec3, core::kJoints> rest{};
    const size_t clips = db_.motion.clips.size();
    for (size_t c = 0; c < clips; ++c)
      for (int j = 0; j < core::kJoints; ++j) rest[j] += db_.motion.rest_offsets[c * core::kJoints + j];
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
    // The joints each stroke gives (engine/query.h, section 3.3), in the drawing order.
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

  // ---- the page ---------------------------------------------------------------------

  void page(const httplib::Request& req, httplib::Response& res) const {
    // req.path is already percent-decoded, so "/%2e%2e/" arrives here as "/../".
    std::string path = req.path;
    if (path.empty() || path[0] != '/') throw HttpError(400, "the path must start with /");
    path = path.substr(1);
    if (path.empty()) path = "index.html";
    for (const auto& part : fs::path(path))
      if (part == ".." || part == ".") throw HttpError(403, "the path leaves the page's folder: " + req.path);
    if (path.find('\\') != std::string::npos || path.find('\0') != std::string::npos)
      throw HttpError(403, "the path leaves the page's folder: " + req.path);
    if (web_root_.empty()) {
      const auto it = embedded_.find(path);
      if (it == embedded_.end()) throw HttpError(404, "not found: " + req.path);
      res.set_content(std::string(it->second->bytes), content_type(path).c_str());
      return;
    }
    // --web DIR: a file of DIR, and only if it is still inside DIR once links are resolved.
    std::error_code ec;
    const fs::path file = fs::weakly_canonical(web_root_ / path, ec);
    const auto [root_end, _] = std::mismatch(web_root_.begin(), web_root_.end(), file.begin(), file.end());
    if (ec || root_end != web_root_.end()) throw HttpError(403, "the path leaves the page's folder: " + req.path);
    if (!fs::is_regular_file(file, ec)) throw HttpError(404, "not found: " + req.path);
    std::ifstream in(file, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    res.set_content(bytes.str(), content_type(path).c_str());
  }

  ServeArgs args_;
  core::Database db_;
  engine::MatchOptions options_;
  std::unique_ptr<engine::Matcher> matcher_;
  std::mutex match_mutex_;
  std::unique_ptr<engine::JointTracks> tracks_;
  std::unique_ptr<engine::CurveMatcher> curves_;
  std::map<std::string, size_t> clip_index_;
  std::map<std::string, const EmbeddedFile*> embedded_;
  fs::path web_root_;
  std::string database_json_, skeleton_json_;
};

// When the current request on this worker thread started; the logger prints the time.
thread_local std::chrono::steady_clock::time_point request_start;
thread_local bool request_started = false;

int run_serve(const ServeArgs& a) {
  // SIGINT and SIGTERM are taken by sigwait() below, in this thread only: block them
  // before any thread starts, so every thread inherits the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);  // a client that hangs up mid-answer must not end the server

  SketchPadServer pad(a);
  httplib::Server svr;
  const size_t threads = static_cast<size_t>(a.threads);
  svr.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, which lets a second server
  // bind a port that is in use and share its connections instead of failing.
  svr.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  });
  svr.set_payload_max_length(kMaxBodyBytes);
  svr.set_keep_alive_max_count(100);
  svr.set_keep_alive_timeout(5);
  svr.set_read_timeout(10);
  svr.set_write_timeout(10);
  svr.set_pre_routing_handler([](const httplib::Request&, httplib::Response&) {
    request_start = std::chrono::steady_clock::now();
    request_started = true;
    return httplib::Server::HandlerResponse::Unhandled;
  });
  // Answers httplib gives itself (413, 400 for a broken request line) get a message too.
  svr.set_error_handler(httplib::Server::HandlerWithResponse([](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    std::string message = "HTTP " + std::to_string(res.status);
    // httplib caps a form-encoded body (curl -d's default type) at 8 KiB, any other at our limit.
    if (res.status == 413)
      message = "the request body is larger than the limit of " + std::to_string(kMaxBodyBytes) +
                " bytes (8192 for application/x-www-form-urlencoded: send Content-Type: application/json)";
    if (res.status == 404) message = "not found";
    if (res.status == 400) message = "bad request: the request line or headers cannot be read";
    send_json(res, {{"error", message}}, res.status);
    return httplib::Server::HandlerResponse::Handled;
  }));
  svr.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
    send_json(res, {{"error", "internal error"}}, 500);
  });
  svr.set_logger([](const httplib::Request& req, const httplib::Response& res) {
    char ms[32] = "-";
    if (request_started)
      std::snprintf(
          ms, sizeof ms, "%.1f",
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - request_start).count());
    request_started = false;
    std::fprintf(stderr, "%s %s %d %s ms\n", req.method.c_str(), req.path.c_str(), res.status, ms);
  });
  pad.install(svr);

  int port = a.port;
  if (port == 0) {
    port = svr.bind_to_any_port(a.host);
    if (port < 0) throw std::runtime_error("cannot listen on " + a.host + " (any port)");
  } else if (!svr.bind_to_port(a.host, port)) {
    throw std::runtime_error("cannot listen on " + a.host + ":" + std::to_string(port) +
                             " (in use? try --port 0 for any free port)");
  }
  std::fprintf(stderr, "sketch2mocap serve: %s, %zu clips, %zu snapshots, %s backend\n", a.database.c_str(),
               pad.db().motion.clips.size(), pad.db().snapshots.size(), pad.matcher().name().c_str());
  std::fprintf(stderr, "serving the sketch pad at http://%s:%d/ (Ctrl-C stops)\n", a.host.c_str(), port);

  std::atomic<bool> stopping{false};
  std::thread listener([&] {
    svr.listen_after_bind();
    // Ended without being asked to: wake the main thread so the process exits.
    if (!stopping) kill(getpid(), SIGTERM);
  });
  int sig = 0;
  sigwait(&stop_signals, &sig);
  stopping = true;
  std::fprintf(stderr, "%s: stopping\n", sig == SIGINT ? "SIGINT" : "SIGTERM");
  svr.stop();
  listener.join();
  return 0;
}

}  // namespace

void add_serve_command(CLI::App& app, std::vector<Command>& out) {
  auto sa_ptr = std::make_shared<ServeArgs>();
  ServeArgs& sa = *sa_ptr;
  CLI::App* serve = app.add_subcommand(
      "serve", "The sketch pad: draw in the browser, see matching clips after every stroke, blend, download BVH");
  serve->add_option("database", sa.database, "Database file written by `index`")->required()->check(CLI::ExistingFile);
  serve->add_option("--port", sa.port, "TCP port (0: any free port, printed on start)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  serve->add_option("--host", sa.host, "Address to listen on (0.0.0.0 opens the sketch pad to the network)")
      ->capture_default_str();
  serve->add_option("--threads", sa.threads, "Connections served at once")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  serve
      ->add_option("--web", sa.web_dir,
                   "Serve the page from this folder instead of the copy built in (for editing web/)")
      ->check(CLI::ExistingDirectory);
  add_engine_flags(serve, sa.engine, true);
  out.push_back({serve, [sa_ptr] { return run_serve(*sa_ptr); }});
}

}  // namespace s2m::app
