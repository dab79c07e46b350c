#include "app/sketch_pad.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <semaphore>
#include <sstream>

#include "app/http_answers.h"
#include "app/result_json.h"
#include "app/server_api.h"
#include "app/timeline_io.h"
#include "core/error.h"
#include "core/json_text.h"
#include "engine/sketch/image_library.h"
#include "viewer/blend.h"
#include "viewer/bvh_export.h"
#include "viewer/timeline.h"

namespace s2m::app {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kMaxBlendSeconds = 600;  // a blend's output, so a far "at" cannot fill the memory
constexpr size_t kMaxBlendRanges = 200;
constexpr double kDefaultTransition = 0.4;  // seconds of overlap for ranges without "at"

std::vector<core::Database> just(core::Database db) {
  std::vector<core::Database> v;
  v.push_back(std::move(db));
  return v;
}

// Appends clip `c` of `from` to `to` as `name`, with its frames (and no snapshots): the
// clips of several databases that one timeline blends.
void append_clip(const core::MotionDb& from, size_t c, const std::string& name, core::MotionDb& to) {
  using core::kJoints;
  core::ClipInfo info = from.clips[c];
  const size_t first = static_cast<size_t>(info.first_frame), frames = static_cast<size_t>(info.frame_count);
  info.name = name;
  info.first_frame = to.total_frames();
  info.first_snapshot = 0;
  info.snapshot_count = 0;
  to.clips.push_back(info);
  const auto* rest = from.rest_offsets.begin() + c * kJoints;
  to.rest_offsets.insert(to.rest_offsets.end(), rest, rest + kJoints);
  const auto* mean = from.mean_pose.begin() + c * kJoints;
  to.mean_pose.insert(to.mean_pose.end(), mean, mean + kJoints);
  const auto* rot = from.rotations.begin() + first * kJoints;
  to.rotations.insert(to.rotations.end(), rot, rot + frames * kJoints);
  const auto* root = from.root_positions.begin() + first;
  to.root_positions.insert(to.root_positions.end(), root, root + frames);
}

}  // namespace

SketchPad::SketchPad(core::Database db, const std::string& database_name, const EngineArgs& engine,
                     const std::string& web_dir)
    : SketchPad(just(std::move(db)), {database_name}, {engine}, web_dir) {}

SketchPad::SketchPad(std::vector<core::Database> dbs, const std::vector<std::string>& names,
                     const std::vector<EngineArgs>& engines, const std::string& web_dir)
    : dbs_(std::move(dbs)) {
  if (dbs_.empty() || names.size() != dbs_.size() || engines.size() != dbs_.size())
    throw std::invalid_argument("the sketch pad needs one name and one set of engine flags for each of its databases");
  std::vector<engine::Collection::Member> members;
  for (size_t k = 0; k < dbs_.size(); ++k) {
    engine::SearcherOptions o = searcher_options(engines[k], engine::SearchRequest::kMaxTop, &dbs_[k]);
    o.ann = open_ann(engines[k], "", dbs_[k].snapshots);  // serve sets ann_index
    members.push_back({&dbs_[k], names[k], std::move(o)});
  }
  collection_ = std::make_unique<engine::Collection>(std::move(members), stderr_notes(false));
  if (!web_dir.empty()) {
    std::error_code ec;
    web_root_ = fs::canonical(web_dir, ec);
    if (ec || !fs::is_directory(web_root_)) throw core::InputError(web_dir, "--web: not a folder");
  }
  for (const EmbeddedFile& f : web_resources()) embedded_[std::string(f.path)] = &f;
  database_json_ = database_json(*collection_).dump();
  skeleton_json_ = skeleton_json(db()).dump();  // the first database's typical figure
}

json SketchPad::search(const engine::Query& query, const engine::SearchRequest& request) const {
  return search_json(*collection_, query, request, collection_->search(query, request), true);
}

void SketchPad::install(httplib::Server& svr) const {
  svr.Post("/api/query", guarded_body([this](const auto& q, auto& r) { query(q, r); }));
  svr.Post("/api/query-image", guarded_body([this](const auto& q, auto& r) { query_image(q, r); }));
  svr.Post("/api/blend", guarded_body([this](const auto& q, auto& r) { blend(q, r); }));
  svr.Get("/api/clip", guarded([this](const auto& q, auto& r) { clip(q, r); }));
  svr.Get("/api/database",
          guarded([this](const auto&, auto& r) { r.set_content(database_json_, "application/json"); }));
  svr.Get("/api/skeleton",
          guarded([this](const auto&, auto& r) { r.set_content(skeleton_json_, "application/json"); }));
  svr.Get("/api/name_maps", guarded([](const auto&, auto& r) { send_json(r, name_maps_json()); }));
  svr.Post("/api/rig_map", guarded_body([](const auto& q, auto& r) {
             if (q.body.empty()) throw HttpError(400, "the request has no body; send {\"bones\": [...]}");
             send_json(r, rig_map_json(core::parse_json(q.body, "rig_map")));
           }));
  for (const char* path : {"/api/query", "/api/blend", "/api/query-image", "/api/rig_map"})
    svr.Get(path, guarded([](const auto&, auto&) -> void { throw HttpError(405, "use POST with a body"); }));
  svr.Get("/api/.*", guarded([](const auto& q, auto&) -> void {
            throw HttpError(404,
                            "no such API endpoint: " + q.path +
                                " (query, query-image, clip, blend, database, skeleton, name_maps, rig_map: see the "
                                "docs/api.md)");
          }));
  svr.Get("/.*", guarded([this](const auto& q, auto& r) { page(q, r); }));

  svr.set_payload_max_length(kMaxBodyBytes);
  svr.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) { return admit(req, res); });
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
}

void SketchPad::allow_host(const std::string& name) {
  const std::string h = host_name(name);
  if (!h.empty() && std::find(allowed_hosts_.begin(), allowed_hosts_.end(), h) == allowed_hosts_.end())
    allowed_hosts_.push_back(h);
}

httplib::Server::HandlerResponse SketchPad::admit(const httplib::Request& req, httplib::Response& res) const {
  // A refused request's body is never stored (httplib skips it, so its bytes are not taken
  // for a next request either), and the answer asks the client to close the connection.
  auto refuse = [&](int status, const std::string& message) {
    send_json(res, {{"error", message}}, status);
    res.set_header("Connection", "close");
    return httplib::Server::HandlerResponse::Handled;
  };
  if (req.headers.size() > kMaxHeaders)
    return refuse(431, "the request has " + std::to_string(req.headers.size()) + " headers; at most " +
                           std::to_string(kMaxHeaders) + " are read");
  // No Host (HTTP/1.0 tools) is no browser's request: served.
  if (req.has_header("Host")) {
    const std::string host = host_name(req.get_header_value("Host"));
    if (std::find(allowed_hosts_.begin(), allowed_hosts_.end(), host) == allowed_hosts_.end()) {
      std::string names;
      for (const std::string& h : allowed_hosts_) names += (names.empty() ? "" : ", ") + h;
      return refuse(403, "this sketch pad answers to " + names + ", not to the Host \"" + host.substr(0, 100) +
                             "\" (serve --allowed-host NAME adds a name)");
    }
  }
  // Only the POST routes read a body (as it arrives, up to the limit: guarded_body);
  // httplib would read any other request's body whole before routing it.
  static const char* const kBodyRoutes[] = {"/api/query", "/api/query-image", "/api/blend", "/api/rig_map"};
  const bool body_route = req.method == "POST" &&
                          std::find(std::begin(kBodyRoutes), std::end(kBodyRoutes), req.path) != std::end(kBodyRoutes);
  const bool has_body = req.has_header("Transfer-Encoding") ||
                        (req.has_header("Content-Length") && req.get_header_value("Content-Length") != "0");
  if (req.method != "GET" && req.method != "HEAD" && req.method != "POST")
    return refuse(405, req.method + " is not answered here: GET the page and the API's reads, POST its queries");
  if (has_body && !body_route)
    return refuse(req.method == "POST" ? 404 : 400,
                  req.method == "POST" ? "no such API endpoint takes a body: " + req.path.substr(0, 200)
                                       : "a " + req.method + " request has no body");
  if (req.method == "POST") {
    std::string type = req.get_header_value("Content-Type");
    type = type.substr(0, type.find(';'));
    for (char& c : type) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    while (!type.empty() && type.back() == ' ') type.pop_back();
    const bool image = req.path == "/api/query-image";
    const bool ok =
        image ? (type.rfind("image/", 0) == 0 || type == "application/octet-stream") : type == "application/json";
    if (!ok && req.path.rfind("/api/", 0) == 0)
      return refuse(415, req.path + " takes Content-Type: " +
                             (image ? std::string("image/png, image/jpeg or application/octet-stream")
                                    : std::string("application/json")) +
                             ", not \"" + type.substr(0, 100) + "\"");
  }
  return httplib::Server::HandlerResponse::Unhandled;
}

void SketchPad::query(const httplib::Request& req, httplib::Response& res) const {
  const QueryRequest q = parse_query_request(parse_body(req, "query"));
  send_json(res, search(q.query, q.request));
}

// The body is the image file itself; the answer is /api/query's for the strokes read,
// with "image": {"width", "height", "line_width", "strokes": [{"part", "points"}]} in the
// image's pixels (y down), so the page can draw them over the image.
void SketchPad::query_image(const httplib::Request& req, httplib::Response& res) const {
  if (req.body.empty()) throw HttpError(400, "the request has no body; send the image file (PNG or JPEG)");
  engine::SearchRequest request;
  // ?NAME=N, a whole number within [lo, hi]; `fallback` when absent.
  auto whole_param = [&](const char* name, int fallback, int lo, int hi) {
    if (!req.has_param(name)) return fallback;
    const std::string t = req.get_param_value(name);
    char* end = nullptr;
    const long v = std::strtol(t.c_str(), &end, 10);
    if (t.empty() || *end != '\0' || v < lo || v > hi)
      throw HttpError(400, std::string("?") + name + "= must be a whole number from " + std::to_string(lo) + " to " +
                               std::to_string(hi) + ", found \"" + t + "\"");
    return static_cast<int>(v);
  };
  request.top = whole_param("top", request.top, 1, engine::SearchRequest::kMaxTop);
  request.vary_actions = whole_param("vary_actions", 0, 0, engine::kVaryPool);
  if (req.has_param("text")) request.text = req.get_param_value("text");
  request.check(engine::Query{}, "query");  // the bounds every front end shares, before the drawing is read
  // At most two drawings decoded at once: each may take up to 144 MB of pixels, and the
  // server has 64 workers.
  static std::counting_semaphore<2> decoding(2);
  decoding.acquire();
  struct Release {
    ~Release() { decoding.release(); }
  } release;
  const engine::ImageReading read = engine::image_functions().read_bytes(req.body, "image");
  const engine::ImageStrokes& traced = read.traced;
  const engine::Query& query = read.query;
  json out = search(query, request);
  json strokes = json::array();
  for (const engine::Stroke& st : query.poses[0].strokes) {
    json pts = json::array();
    for (const glm::vec2& p : st.canvas_points) pts.push_back({std::round(p.x * 10) / 10, std::round(p.y * 10) / 10});
    strokes.push_back({{"part", engine::to_string(st.part)}, {"points", pts}});
  }
  out["image"] = {{"width", traced.width},
                  {"height", traced.height},
                  {"line_width", traced.line_width},
                  {"strokes", strokes}};
  send_json(res, out);
}

void SketchPad::clip(const httplib::Request& req, httplib::Response& res) const {
  if (!req.has_param("name")) throw HttpError(400, "needs ?name=CLIP");
  const auto [k, c] = collection_->find_clip(req.get_param_value("name"), "clip");
  json out = clip_json(collection_->database(k), static_cast<size_t>(c));
  out["name"] = collection_->clip_name(k, c);
  send_json(res, out);
}

// The body is a timeline as `blend --timeline` reads it (app/timeline_io.h); the
// answer is the BVH file, or with ?format=json the joint positions (blend_positions_json).
void SketchPad::blend(const httplib::Request& req, httplib::Response& res) const {
  const std::string format = req.has_param("format") ? req.get_param_value("format") : "bvh";
  if (format != "bvh" && format != "json")
    throw HttpError(400, "format=" + format + ": /api/blend answers format=bvh (the default) or format=json");
  if (req.body.empty()) throw HttpError(400, "the request has no body; send a timeline JSON");
  viewer::Timeline t = parse_timeline_json(req.body, "timeline");
  if (t.ranges.size() > kMaxBlendRanges)
    throw RequestTooLarge("timeline", "ranges", kMaxBlendRanges,
                          "a timeline has at most " + std::to_string(kMaxBlendRanges) + " ranges (this one has " +
                              std::to_string(t.ranges.size()) + ")");
  settle_timeline(t, "timeline", kDefaultTransition);
  // With several databases, the clips the ranges name are gathered into one motion
  // database first (their frames copied: a timeline's clips, not the collection).
  const core::MotionDb* motion = &db().motion;
  core::MotionDb gathered;
  if (collection_->size() > 1) {
    std::map<std::string, bool> seen;
    for (const viewer::ClipRange& r : t.ranges) {
      if (seen[r.clip]) continue;
      seen[r.clip] = true;
      const auto [k, c] = collection_->find_clip(r.clip, r.origin.empty() ? "timeline" : r.origin);
      append_clip(collection_->database(k).motion, static_cast<size_t>(c), r.clip, gathered);
    }
    motion = &gathered;
  }
  std::vector<viewer::ResolvedRange> ranges = viewer::resolve_timeline(t, *motion, *t.fps, *t.transition);
  double end = 0;
  for (const auto& r : ranges) end = std::max(end, r.out_end());
  // The answer's size: its length and its frames (a high fps makes a short blend long).
  char length[64];
  std::snprintf(length, sizeof length, "%.4g s at %.4g fps", end, *t.fps);
  if (!(end <= kMaxBlendSeconds))
    throw RequestTooLarge("timeline", "blend_seconds", static_cast<size_t>(kMaxBlendSeconds),
                          std::string("the blend would last ") + length + "; the sketch pad makes at most " +
                              std::to_string(static_cast<int>(kMaxBlendSeconds)) + " s");
  // As viewer::blend counts them: the frame nearest the end is the last.
  const double frames = std::round(std::min(end * *t.fps, 1e15)) + 1;
  if (!(frames <= kMaxBlendFrames))
    throw RequestTooLarge("timeline", "blend_frames", static_cast<size_t>(kMaxBlendFrames),
                          "the blend would have " + std::to_string(static_cast<long long>(frames)) + " frames (" +
                              length + "); the sketch pad makes at most " +
                              std::to_string(static_cast<int>(kMaxBlendFrames)));
  const viewer::Animation anim = viewer::blend_timeline(*motion, t);
  if (format == "json") return send_json(res, blend_positions_json(anim));
  res.set_header("Content-Disposition", "attachment; filename=\"blend.bvh\"");
  res.set_content(viewer::format_bvh(anim), "text/plain; charset=utf-8");
}

void SketchPad::page(const httplib::Request& req, httplib::Response& res) const {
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

}  // namespace s2m::app
