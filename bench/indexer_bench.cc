// Indexer throughput: parsing, parsing plus forward kinematics, whole-collection indexing
// and the scale corpus's copies, in frames per second. Runs on ../shared/mocap when it is there, else on data/sample.

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <thread>

#include "bench/corpus.h"
#include "indexer/augment.h"
#include "indexer/builder.h"
#include "indexer/collection.h"
#include "indexer/readers.h"

namespace fs = std::filesystem;
using namespace s2m;

namespace {

using bench::corpus;

std::vector<indexer::MotionFile> amc_files() {
  indexer::IndexOptions opt;
  std::vector<indexer::Rejected> rejected;
  std::vector<indexer::MotionFile> out;
  for (auto& f : indexer::find_motion_files({corpus()}, opt, rejected))
    if (!f.skeleton.empty()) out.push_back(f);
  return out;
}

// One thread: read each AMC (and its ASF), run the source skeleton's forward kinematics
// on every frame, of every joint (the indexer poses only the joints it reads).
void BM_ParseAndForwardKinematics(benchmark::State& state) {
  const auto files = amc_files();
  int64_t frames = 0;
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  for (auto _ : state) {
    for (const auto& f : files) {
      const indexer::RawSkeleton sk = indexer::read_asf(f.skeleton);
      const indexer::RawClip clip = indexer::read_amc(f.motion, sk, f.skeleton.string(), 120);
      const indexer::RawPoser poser(clip.skeleton);
      for (int i = 0; i < clip.frame_count; ++i)
        poser.pose(clip.values.data() + static_cast<size_t>(i) * clip.skeleton.channel_count, pos, car);
      benchmark::DoNotOptimize(pos.data());
      frames += clip.frame_count;
    }
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ParseAndForwardKinematics)->Unit(benchmark::kMillisecond)->UseRealTime();

// One thread: the AMC reader alone (mapping, scanning, numbers), every file of the corpus.
void BM_ParseAmc(benchmark::State& state) {
  const auto files = amc_files();
  std::map<std::string, indexer::RawSkeleton> skeletons;
  for (const auto& f : files)
    if (!skeletons.count(f.skeleton.string())) skeletons.emplace(f.skeleton.string(), indexer::read_asf(f.skeleton));
  int64_t frames = 0, bytes = 0;
  for (auto _ : state) {
    for (const auto& f : files) {
      const indexer::RawClip clip =
          indexer::read_amc(f.motion, skeletons.at(f.skeleton.string()), f.skeleton.string(), 120);
      benchmark::DoNotOptimize(clip.values.data());
      frames += clip.frame_count;
      bytes += static_cast<int64_t>(std::filesystem::file_size(f.motion));
    }
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["bytes/s"] = benchmark::Counter(static_cast<double>(bytes), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ParseAmc)->Unit(benchmark::kMillisecond)->UseRealTime();

// The whole `index` pipeline (read, convert to the standard skeleton, resample,
// assemble) over the corpus with N worker threads.
void BM_IndexCollection(benchmark::State& state) {
  indexer::IndexOptions opt;
  opt.jobs = static_cast<int>(state.range(0));
  std::vector<indexer::Rejected> rejected;
  const auto files = indexer::find_motion_files({corpus()}, opt, rejected);
  int64_t frames = 0, snapshots = 0;
  for (auto _ : state) {
    const indexer::IndexResult r = indexer::index_files(files, opt, {});
    frames += r.frames_read;
    snapshots = static_cast<int64_t>(r.database.snapshots.size());
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["snapshots"] = static_cast<double>(snapshots);
}
BENCHMARK(BM_IndexCollection)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// `augment` (the scale corpus, docs/speed-and-scale.md): copies of every clip
// of the corpus indexed at every frame, the original included, with all cores.
void BM_Augment(benchmark::State& state) {
  indexer::IndexOptions opt;
  opt.resample.method = core::ResampleMethod::kTime;
  opt.resample.snapshot_rate = 120;
  std::vector<indexer::Rejected> rejected;
  const indexer::IndexResult base =
      indexer::index_files(indexer::find_motion_files({corpus()}, opt, rejected), opt, {});
  indexer::AugmentOptions a;
  a.factor = static_cast<int>(state.range(0));
  int64_t frames = 0;
  for (auto _ : state) {
    const indexer::AugmentResult r = indexer::augment(base.database, a, "corpus");
    frames += r.frames;
    benchmark::DoNotOptimize(r.database.snapshots.positions.data());
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Augment)->Arg(3)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
