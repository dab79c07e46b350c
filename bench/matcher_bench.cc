// Pose-matching speed: the literal reference, the CPU backend and the Vulkan backend on
// the same database and queries, reported as snapshots per second and milliseconds per
// query. The database holds every frame of ../shared/mocap (discrete-time resampling at
// the capture rate), as the engine issue asks; without the corpus, data/sample.
// Upload (building the matcher) is timed apart from matching.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <functional>

#include "bench/corpus.h"
#include "engine/match/cpu/cpu_matcher.h"
#include "engine/match/cpu/kernel.h"
#include "engine/match/pose_math.h"
#include "engine/match/reference_matcher.h"
#include "engine/match/scored.h"
#include "engine/match/vulkan/vulkan_matcher.h"
#include "engine/sketch/query.h"
#include "eval/eval.h"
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

// CPU time of the whole process (every thread), milliseconds: on a shared machine it
// shows the work a query costs when the wall clock also holds other people's load.
double process_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

using MatchFn = std::function<engine::MatchResults(const engine::Sketch2D&, int, const engine::MatchOptions&)>;

// The key poses of data/sketches (drawn by hand, unlike the jittered snapshots of queries()).
std::vector<engine::Sketch2D> example_sketches() {
  std::vector<std::filesystem::path> files;
  for (const auto& e : fs::directory_iterator(fs::path(S2M_SOURCE_DIR) / "data" / "sketches"))
    files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<engine::Sketch2D> out;
  for (const auto& f : files)
    for (const engine::KeyPose& pose : engine::read_query(f.string()).poses) out.push_back(pose.skeleton);
  return out;
}

void run_fn(benchmark::State& state, const MatchFn& match, const std::string& label, engine::Cost cost,
            const engine::Matcher* cpu = nullptr, bool drawn = false) {
  const auto qs = drawn ? example_sketches() : queries(8);
  engine::MatchOptions opt;
  opt.cost = cost;
  size_t i = 0;
  double ms = 0, cpu_ms = 0, searched = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = process_cpu_ms();
    const engine::MatchResults r = match(qs[i++ % qs.size()], 10, opt);
    benchmark::DoNotOptimize(r.snapshot.data());
    cpu_ms += process_cpu_ms() - cpu_start;
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (cpu) searched += static_cast<double>(engine::cpu_last_searched(*cpu));
  }
  const double n = static_cast<double>(database().snapshots.size());
  state.counters["snapshots"] = n;
  state.counters["snapshots/s"] = benchmark::Counter(n * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["ms/query"] = benchmark::Counter(ms, benchmark::Counter::kAvgIterations);
  state.counters["cpu_ms/query"] = benchmark::Counter(cpu_ms, benchmark::Counter::kAvgIterations);
  if (cpu) state.counters["searched"] = benchmark::Counter(searched / n, benchmark::Counter::kAvgIterations);
  state.SetLabel(label);
}

void run(benchmark::State& state, const engine::Matcher& m, engine::Cost cost, bool drawn = false) {
  run_fn(
      state, [&](const engine::Sketch2D& s, int k, const engine::MatchOptions& o) { return m.match(s, k, o); },
      m.name(), cost, &m, drawn);
}

void BM_Reference(benchmark::State& state) {
  static const auto m = engine::make_reference_matcher(database().snapshots, database().motion.clips.size());
  run(state, *m, static_cast<engine::Cost>(state.range(0)));
}
const engine::Matcher& cpu_matcher() {
  static const auto m = engine::make_cpu_matcher(database().snapshots, database().motion.clips.size());
  return *m;
}
// match(): for the default cost, bounds first and the full camera search only where a
// bound reaches the k-th best ("searched" is the share of snapshots searched in full).
void BM_Cpu(benchmark::State& state) { run(state, cpu_matcher(), static_cast<engine::Cost>(state.range(0))); }
void exhaustive(benchmark::State& state, engine::Cost cost, bool drawn = false) {
  const engine::Matcher& m = cpu_matcher();
  const size_t clips = database().motion.clips.size();
  run_fn(
      state,
      [&](const engine::Sketch2D& s, int k, const engine::MatchOptions& o) {
        return engine::select_top_k(m.score_all(s, o), database().snapshots, clips, k, o.per_clip);
      },
      m.name() + " exhaustive", cost, nullptr, drawn);
}
// Every snapshot searched in full (score_all, then the top k): what match() did before
// the bounds, and still the pass several key poses use.
void BM_CpuExhaustive(benchmark::State& state) { exhaustive(state, static_cast<engine::Cost>(state.range(0))); }
// The case: every frame of ../shared/mocap (about 155k snapshots), both ways;
// range(1) 0: the jittered snapshots of queries(), 1: the hand-drawn data/sketches.
void BM_CpuCorpus(benchmark::State& state) {
  if (!bench::corpus_is_shared()) {
    state.SkipWithError(
        "skipped: ../shared/mocap is absent (set S2M_SHARED_MOCAP at configure time); this case "
        "needs its 155k snapshots");
    return;
  }
  const bool drawn = state.range(1) != 0;
  if (state.range(0) != 0) {
    run(state, cpu_matcher(), engine::Cost::kPoints, drawn);
  } else {
    exhaustive(state, engine::Cost::kPoints, drawn);
  }
}

using cpu_blocks_t = engine::cpu::Blocks;
const cpu_blocks_t& cpu_blocks() {
  static const cpu_blocks_t blocks = engine::cpu::make_blocks(database().snapshots);
  return blocks;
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

// The parts of match()'s pruning on one thread, per snapshot: the bound of every block
// (range 1), and the whitening of every snapshot's scatter that the first query of a
// set of drawn joints builds (range 0; kernel.h, Whitening).
void BM_CpuBoundPass(benchmark::State& state) {
  const cpu_blocks_t& blocks = cpu_blocks();
  const engine::PreparedSketch p = engine::prepare_sketch(queries(1)[0], engine::Cost::kPoints);
  std::vector<engine::cpu::Whitening> whitening(blocks.size());
  engine::cpu::best_invert()(blocks.data(), blocks.size(), p.weight[0].data(), whitening.data());
  const engine::cpu::Whitening* w[4] = {whitening.data(), whitening.data(), whitening.data(), whitening.data()};
  std::vector<engine::cpu::BlockBound> out(blocks.size());
  double ns = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    if (state.range(0) == 0)
      engine::cpu::best_invert()(blocks.data(), blocks.size(), p.weight[0].data(), whitening.data());
    else
      engine::cpu::best_bound()(blocks.data(), w, blocks.size(), p, out.data());
    ns += std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - start).count();
    benchmark::DoNotOptimize(out.data());
    benchmark::DoNotOptimize(whitening.data());
  }
  state.counters["ns/snapshot"] =
      ns / static_cast<double>(state.iterations()) / static_cast<double>(blocks.size() * engine::cpu::kLanes);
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
BENCHMARK(BM_CpuExhaustive)->Arg(kPoints)->Unit(benchmark::kMillisecond)->UseRealTime();
// pruned 1: match() with bounds, 0: exhaustive; drawn 1: data/sketches. Default cost.
BENCHMARK(BM_CpuCorpus)
    ->ArgNames({"pruned", "drawn"})
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Vulkan)->Arg(kPoints)->Arg(kAngle)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CpuBoundPass)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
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
