// What one sketch-pad request may cost (app/server_api.h limits), numbers too large for
// their field, and the server under load on the loopback: 8 clients querying while one
// holds a connection open without sending, memory after 10,000 requests against memory
// after 100.

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <vector>

#include "app/server_api.h"
#include "core/error.h"
#include "core/json_text.h"
#include "tests/server_process.h"
#include "tests/test_util.h"

// The server of an AddressSanitizer build keeps freed memory in quarantine, so its RSS
// says nothing about leaks there.
#if defined(__SANITIZE_ADDRESS__)
#define S2M_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define S2M_ASAN 1
#endif
#endif

namespace s2m::testing {
namespace {

using nlohmann::json;

json sketch(const char* name) {
  std::ifstream in(source_dir() / "data" / "sketches" / name);
  return json::parse(in);
}

const std::filesystem::path& sample_db() { return sample_database_file(); }

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

// ---- numbers that do not fit ------------------------------------------------------

TEST(JsonTextTest, ANumberTooLargeForADoubleNamesItsField) {
  EXPECT_EQ(error_of([] { core::parse_json(R"({"poses": [{"strokes": [{"points": [[1, 2], [3, 1e309]]}]}]})", "q"); }),
            "q: poses[0].strokes[0].points[1][1]: the number 1e309 is too large");
  EXPECT_EQ(error_of([] { core::parse_json(R"({"a": [1, {"b": -2e400}]})", "q"); }),
            "q: a[1].b: the number -2e400 is too large");
  EXPECT_EQ(error_of([] { core::parse_json("1e999", "q"); }), "q: the number 1e999 is too large");
  EXPECT_NE(error_of([] { core::parse_json(R"({"a": [1,)", "q"); }).find("q: not valid JSON: "), std::string::npos);
  EXPECT_EQ(core::parse_json(R"({"a": [1.5e308, -3]})", "q")["a"][0].get<double>(), 1.5e308);
}

TEST(QueryLimitsTest, ACoordinateBeyondAFloatIsABadField) {
  json q = sketch("walk.json");
  q["poses"][0]["strokes"][1]["points"][2][0] = 1e39;  // a double, not a float
  EXPECT_NE(error_of([&] {
              app::parse_query_request(q);
            }).find("poses[0].strokes[1].points[2]: a coordinate does not fit a float"),
            std::string::npos)
      << error_of([&] { app::parse_query_request(q); });
  json j = sketch("two_poses.json");
  j["poses"][0]["joints"]["pelvis"][1] = -4e38;
  EXPECT_NE(error_of([&] { app::parse_query_request(j); }).find("poses[0].joints.pelvis: a coordinate does not fit"),
            std::string::npos);
}

// Curve points 1e30 times the canvas once reached an internal check ("joint -1 is not a
// standard joint", answered 400): a point is refused at the field instead.
TEST(QueryLimitsTest, APointFarBeyondTheCanvasIsABadField) {
  json q = sketch("walk_with_hand_curve.json");
  for (auto& p : q["curves"][0]["points"]) p = {p[0].get<double>() * 1e30, p[1].get<double>() * 1e30};
  const std::string e = error_of([&] { app::parse_query_request(q); });
  EXPECT_NE(e.find("curves[0].points[0]: a coordinate lies more than 1e6 units from the canvas's origin"),
            std::string::npos)
      << e;
}

TEST(QueryLimitsTest, TopAndVaryActionsAreWholeNumbersInTheirRange) {
  json q = sketch("walk.json");
  EXPECT_EQ(app::parse_query_request(q).request.vary_actions, 0) << "off unless asked for";
  q["vary_actions"] = 4;
  EXPECT_EQ(app::parse_query_request(q).request.vary_actions, 4);
  for (const json& bad : {json(2.5), json("4"), json(-1), json(33)}) {
    q["vary_actions"] = bad;
    EXPECT_NE(
        error_of([&] { app::parse_query_request(q); }).find("\"vary_actions\" must be a whole number from 0 to 32"),
        std::string::npos)
        << bad.dump() << ": " << error_of([&] { app::parse_query_request(q); });
  }
  q.erase("vary_actions");
  EXPECT_EQ(app::parse_query_request(q).request.top, 10);
  // The bound of every front end (engine::SearchRequest::check, the command line's --top).
  for (const json& bad : {json(2.5), json(0), json(engine::SearchRequest::kMaxTop + 1), json(1e19)}) {
    q["top"] = bad;
    EXPECT_NE(error_of([&] { app::parse_query_request(q); }).find("\"top\" must be a whole number from 1 to 1000"),
              std::string::npos)
        << bad.dump() << ": " << error_of([&] { app::parse_query_request(q); });
  }
}

// ---- request limits ---------------------------------------------------------------

// `error_of` for RequestTooLarge: the limit's name, or "" when the request passed.
std::string limit_of(const json& body) {
  try {
    app::parse_query_request(body);
  } catch (const app::RequestTooLarge& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(e.max)), std::string::npos) << e.what();
    return e.limit;
  }
  return "";
}

json with_poses(size_t n) {
  json q = sketch("walk.json");
  const json pose = q["poses"][0];
  q["poses"] = json::array();
  for (size_t i = 0; i < n; ++i) q["poses"].push_back(pose);
  return q;
}

json with_curves(size_t n) {
  json q = sketch("walk_with_hand_curve.json");
  const json curve = q["curves"][0];
  q["curves"] = json::array();
  for (size_t i = 0; i < n; ++i) q["curves"].push_back(curve);
  return q;
}

// walk.json with stroke `k` (0..5) redrawn with `n` points along the same line.
json with_points(json q, size_t k, size_t n) {
  json& pts = q["poses"][0]["strokes"][k]["points"];
  const json a = pts.front(), b = pts.back();
  pts = json::array();
  for (size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / static_cast<double>(n - 1);
    pts.push_back(
        {a[0].get<double>() * (1 - t) + b[0].get<double>() * t, a[1].get<double>() * (1 - t) + b[1].get<double>() * t});
  }
  return q;
}

TEST(QueryLimitsTest, EachLimitIsReachedButNotPassed) {
  EXPECT_EQ(limit_of(with_poses(app::kMaxKeyPoses)), "");
  EXPECT_EQ(limit_of(with_poses(app::kMaxKeyPoses + 1)), "key_poses");
  EXPECT_EQ(limit_of(with_poses(200)), "key_poses");
  EXPECT_EQ(limit_of(with_curves(app::kMaxCurves)), "");
  EXPECT_EQ(limit_of(with_curves(app::kMaxCurves + 1)), "curves");
  const json walk = sketch("walk.json");
  EXPECT_EQ(limit_of(with_points(walk, 0, app::kMaxStrokePoints)), "");
  EXPECT_EQ(limit_of(with_points(walk, 0, app::kMaxStrokePoints + 1)), "stroke_points");
  json curve = with_curves(1);
  curve["curves"][0]["points"] = with_points(walk, 2, app::kMaxStrokePoints + 1)["poses"][0]["strokes"][2]["points"];
  EXPECT_EQ(limit_of(curve), "stroke_points");
  // Six strokes each within its limit, together at the total and just over it.
  static_assert(6 * app::kMaxStrokePoints > app::kMaxPoints && app::kMaxPoints / 6 <= app::kMaxStrokePoints);
  json total = walk, over = walk;
  for (size_t k = 0; k < 6; ++k) {
    total = with_points(total, k, app::kMaxPoints / 6);
    over = with_points(over, k, app::kMaxPoints / 6 + 1);
  }
  EXPECT_EQ(limit_of(total), "");
  EXPECT_EQ(limit_of(over), "points");
}

// ---- over HTTP ------------------------------------------------------------------------

TEST(ServerLimitsTest, OverALimitIs413NamingItAndABadNumberIs400NamingTheField) {
  ServerProcess server(sample_db());
  ASSERT_GT(server.port(), 0) << server.log();
  auto c = server.client();
  auto many = c.Post("/api/query", with_poses(200).dump(), "application/json");
  ASSERT_TRUE(many);
  EXPECT_EQ(many->status, 413) << many->body;
  const json m = json::parse(many->body);
  EXPECT_EQ(m.at("limit"), "key_poses");
  EXPECT_EQ(m.at("max").get<size_t>(), app::kMaxKeyPoses);
  EXPECT_NE(m.at("error").get<std::string>().find("\"poses\" has 200 key poses"), std::string::npos) << many->body;

  std::string body = sketch("walk.json").dump();
  const size_t at = body.find("400.5");
  ASSERT_NE(at, std::string::npos);
  body.replace(at, 5, "1e309");
  auto huge = c.Post("/api/query", body, "application/json");
  ASSERT_TRUE(huge);
  EXPECT_EQ(huge->status, 400) << huge->body;
  EXPECT_EQ(json::parse(huge->body).at("error"),
            "query: poses[0].strokes[0].points[1][0]: the number 1e309 is too large");

  auto db = c.Get("/api/database");
  ASSERT_TRUE(db);
  const json limits = json::parse(db->body).at("limits");
  EXPECT_EQ(limits.at("key_poses").get<size_t>(), app::kMaxKeyPoses);
  EXPECT_EQ(limits.at("points").get<size_t>(), app::kMaxPoints);
  EXPECT_EQ(server.interrupt(), 0) << server.log();
}

// ---- what a careless client or an attacker sends ---------------------------------------

// Resident memory of a process, bytes (VmRSS).
size_t rss_of(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stoul(line.substr(6)) * 1024;
  return 0;
}

// `head` and then `body` sent on one connection by a thread of its own, while this one
// reads the answers (a server that refuses early stops reading: a plain send would block).
std::string send_while_reading(int port, const std::string& head, const std::string& body) {
  const int fd = connect_loopback(port, 20);
  std::string out;
  if (fd < 0) return out;
  std::thread sender([&] {
    const std::string all = head + body;
    for (size_t at = 0; at < all.size();) {
      const ssize_t n = send(fd, all.data() + at, std::min<size_t>(all.size() - at, 1 << 16), MSG_NOSIGNAL);
      if (n <= 0) break;  // the server answered and closed
      at += static_cast<size_t>(n);
    }
  });
  char buf[4096];
  ssize_t n;
  // Every answer, until the server closes or, once an answer is whole, half a second
  // passes without more (the answer said Connection: close; a client closes then).
  while ((n = recv(fd, buf, sizeof buf, 0)) > 0) {
    out.append(buf, static_cast<size_t>(n));
    const size_t head = out.rfind("\r\n\r\n");
    const size_t length = out.rfind("Content-Length: ");
    if (head != std::string::npos && length != std::string::npos && length < head &&
        out.size() >= head + 4 + std::stoul(out.substr(length + 16))) {
      timeval wait{0, 500000};
      setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof wait);
    }
  }
  shutdown(fd, SHUT_RDWR);
  sender.join();
  close(fd);
  return out;
}

// A chunked body over the 1 MiB limit is refused as it arrives (before: read whole, 100
// MiB and answered 200), and costs the server no more than the limit.
TEST(ServerLimitsTest, AChunkedBodyOverTheLimitIs413AsItArrives) {
  ServerProcess server(sample_db());
  ASSERT_GT(server.port(), 0) << server.log();
  const size_t before = rss_of(server.pid());
  std::string chunk(1 << 16, ' ');
  std::string body;
  char size[16];
  std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
  for (int i = 0; i < 1600; ++i) body += size + chunk + "\r\n";  // 100 MiB
  body += "0\r\n\r\n";
  const std::string answer =
      send_while_reading(server.port(),
                         "POST /api/query HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                         "Transfer-Encoding: chunked\r\nConnection: close\r\n\r\n",
                         body);
  EXPECT_EQ(status_of(answer), 413) << answer.substr(0, 300);
  EXPECT_NE(answer.find("larger than the limit of 1048576 bytes"), std::string::npos) << answer.substr(0, 300);
#ifndef S2M_ASAN
  EXPECT_LT(rss_of(server.pid()), before + (100u << 20)) << "server memory grew by 100 MB or more";
#else
  (void)before;
#endif
  // A chunked body within the limit is read as any other.
  const std::string walk = sketch("walk.json").dump();
  char len[16];
  std::snprintf(len, sizeof len, "%zx\r\n", walk.size());
  const std::string ok =
      send_while_reading(server.port(),
                         "POST /api/query HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                         "Transfer-Encoding: chunked\r\nConnection: close\r\n\r\n",
                         len + walk + "\r\n0\r\n\r\n");
  EXPECT_EQ(status_of(ok), 200) << ok.substr(0, 300);
  EXPECT_EQ(server.interrupt(), 0) << server.log();
}

// Only the names the server answers to are served (DNS rebinding: a page on another site
// whose name now points here could read the API); --allowed-host adds one. Before: served.
TEST(ServerLimitsTest, AForeignHostIs403AndTheServersOwnNamesAreServed) {
  ServerProcess server(sample_db(), {"--allowed-host", "pad.example"});
  ASSERT_GT(server.port(), 0) << server.log();
  auto get = [&](const std::string& host) {
    return raw_request(server.port(), "GET /api/database HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n\r\n");
  };
  const std::string port = std::to_string(server.port());
  for (const std::string& host : std::vector<std::string>{"127.0.0.1:" + port, "localhost:" + port, "LOCALHOST",
                                                          "[::1]:" + port, "pad.example:8080", "pad.example"})
    EXPECT_EQ(status_of(get(host)), 200) << host;
  for (const std::string& host :
       std::vector<std::string>{"evil.example", "evil.example:" + port, "127.0.0.1.evil.example", "[::2]:80"}) {
    const std::string answer = get(host);
    EXPECT_EQ(status_of(answer), 403) << host << ": " << answer;
    EXPECT_NE(answer.find("--allowed-host"), std::string::npos) << answer;
  }
  EXPECT_EQ(server.interrupt(), 0) << server.log();
}

// A POST whose body is not the route's type is 415 before the body is read: a form of
// another site can send only form and text types. Too many headers are 431.
TEST(ServerLimitsTest, APostOfAnotherTypeIs415AndTooManyHeadersAre431) {
  ServerProcess server(sample_db());
  ASSERT_GT(server.port(), 0) << server.log();
  auto c = server.client();
  const std::string walk = sketch("walk.json").dump();
  for (const char* type : {"text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x"}) {
    SCOPED_TRACE(type);
    for (const char* path : {"/api/query", "/api/blend", "/api/rig_map", "/api/query-image"}) {
      auto r = c.Post(path, walk, type);
      ASSERT_TRUE(r) << path;
      EXPECT_EQ(r->status, 415) << path << ": " << r->body;
      EXPECT_NE(r->body.find("takes Content-Type"), std::string::npos) << r->body;
    }
  }
  // A refused body is not read, and its connection closes: a request hidden in it (a form's
  // text/plain body that is itself a JSON POST) is never answered.
  const std::string hidden =
      "POST /api/query HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
      "Content-Length: " +
      std::to_string(walk.size()) + "\r\n\r\n" + walk;
  const std::string smuggled =
      send_while_reading(server.port(),
                         "POST /api/query HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: text/plain\r\nContent-Length: " +
                             std::to_string(hidden.size()) + "\r\n\r\n",
                         hidden);
  EXPECT_EQ(status_of(smuggled), 415) << smuggled.substr(0, 300);
  EXPECT_EQ(smuggled.find("HTTP/1.1 200"), std::string::npos) << smuggled.substr(0, 600);
  // Bodies only where a route reads one (httplib would read any other whole).
  EXPECT_EQ(status_of(send_while_reading(
                server.port(), "PUT /api/query HTTP/1.1\r\nHost: 127.0.0.1\r\nTransfer-Encoding: chunked\r\n\r\n",
                "10\r\n0123456789abcdef\r\n0\r\n\r\n")),
            405);
  EXPECT_EQ(status_of(send_while_reading(
                server.port(), "GET /api/database HTTP/1.1\r\nHost: 127.0.0.1\r\nTransfer-Encoding: chunked\r\n\r\n",
                "10\r\n0123456789abcdef\r\n0\r\n\r\n")),
            400);
  auto charset = c.Post("/api/query", walk, "application/json; charset=utf-8");
  ASSERT_TRUE(charset);
  EXPECT_EQ(charset->status, 200) << charset->body;
  std::string many = "GET /api/database HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  for (size_t i = 0; i < app::kMaxHeaders + 1; ++i) many += "X-" + std::to_string(i) + ": y\r\n";
  const std::string answer = raw_request(server.port(), many + "\r\n");
  EXPECT_EQ(status_of(answer), 431) << answer.substr(0, 300);
  EXPECT_EQ(server.interrupt(), 0) << server.log();
}

// A picture whose header claims more pixels than a drawing may have is refused from its
// header, in our words (before: decoded first, +854 MiB for a 948 KB PNG; OpenCV's
// assertion in the message for a PGM header of 2000000000 x 2000000000).
TEST(ServerLimitsTest, AnImageTooLargeIsRefusedFromItsHeaderInOurWords) {
  ServerProcess server(sample_db());
  ASSERT_GT(server.port(), 0) << server.log();
  auto c = server.client();
  const std::string ihdr = std::string("\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR\0\0\x75\x30\0\0\x75\x30", 24);
  for (const auto& [bytes, size] : std::vector<std::pair<std::string, std::string>>{
           {ihdr + std::string(1 << 19, '\0'), "30000 x 30000"},
           {"P5\n2000000000 2000000000\n255\n" + std::string(64, '\0'), "2000000000 x 2000000000"}}) {
    auto r = c.Post("/api/query-image", bytes, "image/png");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << r->body;
    EXPECT_NE(r->body.find("the image is " + size + " pixels (its header says"), std::string::npos) << r->body;
    EXPECT_EQ(r->body.find("OpenCV("), std::string::npos) << r->body;
  }
  EXPECT_EQ(server.interrupt(), 0) << server.log();
}

// 48 clients that send their request's head a byte a second hold 48 connections; a normal
// client is still answered within 2 s (before, with 16 workers, 16 such clients locked
// everyone out). Bounded: 6 s of slow bytes, 3 normal requests.
TEST(ServerLimitsTest, ANormalClientIsAnsweredWhile48SlowOnesHangOn) {
  ServerProcess server(sample_db());
  ASSERT_GT(server.port(), 0) << server.log();
  std::vector<int> slow;
  for (int i = 0; i < 48; ++i) {
    const int fd = connect_loopback(server.port());
    ASSERT_GE(fd, 0);
    slow.push_back(fd);
  }
  std::atomic<bool> done{false};
  std::thread dribble([&] {
    const std::string head = "GET /api/database HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ";
    for (size_t k = 0; k < 6 && !done; ++k) {
      for (int fd : slow) send(fd, head.data() + std::min(k, head.size() - 1), 1, MSG_NOSIGNAL);
      std::this_thread::sleep_for(std::chrono::seconds(1));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  auto c = server.client();
  c.set_connection_timeout(5);
  c.set_read_timeout(5);
  for (int i = 0; i < 3; ++i) {
    const auto start = std::chrono::steady_clock::now();
    auto r = c.Get("/api/database");
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ASSERT_TRUE(r) << "no answer while 48 clients dribble";
    EXPECT_EQ(r->status, 200);
    EXPECT_LT(s, 2.0) << "seconds for a normal request while 48 clients dribble";
  }
  done = true;
  dribble.join();
  for (int fd : slow) close(fd);
  EXPECT_EQ(server.interrupt(), 0) << server.log();
}

// A path with a decoded newline cannot write a false line into the request log, and a
// blend's answer is bounded by its frames, not only its seconds (240 fps for 201 s: 413,
// before it is blended).
TEST(ServerLimitsTest, TheLogEscapesControlBytesAndABlendsFramesAreBounded) {
  ServerProcess server(sample_db());
  ASSERT_GT(server.port(), 0) << server.log();
  raw_request(server.port(),
              "GET /x%0aPOST%20/api/fake%20200%20HTTP HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: "
              "close\r\n\r\n");
  auto c = server.client();
  auto r = c.Post("/api/blend", R"({"fps": 240, "ranges": [{"clip": "walk", "start": 0, "end": 1, "at": 200}]})",
                  "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413) << r->body;
  EXPECT_NE(r->body.find("blend_frames"), std::string::npos) << r->body;
  EXPECT_NE(r->body.find("48241 frames (201 s at 240 fps)"), std::string::npos) << r->body;
  EXPECT_EQ(server.interrupt(), 0) << server.log();
  const std::string log = server.log();
  EXPECT_EQ(log.find("\nPOST /api/fake"), std::string::npos) << log;
  EXPECT_NE(log.find("GET /x\\x0aPOST /api/fake"), std::string::npos) << log;
}

// ---- load -----------------------------------------------------------------------------

// 8 clients, 50 queries each (single-pose sketches, every answer checked), cheaper
// requests between them (the database, the skeleton, a clip, a bad request) up to
// 4,000 requests in all, while one more client holds a connection open without sending
// a byte. Bounded: a fixed count of requests, each with a 60 s client timeout. What this
// costs in time under load is a benchmark's (bench/server_load_bench.cc), not a test's.
TEST(ServerLoadTest, EveryQueryAnsweredAndMemoryFlat) {
  // 16 workers, as many as this load uses: with serve's 64 every worker that first takes a
  // connection late in the run adds its own malloc arena, and RSS still climbs at 10,000
  // requests without any leak.
  ServerProcess server(sample_db(), {"--threads", "16"});
  ASSERT_GT(server.port(), 0) << server.log();

  // The silent client: connected, never sends.
  const int idle = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(server.port()));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(connect(idle, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);

  const std::vector<std::pair<std::string, std::string>> queries = {{sketch("walk.json").dump(), "walk"},
                                                                    {sketch("wave.json").dump(), "wave"},
                                                                    {sketch("squat.json").dump(), "squat"}};
  constexpr int kClients = 8, kQueriesPerClient = 50, kTotal = 4000, kWarmup = 100;
  // Requests of one client, in order: its share of the warm-up, then its queries with
  // cheap requests spread between them.
  struct Step {
    bool query;
    int which;
  };
  std::vector<std::vector<Step>> plan(kClients);
  for (int c = 0; c < kClients; ++c) {
    const int warm = kWarmup / kClients + (c < kWarmup % kClients);
    for (int i = 0; i < warm; ++i) plan[c].push_back({i % 4 == 0, i});
    const int rest = (kTotal - kWarmup) / kClients + (c < (kTotal - kWarmup) % kClients);
    const int stride = rest / kQueriesPerClient;  // a query every `stride` requests
    for (int i = 0, q = 0, k = 0; i < rest; ++i) {
      const bool is_query = i % stride == 0 && q < kQueriesPerClient;
      plan[c].push_back({is_query, is_query ? q++ : k++});
    }
  }
  const char* cheap_targets[] = {"/api/database", "/api/skeleton", "/api/clip?name=walk", "/api/clip?name=moonwalk",
                                 "/api/nothing"};

  std::atomic<int> done{0};
  std::atomic<bool> warm_done{false};
  std::atomic<int> warm_count{0};
  std::vector<int> answered(kClients, 0);  // queries answered right, after the warm-up
  std::vector<std::string> failures(kClients);
  std::vector<std::thread> threads;
  for (int c = 0; c < kClients; ++c) {
    threads.emplace_back([&, c] {
      httplib::Client client = server.client();
      client.set_keep_alive(true);
      const int warm = static_cast<int>(kWarmup / kClients + (c < kWarmup % kClients));
      for (size_t i = 0; i < plan[c].size(); ++i) {
        if (static_cast<int>(i) == warm) {
          // Everyone's warm-up is over before the timed part starts.
          ++warm_count;
          while (!warm_done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
        const Step s = plan[c][i];
        if (s.query) {
          const auto& [body, clip] = queries[static_cast<size_t>(s.which) % queries.size()];
          auto r = client.Post("/api/query", body, "application/json");
          if (!r || r->status != 200) {
            failures[c] += "query: " + (r ? std::to_string(r->status) : httplib::to_string(r.error())) + "\n";
          } else if (json::parse(r->body)["poses"][0]["results"][0]["clip"] != clip) {
            failures[c] += "query: the top clip is not " + clip + "\n";
          } else if (static_cast<int>(i) >= warm) {
            ++answered[c];
          }
        } else {
          const char* target = cheap_targets[static_cast<size_t>(s.which) % std::size(cheap_targets)];
          auto r = client.Get(target);
          if (!r || r->status >= 500) failures[c] += std::string(target) + ": no answer or 5xx\n";
        }
        ++done;
      }
    });
  }
  // Memory once the 100 warm-up requests are answered, at half of the 4,000, and after all.
  while (warm_count < kClients) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const size_t rss_100 = rss_of(server.pid());
  const int after_warmup = done;
  warm_done = true;
  while (done < kTotal / 2) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const size_t rss_half = rss_of(server.pid());
  for (std::thread& t : threads) t.join();
  const size_t rss_end = rss_of(server.pid());
  close(idle);

  std::string all;
  for (const std::string& f : failures) all += f;
  EXPECT_EQ(all, "");
  EXPECT_EQ(after_warmup, kWarmup);
  EXPECT_EQ(done.load(), kTotal);
  int queries_answered = 0;
  for (int n : answered) queries_answered += n;
  EXPECT_EQ(queries_answered, kClients * kQueriesPerClient);
  std::printf("server RSS: %.1f MiB after %d requests, %.1f MiB after %d, %.1f MiB after %d (%+.1f%%)\n",
              rss_100 / 1048576.0, kWarmup, rss_half / 1048576.0, kTotal / 2, rss_end / 1048576.0, kTotal,
              100.0 * (static_cast<double>(rss_end) / rss_100 - 1));
  EXPECT_EQ(server.interrupt(), 0) << server.log();
#ifdef S2M_ASAN
  std::printf("memory not compared: AddressSanitizer's quarantine holds freed memory (the release build checks it)\n");
#else
  // Flat: a leak grows with the requests, in the second half as in the first; the first
  // half's growth is the allocator's arenas and caches warming to the 9 connections (at
  // 2,000 requests in all, once in a loaded ctest run, the warm-up reached past the half).
  // 3% of about 18 MiB over 2,000 requests: a leak of 280 bytes a request.
  EXPECT_LE(static_cast<double>(rss_end), 1.03 * static_cast<double>(rss_half));
#endif
}

}  // namespace
}  // namespace s2m::testing
