// `serve`: the sketch pad. One process keeps the database loaded and the matcher warm
// and answers the page (web/, embedded in the binary) over HTTP on loopback:
//   GET  /                  the page (index.html, app.js, style.css)
//   POST /api/query         sketch JSON as for `query` -> ranked results per key pose, and
//                           one combined ranking for several key poses or curves
//                           (engine/search.h; the answer's format is app/result_json.h)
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
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "app/commands.h"
#include "app/matching.h"
#include "app/result_json.h"
#include "app/server_api.h"
#include "app/timeline_io.h"
#include "app/web_resources.h"
#include "core/database.h"
#include "core/error.h"
#include "engine/query.h"
#include "viewer/blend.h"
#include "viewer/bvh_export.h"
#include "viewer/timeline.h"

namespace s2m::app {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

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
      : db_(core::read_database(a.database)),
        searcher_(db_, searcher_options(a.engine, kMaxTop), stderr_notes(false)) {
    if (!a.web_dir.empty()) {
      std::error_code ec;
      web_root_ = fs::canonical(a.web_dir, ec);
      if (ec || !fs::is_directory(web_root_)) throw core::InputError(a.web_dir, "--web: not a folder");
    }
    for (const EmbeddedFile& f : web_resources()) embedded_[std::string(f.path)] = &f;
    database_json_ = database_json(searcher_, fs::path(a.database).filename().string()).dump();
    skeleton_json_ = skeleton_json(db_).dump();
  }

  const core::Database& db() const { return db_; }
  const engine::Matcher& matcher() const { return searcher_.matcher(); }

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
  // Turns HttpError and bad input into a 4xx JSON answer (an unknown clip is 404);
  // anything else is our bug: 500.
  template <class F>
  static httplib::Server::Handler guarded(F f) {
    return [f](const httplib::Request& req, httplib::Response& res) {
      try {
        f(req, res);
      } catch (const HttpError& e) {
        send_json(res, {{"error", e.what()}}, e.status);
      } catch (const core::UnknownClipError& e) {
        send_json(res, {{"error", e.what()}}, 404);
      } catch (const core::InputError& e) {
        send_json(res, {{"error", e.what()}}, 400);
      } catch (const std::invalid_argument& e) {
        send_json(res, {{"error", e.what()}}, 400);
      } catch (const std::exception& e) {
        send_json(res, {{"error", std::string("internal error: ") + e.what()}}, 500);
      }
    };
  }

  void query(const httplib::Request& req, httplib::Response& res) const {
    const QueryRequest q = parse_query_request(parse_body(req));
    const engine::SearchResult result = searcher_.search(q.query, q.request);
    send_json(res, search_json(searcher_, q.query, q.request, result, true));
  }

  void clip(const httplib::Request& req, httplib::Response& res) const {
    if (!req.has_param("name")) throw HttpError(400, "needs ?name=CLIP");
    const int c = core::find_clip(db_.motion, req.get_param_value("name"), "clip");
    send_json(res, clip_json(db_, static_cast<size_t>(c)));
  }

  // The body is a timeline as `blend --timeline` reads it (app/timeline_io.h); the
  // answer is the BVH file.
  void blend(const httplib::Request& req, httplib::Response& res) const {
    if (req.body.empty()) throw HttpError(400, "the request has no body; send a timeline JSON");
    viewer::Timeline t = parse_timeline_json(req.body, "timeline");
    if (t.ranges.size() > kMaxBlendRanges)
      throw HttpError(400, "a timeline has at most " + std::to_string(kMaxBlendRanges) + " ranges (this one has " +
                               std::to_string(t.ranges.size()) + ")");
    settle_timeline(t, "timeline", kDefaultTransition);
    std::vector<viewer::ResolvedRange> ranges = viewer::resolve_timeline(t, db_.motion, *t.fps, *t.transition);
    double end = 0;
    for (const auto& r : ranges) end = std::max(end, r.out_end());
    if (end > kMaxBlendSeconds)
      throw HttpError(400, "the blend would last " + std::to_string(static_cast<int>(end)) +
                               " s; the sketch pad makes at most " +
                               std::to_string(static_cast<int>(kMaxBlendSeconds)) + " s");
    const viewer::Animation anim = viewer::blend_timeline(db_.motion, t);
    res.set_header("Content-Disposition", "attachment; filename=\"blend.bvh\"");
    res.set_content(viewer::format_bvh(anim), "text/plain; charset=utf-8");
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

  core::Database db_;
  engine::Searcher searcher_;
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
  serve->add_option("database", sa.database, "Database file written by `index`")->required();
  serve->add_option("--port", sa.port, "TCP port (0: any free port, printed on start)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  serve->add_option("--host", sa.host, "Address to listen on (0.0.0.0 opens the sketch pad to the network)")
      ->capture_default_str();
  serve->add_option("--threads", sa.threads, "Connections served at once")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  serve->add_option("--web", sa.web_dir,
                    "Serve the page from this folder instead of the copy built in (for editing web/)");
  add_engine_flags(serve, sa.engine, true);
  out.push_back({serve, [sa_ptr] { return run_serve(*sa_ptr); }});
}

}  // namespace s2m::app
