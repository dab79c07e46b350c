// Curve-matching speed (section 3.4.2.1, Algorithm 4): one drawn trajectory against a
// window of every clip of ../shared/mocap (without the corpus, data/sample), on the CPU
// backend and the Vulkan backend, reported as candidates (sub-windows encoded and
// compared) per second and milliseconds per query. Arg 1 searches sub-windows through
// the matched time, as a query does (combine.h); Arg 0 every sub-window of the window,
// the most work a window can be. Building the tracks and uploading them are timed apart.

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <random>

#include "bench/corpus.h"
#include "engine/match/curve.h"
#include "engine/match/curve_matcher.h"
#include "engine/match/vulkan/vulkan_curve_matcher.h"
#include "eval/eval.h"
#include "indexer/collection.h"

namespace fs = std::filesystem;
using namespace s2m;

namespace {

const core::Database& database() {
  // The default resampling: curves read the motion, not the snapshots.
  static const core::Database db = bench::index_corpus(indexer::IndexOptions{});
  return db;
}

const engine::JointTracks& tracks() {
  static const engine::JointTracks t = engine::build_joint_tracks(database().motion);
  return t;
}

// Queries as `query` makes them: a drawn right-hand trajectory of a second (an eval
// query's), and one window of +-1 s per clip around a random time, seen by a random camera.
struct CurveQuery {
  engine::CurveCode drawn;
  std::vector<engine::TrajectoryWindow> windows;
  int64_t candidates = 0;
};

const std::vector<CurveQuery>& queries(bool anchored) {
  static std::vector<CurveQuery> out[2];
  std::vector<CurveQuery>& qs = out[anchored];
  if (!qs.empty()) return qs;
  const core::Database& db = database();
  const std::vector<int32_t> lengths = engine::sub_window_lengths(61);
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(0, 1);
  for (int i = 0; i < 8; ++i) {
    CurveQuery q;
    const engine::EvalQuery e = engine::make_eval_query(db.snapshots, 42, i, 0.02, -1, 0);
    q.drawn = engine::encode_drawn_curve(engine::make_eval_curve(db, tracks(), e, 42, i, core::kRightHand, 1.0, 0.02));
    for (size_t c = 0; c < db.motion.clips.size(); ++c) {
      const int32_t n = tracks().count[c];
      if (n < 2) continue;
      engine::TrajectoryWindow w;
      w.clip = static_cast<int32_t>(c);
      w.joint = core::kRightHand;
      const int32_t mid = static_cast<int32_t>(u(rng) * static_cast<float>(n - 1));
      w.first = std::max(0, mid - 30);
      w.count = std::min(n - 1, mid + 30) - w.first + 1;
      w.anchor = anchored ? mid - w.first : -1;
      w.camera = engine::camera_axes(u(rng) * 6.2832f, u(rng) * 0.8f);
      q.candidates += engine::sub_window_count(lengths, w.count, w.anchor);
      q.windows.push_back(w);
    }
    qs.push_back(std::move(q));
  }
  return qs;
}

void run(benchmark::State& state, const engine::CurveMatcher& m) {
  const bool anchored = state.range(0) != 0;
  const auto& qs = queries(anchored);
  const std::vector<int32_t> lengths = engine::sub_window_lengths(61);
  size_t i = 0;
  int64_t candidates = 0;
  for (auto _ : state) {
    const CurveQuery& q = qs[i++ % qs.size()];
    const std::vector<engine::TrajectoryHit> hits = m.match(q.drawn, q.windows, lengths);
    benchmark::DoNotOptimize(hits.data());
    candidates += q.candidates;
  }
  state.counters["windows"] = static_cast<double>(qs[0].windows.size());
  state.counters["candidates/query"] = static_cast<double>(qs[0].candidates);
  state.counters["candidates/s"] = benchmark::Counter(static_cast<double>(candidates), benchmark::Counter::kIsRate);
  state.counters["ms/query"] = benchmark::Counter(static_cast<double>(state.iterations()) * 1e-3,
                                                  benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.SetLabel(m.name() + (anchored ? ", through the pose's time" : ", every sub-window"));
}

void BM_CurveCpu(benchmark::State& state) {
  static const auto m = engine::make_cpu_curve_matcher(tracks());
  run(state, *m);
}

std::unique_ptr<engine::CurveMatcher>& vulkan() {
  static std::unique_ptr<engine::CurveMatcher> m;
  return m;
}
void BM_CurveVulkan(benchmark::State& state) {
  if (!vulkan()) {
    state.SkipWithError("no Vulkan device");
    return;
  }
  run(state, *vulkan());
}

// Resampling every joint of every clip at 30 per second (forward kinematics), once per database.
void BM_CurveTracks(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(engine::build_joint_tracks(database().motion).positions.data());
  state.counters["samples"] = static_cast<double>(tracks().total);
}
// The Vulkan curve matcher's one-time upload of the tracks.
void BM_CurveVulkanUpload(benchmark::State& state) {
  for (auto _ : state) {
    try {
      benchmark::DoNotOptimize(engine::make_vulkan_curve_matcher(tracks()));
    } catch (const std::exception& e) {
      state.SkipWithError(e.what());
      return;
    }
  }
}

BENCHMARK(BM_CurveCpu)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CurveVulkan)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CurveTracks)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_CurveVulkanUpload)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace

int main(int argc, char** argv) {
  tracks();
  try {
    vulkan() = engine::make_vulkan_curve_matcher(tracks());
    std::fprintf(stderr, "vulkan device: %s\n", vulkan()->name().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "note: no Vulkan backend: %s\n", e.what());
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  vulkan().reset();
  benchmark::Shutdown();
}
