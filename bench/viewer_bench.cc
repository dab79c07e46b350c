// Viewer throughput (issue 5): blending (output frames per second), BVH export, and
// rendering (frames per second of the preview, the mannequin + edge filter of the
// reference sheet, and whole files: mp4 video, GIF, reference sheet). On the sample
// collection, the clips every README run blends.

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "indexer/collection.h"
#include "viewer/blend.h"
#include "viewer/bvh_export.h"
#include "bench/corpus.h"
#include "viewer/render.h"
#include "app/timeline_io.h"
#include "viewer/timeline.h"

namespace fs = std::filesystem;
using namespace s2m;

namespace {

const core::Database& database() {
  static const core::Database db =
      bench::index_folder(fs::path(S2M_SOURCE_DIR) / "data" / "sample", indexer::IndexOptions{});
  return db;
}

// Four ranges, two transitions and a gap: every kind of seam.
std::vector<viewer::ResolvedRange> ranges(double fps) {
  viewer::Timeline t;
  for (const char* s : {"walk:0-2.5", "run:0.2-1.6", "jump:0.3-2.0@3.6", "walk:0.5-2.5"})
    t.ranges.push_back(app::parse_clip_range(s));
  return viewer::resolve_timeline(t, database().motion, fps, 0.4);
}

const viewer::Animation& animation() {
  static const viewer::Animation a = [] {
    viewer::BlendOptions opt;
    return viewer::blend(database().motion, ranges(30), opt);
  }();
  return a;
}

void BM_Blend(benchmark::State& state) {
  const double fps = static_cast<double>(state.range(0));
  const auto r = ranges(fps);
  viewer::BlendOptions opt;
  opt.fps = fps;
  int64_t frames = 0;
  for (auto _ : state) {
    const viewer::Animation a = viewer::blend(database().motion, r, opt);
    benchmark::DoNotOptimize(a.rotations.data());
    frames += a.frame_count();
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Blend)->Arg(30)->Arg(120)->Unit(benchmark::kMillisecond);

void BM_BvhExport(benchmark::State& state) {
  const viewer::Animation& a = animation();
  int64_t frames = 0;
  for (auto _ : state) {
    const std::string s = viewer::format_bvh(a);
    benchmark::DoNotOptimize(s.data());
    frames += a.frame_count();
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BvhExport)->Unit(benchmark::kMillisecond);

// One preview frame drawn into memory (floor, trail, capsules, labels), 640x480 or 1280x720.
void BM_RenderFrame(benchmark::State& state) {
  const viewer::Animation& a = animation();
  const viewer::FigureRenderer r(a, viewer::RenderOptions{});
  const cv::Size size(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  cv::Mat img;
  int f = 0;
  for (auto _ : state) {
    r.draw(f, img, size);
    benchmark::DoNotOptimize(img.data);
    f = (f + 1) % a.frame_count();
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderFrame)->Args({640, 480})->Args({1280, 720})->Unit(benchmark::kMillisecond);

// The reference sheet's per-key-frame work before the pencil: mannequin and Canny.
void BM_RenderMannequinEdges(benchmark::State& state) {
  const viewer::Animation& a = animation();
  const viewer::FigureRenderer r(a, viewer::RenderOptions{});
  cv::Mat gray, edges;
  int f = 0;
  for (auto _ : state) {
    r.draw_mannequin(f, gray, {360, 460});
    cv::Canny(gray, edges, 20, 60);
    benchmark::DoNotOptimize(edges.data);
    f = (f + 1) % a.frame_count();
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderMannequinEdges)->Unit(benchmark::kMillisecond);

// Whole files, encoding and writing included.
void BM_RenderFile(benchmark::State& state) {
  const viewer::Animation& a = animation();
  const fs::path dir = fs::temp_directory_path();
  viewer::RenderOptions opt;
  int64_t frames = 0;
  const int kind = static_cast<int>(state.range(0));
  for (auto _ : state) {
    if (kind == 0) {
      frames += viewer::render_video(a, dir / "s2m-bench.mp4", opt);
    } else if (kind == 1) {
      frames += viewer::render_gif(a, dir / "s2m-bench.gif", opt);
    } else {
      opt.width = viewer::kA4Width150;
      opt.height = viewer::kA4Height150;
      frames += viewer::render_reference_sheet(a, dir / "s2m-bench.png", opt, 9);
    }
  }
  for (const char* f : {"s2m-bench.mp4", "s2m-bench.gif", "s2m-bench.png"}) fs::remove(dir / f);
  state.SetLabel(kind == 0 ? "mp4 640x480" : kind == 1 ? "gif 640x480" : "reference sheet A4, 9 key frames");
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderFile)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
