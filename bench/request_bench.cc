// What one sketch-pad query costs (POST /api/query without the socket: the request
// parsed, searched and written as JSON, app/server_api.h and app/result_json.h), by what
// a request can grow: key poses, curves, points per stroke, points per curve. The
// server's request limits (app/server_api.h, docs/api.md) are sized from these.
// The CPU backend on ../shared/mocap (without it, data/sample), default resampling.

#include <benchmark/benchmark.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/matching.h"
#include "app/result_json.h"
#include "app/server_api.h"
#include "bench/corpus.h"
#include "engine/search/collection.h"
#include "engine/sketch/query.h"

using namespace s2m;
using nlohmann::json;

namespace {

const core::Database& database() {
  static const core::Database db = bench::index_corpus(indexer::IndexOptions{});
  return db;
}

const engine::Collection& collection() {
  static const engine::Collection c = [] {
    app::EngineArgs e;
    e.backend = "cpu";
    return engine::Collection(database(), "corpus", app::searcher_options(e, engine::SearchRequest::kMaxTop));
  }();
  return c;
}

json sketch(const char* name) {
  std::ifstream in(std::filesystem::path(S2M_SOURCE_DIR) / "data" / "sketches" / name);
  return json::parse(in);
}

// A polyline through `points`, resampled to `n` points evenly along each segment.
json densify(const json& points, size_t n) {
  json out = json::array();
  const size_t segments = points.size() - 1;
  for (size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / static_cast<double>(n - 1) * static_cast<double>(segments);
    const size_t s = std::min(static_cast<size_t>(t), segments - 1);
    const double f = t - static_cast<double>(s);
    out.push_back({points[s][0].get<double>() * (1 - f) + points[s + 1][0].get<double>() * f,
                   points[s][1].get<double>() * (1 - f) + points[s + 1][1].get<double>() * f});
  }
  return out;
}

// The request as the server handles it, past its limits (parse_query_request would
// refuse those): parsed, searched with the server's defaults, written as JSON. The
// answer's size keeps the work from being elided.
void run(benchmark::State& state, const json& body) {
  collection();  // indexing and the matcher's set-up are not the request's
  const std::string text = body.dump();
  size_t bytes = 0;
  for (auto _ : state) {
    const engine::Query query = engine::parse_query(json::parse(text), "query");
    const engine::SearchRequest request;
    const engine::SearchResult r = collection().search(query, request);
    bytes += app::search_json(collection(), query, request, r, true).dump().size();
  }
  benchmark::DoNotOptimize(bytes);
  state.counters["request_bytes"] = static_cast<double>(text.size());
  state.counters["snapshots"] = static_cast<double>(database().snapshots.size());
}

// n copies of walk.json's pose, 0.3 s apart.
void BM_QueryKeyPoses(benchmark::State& state) {
  json q = sketch("walk.json");
  const json pose = q["poses"][0];
  q["poses"] = json::array();
  for (int64_t i = 0; i < state.range(0); ++i) {
    json p = pose;
    p["time"] = 0.3 * static_cast<double>(i);
    q["poses"].push_back(p);
  }
  run(state, q);
}
BENCHMARK(BM_QueryKeyPoses)->Arg(1)->Arg(2)->Arg(4)->Arg(8)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);

// walk.json with n copies of walk_with_hand_curve.json's right-hand trajectory.
void BM_QueryCurves(benchmark::State& state) {
  json q = sketch("walk_with_hand_curve.json");
  const json curve = q["curves"][0];
  q["curves"] = json::array();
  for (int64_t i = 0; i < state.range(0); ++i) q["curves"].push_back(curve);
  run(state, q);
}
BENCHMARK(BM_QueryCurves)->Arg(1)->Arg(2)->Arg(4)->Arg(8)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);

// walk.json with every one of its six strokes redrawn with n points.
void BM_QueryStrokePoints(benchmark::State& state) {
  json q = sketch("walk.json");
  for (json& s : q["poses"][0]["strokes"]) s["points"] = densify(s["points"], static_cast<size_t>(state.range(0)));
  run(state, q);
}
BENCHMARK(BM_QueryStrokePoints)->Arg(16)->Arg(1000)->Arg(5000)->Arg(20000)->Unit(benchmark::kMillisecond);

// One trajectory curve of n points.
void BM_QueryCurvePoints(benchmark::State& state) {
  json q = sketch("walk_with_hand_curve.json");
  q["curves"][0]["points"] = densify(q["curves"][0]["points"], static_cast<size_t>(state.range(0)));
  run(state, q);
}
BENCHMARK(BM_QueryCurvePoints)->Arg(16)->Arg(1000)->Arg(5000)->Arg(20000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
