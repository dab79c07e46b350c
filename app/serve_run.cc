// `serve`: the sketch pad. One process keeps the database loaded and the matcher warm
// and answers the page over HTTP on loopback; the routes, limits and answers are
// app/sketch_pad.h, this file binds, listens, logs and stops. One line per request goes
// to stderr; SIGINT or SIGTERM stops listening and exits 0. Part of libs2m_serve.so
// (app/serve_library.h); the command line is serve_command.cc.

#include <arpa/inet.h>
#include <httplib.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <pthread.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include "app/matching.h"
#include "app/serve_library.h"
#include "app/sketch_pad.h"
#include "core/database.h"
#include "engine/sketch/image_library.h"

namespace s2m::app {

namespace {

namespace fs = std::filesystem;

// When the current request on this worker thread started; the logger prints the time.
thread_local std::chrono::steady_clock::time_point request_start;
thread_local bool request_started = false;

// The request line's words as a log line may hold them: control bytes (a decoded "%0a"
// would start a false line) and backslashes as \xNN, at most 300 bytes.
std::string printable(const std::string& s) {
  std::string out;
  for (unsigned char c : s.substr(0, 300)) {
    if (c < 0x20 || c == 0x7f || c == '\\') {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      out += b;
    } else {
      out += static_cast<char>(c);
    }
  }
  if (s.size() > 300) out += "...";
  return out;
}

int run_serve(const ServeArgs& a) {
  // SIGINT and SIGTERM are taken by sigwait() below, in this thread only: block them
  // before any thread starts, so every thread inherits the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);  // a client that hangs up mid-answer must not end the server
  engine::limit_decoded_pixels();  // before any thread: it sets an environment variable

  const bool several = a.databases.size() > 1;
  if (several && !a.engine.ann_index.empty())
    throw core::UsageError("serve",
                           "--ann-index names one file; with several databases each uses DATABASE.ann (--ann)");
  if (several && !a.engine.calibration.empty() && a.engine.calibration != "none")
    throw core::UsageError("serve",
                           "--calibration names one file; with several databases each uses its own "
                           "DATABASE.calibration.json (or --calibration none)");
  // Each database with its own ANN index and error model (eval --calibrate), when it has one.
  std::vector<core::Database> dbs;
  std::vector<std::string> names;
  std::vector<EngineArgs> engines;
  for (const std::string& path : a.databases) {
    EngineArgs engine = a.engine;
    if (engine.ann && engine.ann_index.empty()) engine.ann_index = engine::ann_path(path).string();
    if (engine.calibration.empty() && fs::exists(engine::calibration_path(path)))
      engine.calibration = engine::calibration_path(path);
    dbs.push_back(core::read_database(path));
    names.push_back(fs::path(path).filename().string());
    engines.push_back(engine);
  }
  SketchPad pad(std::move(dbs), names, engines, a.web_dir);
  pad.allow_host(a.host);
  for (const std::string& h : a.allowed_hosts) pad.allow_host(h);
  // Listening on every interface (0.0.0.0, ::): the machine's own addresses are its names
  // too, so a browser on the network that opens http://ADDRESS:PORT/ is served.
  if (a.host == "0.0.0.0" || a.host == "::") {
    ifaddrs* list = nullptr;
    if (getifaddrs(&list) == 0) {
      for (const ifaddrs* i = list; i != nullptr; i = i->ifa_next) {
        if (i->ifa_addr == nullptr) continue;
        char text[INET6_ADDRSTRLEN] = "";
        if (i->ifa_addr->sa_family == AF_INET)
          inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr, text, sizeof text);
        else if (i->ifa_addr->sa_family == AF_INET6)
          inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6*>(i->ifa_addr)->sin6_addr, text, sizeof text);
        if (text[0] != '\0') pad.allow_host(text);
      }
      freeifaddrs(list);
    }
  }
  httplib::Server svr;
  const size_t threads = static_cast<size_t>(a.threads);
  svr.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, which lets a second server
  // bind a port that is in use and share its connections instead of failing.
  socket_t listening = INVALID_SOCKET;  // the socket httplib binds, for the listen queue below
  svr.set_socket_options([&listening](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
    listening = sock;
  });
  svr.set_keep_alive_max_count(100);
  svr.set_keep_alive_timeout(5);
  svr.set_read_timeout(10);
  svr.set_write_timeout(10);
  pad.install(svr);
  // The pad's admission (Host, headers, content type), timed from here.
  svr.set_pre_routing_handler([&pad](const httplib::Request& req, httplib::Response& res) {
    request_start = std::chrono::steady_clock::now();
    request_started = true;
    return pad.admit(req, res);
  });
  svr.set_logger([](const httplib::Request& req, const httplib::Response& res) {
    char ms[32] = "-";
    if (request_started)
      std::snprintf(
          ms, sizeof ms, "%.1f",
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - request_start).count());
    request_started = false;
    std::fprintf(stderr, "%s %s %d %s ms\n", printable(req.method).c_str(), printable(req.path).c_str(), res.status,
                 ms);
  });

  int port = a.port;
  if (port == 0) {
    port = svr.bind_to_any_port(a.host);
    if (port < 0) throw std::runtime_error("cannot listen on " + a.host + " (any port)");
  } else if (!svr.bind_to_port(a.host, port)) {
    throw std::runtime_error("cannot listen on " + a.host + ":" + std::to_string(port) +
                             " (in use? try --port 0 for any free port)");
  }
  // A listen queue that holds a burst: Debian's libcpp-httplib listens with 5 (of 100
  // connect-and-close in a row, 3-4 waited a second here for the SYN to be sent again);
  // listen() on a listening socket sets a new length.
  if (listening != INVALID_SOCKET) ::listen(listening, 256);
  std::string files;
  for (const std::string& path : a.databases) files += (files.empty() ? "" : " + ") + path;
  std::fprintf(stderr, "sketch2mocap serve: %s, %zu clips, %zu snapshots, %s backend%s\n", files.c_str(),
               pad.clip_count(), pad.snapshot_count(), pad.matcher().name().c_str(),
               several ? " (clips named K:NAME, K the database's place in the list)" : "");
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
}  // namespace s2m::app

// libs2m_serve.so's entry point (app/serve_library.h).
extern "C" const void* s2m_serve_functions() {
  static const s2m::app::ServeFunctions table{&s2m::app::run_serve};
  return &table;
}
