// A drawing on paper as a query (engine/image_strokes.h): what reading an image costs,
// and how often the image query finds what the JSON query of the same sketch finds.
//   BM_TraceStrokes/F     decoded image -> strokes (ink, thinning, graph), figure F
//   BM_ImageQuery/F       PNG bytes -> decoded -> strokes -> parts -> search, end to end
//   BM_JsonQuery/F        the same sketch's JSON query searched, the baseline
//   BM_Agreement          kVariants pencil drawings per sketch (tests/pencil.h, seeds 1..),
//                         counters: agree_top1 (the same top clip as the JSON query),
//                         json_top1_in_top5 (the JSON's top clip among the image's first 5),
//                         strokes_ok (as many strokes read as drawn), failed (an error)
// The database is ../shared/mocap when present, else data/sample; the CPU backend.

#include <benchmark/benchmark.h>

#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "bench/corpus.h"
#include "core/error.h"
#include "engine/image_strokes.h"
#include "engine/search.h"
#include "tests/pencil.h"

namespace {

using namespace s2m;

constexpr int kVariants = 50;

const std::vector<testing::SketchFigure>& figures() {
  static const auto f = testing::sketch_figures(std::string(S2M_SOURCE_DIR) + "/data/sketches");
  return f;
}

const engine::Searcher& searcher() {
  static const core::Database db = bench::index_corpus(indexer::IndexOptions{});
  static const engine::Searcher s(db, [] {
    engine::SearcherOptions o;
    o.backend = engine::Backend::kCpu;
    return o;
  }());
  return s;
}

std::vector<int> top_clips(const engine::Query& q, int k) {
  engine::SearchRequest r;
  r.top = k;
  std::vector<int> out;
  const engine::SearchResult result = searcher().search(q, r);
  for (const auto& h : result.poses.at(0).hits) out.push_back(h.clip);
  return out;
}

cv::Mat drawing(size_t figure, uint32_t seed) {
  const auto& f = figures()[figure];
  return testing::draw_pencil(f.strokes, f.query.width, f.query.height, testing::pencil_style(seed));
}

void BM_TraceStrokes(benchmark::State& state) {
  const size_t f = static_cast<size_t>(state.range(0));
  const cv::Mat image = drawing(f, 1);
  for (auto _ : state) benchmark::DoNotOptimize(engine::trace_strokes(image, "bench"));
  state.SetLabel(figures()[f].name + " " + std::to_string(image.cols) + "x" + std::to_string(image.rows));
}

void BM_ImageQuery(benchmark::State& state) {
  const size_t f = static_cast<size_t>(state.range(0));
  std::vector<uchar> png;
  cv::imencode(".png", drawing(f, 1), png);
  const std::string bytes(png.begin(), png.end());
  searcher();  // indexing and the matcher's set-up are not the query's
  for (auto _ : state) {
    const cv::Mat image = engine::decode_image(bytes, "bench");
    const engine::Query q = engine::image_query(engine::trace_strokes(image, "bench"), "bench");
    benchmark::DoNotOptimize(top_clips(q, 10));
  }
  state.SetLabel(figures()[f].name + ", " + searcher().matcher().name() + " backend, " +
                 std::to_string(searcher().database().snapshots.size()) + " snapshots");
}

void BM_JsonQuery(benchmark::State& state) {
  const size_t f = static_cast<size_t>(state.range(0));
  searcher();
  for (auto _ : state) benchmark::DoNotOptimize(top_clips(figures()[f].query, 10));
  state.SetLabel(figures()[f].name);
}

void BM_Agreement(benchmark::State& state) {
  searcher();
  double same = 0, in_top5 = 0, strokes_ok = 0, failed = 0, n = 0;
  for (auto _ : state) {
    for (size_t f = 0; f < figures().size(); ++f) {
      const int want = top_clips(figures()[f].query, 1).at(0);
      int f_same = 0;
      for (uint32_t seed = 1; seed <= kVariants; ++seed) {
        ++n;
        try {
          const engine::ImageStrokes t = engine::trace_strokes(drawing(f, seed), "variant");
          strokes_ok += t.strokes.size() == figures()[f].strokes.size();
          const std::vector<int> got = top_clips(engine::image_query(t, "variant"), 5);
          same += got.at(0) == want, f_same += got.at(0) == want;
          for (int c : got) in_top5 += c == want;
        } catch (const core::InputError& e) {
          ++failed;
          std::fprintf(stderr, "%s seed %u: %s\n", figures()[f].name.c_str(), seed, e.what());
        }
      }
      std::fprintf(stderr, "%s: same top clip in %d of %d drawings\n", figures()[f].name.c_str(), f_same, kVariants);
    }
  }
  state.counters["drawings"] = n;
  state.counters["agree_top1"] = same / n;
  state.counters["json_top1_in_top5"] = in_top5 / n;
  state.counters["strokes_ok"] = strokes_ok / n;
  state.counters["failed"] = failed;
  state.SetLabel(std::to_string(searcher().database().motion.clips.size()) + " clips, " +
                 searcher().matcher().name() + " backend");
}

void figures_args(benchmark::internal::Benchmark* b) {
  for (size_t f = 0; f < figures().size(); ++f) b->Arg(static_cast<int>(f));
}

BENCHMARK(BM_TraceStrokes)->Apply(figures_args)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ImageQuery)->Apply(figures_args)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_JsonQuery)->Apply(figures_args)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Agreement)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
