// The sketch pad's server under load: the timing half of what was the suite's
// ServerLoadTest (its correctness half stays in tests/server_limits_test.cc).
//
// The real HTTP stack on the loopback: an httplib::Server with SketchPad::install and
// `serve`'s pool of 16 workers, one silent connection holding a worker, and `clients`
// keep-alive clients, each sending single-pose queries (walk, wave, squat in turn) with
// four cheap requests (the database, the skeleton, a clip, an unknown clip) between
// them, with TCP_NODELAY as a browser sets it. Counters: requests and queries a second, query latency percentiles (ms). Run:
//   build/bench/s2m_bench_server_load --benchmark_counters_tabular=true

#include <benchmark/benchmark.h>
#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "app/sketch_pad.h"
#include "bench/corpus.h"

namespace {

using namespace s2m;

constexpr int kWorkers = 16;
constexpr int kQueriesPerClient = 40;
constexpr int kCheapPerQuery = 4;

std::string sketch(const char* name) {
  std::ifstream in(std::filesystem::path(S2M_SOURCE_DIR) / "data" / "sketches" / name);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The server, started once: the sample (Arg 0) or the benchmarks' corpus (Arg 1).
struct Server {
  std::unique_ptr<app::SketchPad> pad;
  httplib::Server http;
  std::thread thread;
  int port = -1;
  size_t snapshots = 0;

  explicit Server(bool corpus) {
    std::vector<core::Database> dbs;
    dbs.push_back(corpus ? bench::index_corpus(indexer::IndexOptions{})
                         : bench::index_folder(std::filesystem::path(S2M_SOURCE_DIR) / "data" / "sample",
                                               indexer::IndexOptions{}));
    snapshots = dbs[0].snapshots.size();
    app::EngineArgs engine;
    engine.backend = "cpu";
    pad = std::make_unique<app::SketchPad>(std::move(dbs), std::vector<std::string>{"bench"},
                                           std::vector<app::EngineArgs>{engine});
    pad->install(http);
    http.new_task_queue = [] { return new httplib::ThreadPool(kWorkers); };
    http.set_keep_alive_max_count(100000);
    http.set_tcp_nodelay(true);  // as serve's sockets are
    int listening = -1;
    http.set_socket_options([&listening](int sock) {
      int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
      listening = sock;
    });
    port = http.bind_to_any_port("127.0.0.1");
    if (port <= 0) throw std::runtime_error("the benchmark's server could not bind to the loopback");
    if (listening >= 0) ::listen(listening, 256);  // serve's listen queue (app/serve_run.cc)
    thread = std::thread([this] { http.listen_after_bind(); });
    while (!http.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ~Server() {
    http.stop();
    thread.join();
  }
};

Server& server(bool corpus) {
  static std::unique_ptr<Server> s[2];
  if (!s[corpus]) s[corpus] = std::make_unique<Server>(corpus);
  return *s[corpus];
}

void BM_ServerLoad(benchmark::State& state) {
  Server& srv = server(state.range(0) != 0);
  const int clients = static_cast<int>(state.range(1));
  const std::string queries[] = {sketch("walk.json"), sketch("wave.json"), sketch("squat.json")};
  const char* cheap[] = {"/api/database", "/api/skeleton", "/api/clip?name=walk", "/api/clip?name=moonwalk"};
  // The silent client: connected, never sends (it holds one of the workers).
  const int idle = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(srv.port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(idle, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    state.SkipWithError("cannot connect to the benchmark's server");
    return;
  }
  std::vector<double> ms;
  size_t requests = 0, failed = 0;
  double seconds = 0;
  for (auto _ : state) {
    std::vector<std::vector<double>> latency(static_cast<size_t>(clients));
    std::vector<size_t> bad(static_cast<size_t>(clients), 0);
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::thread> threads;
    for (int c = 0; c < clients; ++c)
      threads.emplace_back([&, c] {
        httplib::Client client("127.0.0.1", srv.port);
        client.set_keep_alive(true);
        // As browsers do: without it a POST's body waits for the ACK of its header
        // (Nagle's algorithm against the server's delayed ACK), about 40 ms a request.
        client.set_tcp_nodelay(true);
        client.set_read_timeout(60);
        for (int q = 0; q < kQueriesPerClient; ++q) {
          const auto t0 = std::chrono::steady_clock::now();
          auto r = client.Post("/api/query", queries[static_cast<size_t>(q + c) % 3], "application/json");
          latency[static_cast<size_t>(c)].push_back(
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
          if (!r || r->status != 200) ++bad[static_cast<size_t>(c)];
          for (int k = 0; k < kCheapPerQuery; ++k) {
            auto g = client.Get(cheap[k]);
            if (!g || g->status >= 500) ++bad[static_cast<size_t>(c)];
          }
        }
      });
    for (std::thread& t : threads) t.join();
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    for (int c = 0; c < clients; ++c) {
      ms.insert(ms.end(), latency[static_cast<size_t>(c)].begin(), latency[static_cast<size_t>(c)].end());
      failed += bad[static_cast<size_t>(c)];
    }
    requests += static_cast<size_t>(clients) * kQueriesPerClient * (1 + kCheapPerQuery);
  }
  close(idle);
  if (failed > 0) state.SkipWithError((std::to_string(failed) + " requests failed").c_str());
  std::sort(ms.begin(), ms.end());
  auto at = [&](double q) { return ms.empty() ? 0.0 : ms[std::min(ms.size() - 1, static_cast<size_t>(q * ms.size()))]; };
  state.counters["requests_per_s"] = static_cast<double>(requests) / seconds;
  state.counters["queries_per_s"] = static_cast<double>(ms.size()) / seconds;
  state.counters["query_p50_ms"] = at(0.5);
  state.counters["query_p90_ms"] = at(0.9);
  state.counters["query_p99_ms"] = at(0.99);
  state.counters["query_max_ms"] = ms.empty() ? 0.0 : ms.back();
  state.counters["snapshots"] = static_cast<double>(srv.snapshots);
}
// {0: the sample, 1: the corpus} x clients.
BENCHMARK(BM_ServerLoad)
    ->ArgsProduct({{0, 1}, {1, 8, 16}})
    ->ArgNames({"corpus", "clients"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
