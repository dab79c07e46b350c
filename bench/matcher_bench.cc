// Pose-matching speed: the literal reference, the CPU backend and the Vulkan backend on
// the same database and queries, reported as snapshots per second and milliseconds per
// query. The database holds every frame of ../shared/mocap (discrete-time resampling at
// the capture rate), as the engine issue asks; without the corpus, data/sample.
// Upload (building the matcher) is timed apart from matching.

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "engine/cpu/cpu_matcher.h"
#include "engine/eval.h"
#include "engine/reference_matcher.h"
#include "engine/vulkan/vulkan_matcher.h"
#include "bench/corpus.h"
#include "indexer/collection.h"

namespace fs = std::filesystem;
using namespace s2m;

namespace {

const core::Database& database() {
  static const core::Database db = [] {
    indexer::IndexOptions opt;
    opt.resample.method = core::ResampleMethod::kTime;
    opt.resample.snapshot_rate = 120;  // every frame
    return bench::index_corpus(opt);
  }();
  return db;
}

std::vector<engine::Sketch2D> queries(int n) {
  std::vector<engine::Sketch2D> out;
  for (int i = 0; i < n; ++i) out.push_back(engine::make_eval_query(database().snapshots, 42, i, 0.02, -1, 0).sketch);
  return out;
}

void run(benchmark::State& state, const engine::Matcher& m, engine::Cost cost) {
  const auto qs = queries(8);
  engine::MatchOptions opt;
  opt.cost = cost;
  size_t i = 0;
  double ms = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    const engine::MatchResults r = m.match(qs[i++ % qs.size()], 10, opt);
    benchmark::DoNotOptimize(r.snapshot.data());
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  const double n = static_cast<double>(database().snapshots.size());
  state.counters["snapshots"] = n;
  state.counters["snapshots/s"] = benchmark::Counter(n * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["ms/query"] = benchmark::Counter(ms, benchmark::Counter::kAvgIterations);
  state.SetLabel(m.name());
}

void BM_Reference(benchmark::State& state) {
  static const auto m = engine::make_reference_matcher(database().snapshots, database().motion.clips.size());
  run(state, *m, static_cast<engine::Cost>(state.range(0)));
}
void BM_Cpu(benchmark::State& state) {
  static const auto m = engine::make_cpu_matcher(database().snapshots, database().motion.clips.size());
  run(state, *m, static_cast<engine::Cost>(state.range(0)));
}

std::unique_ptr<engine::Matcher>& vulkan() {
  static std::unique_ptr<engine::Matcher> m;
  return m;
}
void BM_Vulkan(benchmark::State& state) {
  if (!vulkan()) {
    state.SkipWithError("no Vulkan device");
    return;
  }
  run(state, *vulkan(), static_cast<engine::Cost>(state.range(0)));
}

// Building a matcher: the CPU backend's re-layout, the Vulkan backend's upload.
void BM_CpuSetup(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(engine::make_cpu_matcher(database().snapshots, database().motion.clips.size()));
}
void BM_VulkanUpload(benchmark::State& state) {
  for (auto _ : state) {
    try {
      benchmark::DoNotOptimize(engine::make_vulkan_matcher(database().snapshots, database().motion.clips.size()));
    } catch (const std::exception& e) {
      state.SkipWithError(e.what());
      return;
    }
  }
}

constexpr int kPoints = static_cast<int>(engine::Cost::kPoints);
constexpr int kAngle = static_cast<int>(engine::Cost::kAngle);
BENCHMARK(BM_Reference)->Arg(kPoints)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK(BM_Cpu)->Arg(kPoints)->Arg(kAngle)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Vulkan)->Arg(kPoints)->Arg(kAngle)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CpuSetup)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_VulkanUpload)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace

int main(int argc, char** argv) {
  database();
  try {
    vulkan() = engine::make_vulkan_matcher(database().snapshots, database().motion.clips.size());
    std::fprintf(stderr, "vulkan device: %s\n", vulkan()->name().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "note: no Vulkan backend: %s\n", e.what());
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  vulkan().reset();
  benchmark::Shutdown();
}
