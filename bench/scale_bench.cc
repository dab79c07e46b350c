// Query cost at scale: the exhaustive CPU and Vulkan searches and the ANN candidate
// stage over one database named by S2M_SCALE_DB (a scale corpus from
// scripts/make-scale-corpus.sh; its ANN index beside it as <db>.ann). Every case
// skips, saying why, when the database (or the index, or a Vulkan device) is absent.
// Queries: S2M_SCALE_QUERIES (default 16) drawn as eval draws them (seed 1, jitter
// 0.02 of the figure's height); the ANN cases report recall, the share of the
// exhaustive top 10 clips they return, next to their time.
//   S2M_SCALE_DB=/work/scale/scale-7.db build/bench/s2m_bench_scale

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <set>
#include <string>

#include "core/database.h"
#include "engine/match/ann.h"
#include "engine/match/cpu/cpu_matcher.h"
#include "engine/match/matcher.h"
#include "engine/match/scored.h"
#include "eval/eval.h"

namespace {

using namespace s2m;

double rss_mb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  return 0;
}

struct Scale {
  std::string path, error;
  std::unique_ptr<core::Database> db;
  std::vector<engine::EvalQuery> queries;
  std::vector<std::set<int32_t>> exact_top;  // [query]: the exhaustive top 10 clips
  std::shared_ptr<const engine::AnnIndex> ann;
  std::string ann_error;
  double ann_load_s = 0, db_rss_mb = 0;
};

std::set<int32_t> clips_of(const core::SnapshotDb& db, const engine::MatchResults& r) {
  std::set<int32_t> out;
  for (size_t i = 0; i < r.size(); ++i)
    if (r.snapshot[i] >= 0) out.insert(db.clip[static_cast<size_t>(r.snapshot[i])]);
  return out;
}

Scale& scale() {
  static Scale s = [] {
    Scale s;
    const char* p = std::getenv("S2M_SCALE_DB");
    if (!p || !*p) {
      s.error = "S2M_SCALE_DB is not set (make a corpus with scripts/make-scale-corpus.sh FACTOR DIR)";
      return s;
    }
    s.path = p;
    try {
      s.db = std::make_unique<core::Database>(core::read_database(s.path));
    } catch (const std::exception& e) {
      s.error = e.what();
      return s;
    }
    s.db_rss_mb = rss_mb();
    const char* nq = std::getenv("S2M_SCALE_QUERIES");
    const int queries = nq ? std::max(1, std::atoi(nq)) : 16;
    for (int i = 0; i < queries; ++i) s.queries.push_back(engine::make_eval_query(s.db->snapshots, 1, i, 0.02, -1, 0));
    std::fprintf(stderr, "%s: %zu snapshots, %zu clips; %.0f MB resident after reading it\n", s.path.c_str(),
                 s.db->snapshots.size(), s.db->motion.clips.size(), s.db_rss_mb);
    try {
      const auto start = std::chrono::steady_clock::now();
      s.ann = std::make_shared<const engine::AnnIndex>(engine::AnnIndex::load(engine::ann_path(s.path), s.db->snapshots));
      s.ann_load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::fprintf(stderr, "ANN index: %s, %d views, %.0f MB, loaded in %.2f s\n", engine::to_string(s.ann->params().algorithm),
                   s.ann->params().views(), s.ann->memory_bytes() / 1e6, s.ann_load_s);
    } catch (const std::exception& e) {
      s.ann_error = e.what();
    }
    return s;
  }();
  return s;
}

// The exhaustive top 10 of every query, by the CPU backend (computed once).
const std::vector<std::set<int32_t>>& exact_top() {
  Scale& s = scale();
  if (s.exact_top.empty()) {
    const auto cpu = engine::make_cpu_matcher(s.db->snapshots, s.db->motion.clips.size());
    for (const engine::EvalQuery& q : s.queries) s.exact_top.push_back(clips_of(s.db->snapshots, cpu->match(q.sketch, 10, {})));
  }
  return s.exact_top;
}

void run_queries(benchmark::State& state, const engine::Matcher& m, bool recall) {
  Scale& s = scale();
  size_t q = 0;
  double found = 0, asked = 0;
  for (auto _ : state) {
    const engine::MatchResults r = m.match(s.queries[q].sketch, 10, {});
    if (recall) {
      state.PauseTiming();
      const std::set<int32_t> got = clips_of(s.db->snapshots, r);
      for (int32_t c : exact_top()[q]) found += got.count(c);
      asked += static_cast<double>(exact_top()[q].size());
      state.ResumeTiming();
    }
    q = (q + 1) % s.queries.size();
  }
  const double n = static_cast<double>(s.db->snapshots.size());
  state.counters["snapshots"] = n;
  state.counters["snapshots/s"] = benchmark::Counter(n * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["rss_MB"] = rss_mb();
  if (recall) state.counters["recall"] = asked > 0 ? found / asked : 0;
  state.SetLabel(m.name());
}

bool ready(benchmark::State& state) {
  if (!scale().error.empty()) {
    state.SkipWithError(scale().error.c_str());
    return false;
  }
  return true;
}

// The first query of a set of drawn joints also whitens every snapshot's scatter for
// them (kernel.h, Whitening), which later queries reuse: it is timed apart, as
// first_query_ms.
void BM_ScaleCpu(benchmark::State& state) {
  if (!ready(state)) return;
  const auto m = engine::make_cpu_matcher(scale().db->snapshots, scale().db->motion.clips.size());
  const auto start = std::chrono::steady_clock::now();
  m->match(scale().queries[0].sketch, 10, {});
  state.counters["first_query_ms"] =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  size_t searched = 0;
  for (const engine::EvalQuery& q : scale().queries) {
    m->match(q.sketch, 10, {});
    searched += engine::cpu_last_searched(*m);
  }
  state.counters["searched"] = static_cast<double>(searched) / static_cast<double>(scale().queries.size());
  run_queries(state, *m, false);
}

// Every snapshot searched in full (score_all, then the top k): what the pruned match()
// of BM_ScaleCpu returns, bit for bit, without its bounds.
void BM_ScaleCpuExhaustive(benchmark::State& state) {
  if (!ready(state)) return;
  const core::Database& db = *scale().db;
  const auto m = engine::make_cpu_matcher(db.snapshots, db.motion.clips.size());
  size_t q = 0;
  for (auto _ : state) {
    const engine::MatchResults r = engine::select_top_k(m->score_all(scale().queries[q].sketch, {}), db.snapshots,
                                                        db.motion.clips.size(), 10, true);
    benchmark::DoNotOptimize(r.snapshot.data());
    q = (q + 1) % scale().queries.size();
  }
  state.counters["snapshots"] = static_cast<double>(db.snapshots.size());
  state.SetLabel(m->name() + " exhaustive");
}

void BM_ScaleVulkan(benchmark::State& state) {
  if (!ready(state)) return;
  std::unique_ptr<engine::Matcher> m;
  try {
    m = engine::make_matcher(scale().db->snapshots, scale().db->motion, engine::Backend::kVulkan, nullptr, 10);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  run_queries(state, *m, false);
}

// Arg: nearest descriptors per labelling; checks are 4 times that.
void BM_ScaleAnn(benchmark::State& state) {
  if (!ready(state)) return;
  if (!scale().ann) {
    state.SkipWithError(scale().ann_error.c_str());
    return;
  }
  engine::AnnSearch search;
  search.neighbours = static_cast<int>(state.range(0));
  search.checks = 4 * search.neighbours;
  exact_top();
  const auto m = engine::make_ann_matcher(scale().db->snapshots, scale().db->motion.clips.size(), scale().ann, search,
                                          engine::make_cpu_matcher(scale().db->snapshots, scale().db->motion.clips.size()));
  size_t candidates = 0;
  for (const engine::EvalQuery& q : scale().queries) candidates += scale().ann->candidates(q.sketch, search).size();
  run_queries(state, *m, true);
  state.counters["candidates"] = static_cast<double>(candidates) / scale().queries.size();
  state.counters["index_MB"] = scale().ann->memory_bytes() / 1e6;
  state.counters["load_s"] = scale().ann_load_s;
}

BENCHMARK(BM_ScaleCpu)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_ScaleCpuExhaustive)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_ScaleVulkan)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_ScaleAnn)->Arg(250)->Arg(1000)->Arg(4000)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
