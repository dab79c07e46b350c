// A drawing on paper as a query (engine/sketch/image_strokes.h): what reading an image costs,
// and how often the image query finds what the JSON query of the same sketch finds.
//   BM_TraceStrokes/F     decoded image -> strokes (ink, thinning, graph), figure F
//   BM_ImageQuery/F       PNG bytes -> decoded -> strokes -> parts -> search, end to end
//   BM_JsonQuery/F        the same sketch's JSON query searched, the baseline
//   BM_Agreement          kVariants pencil drawings per sketch (tests/pencil.h, seeds 1..),
//                         counters: agree_top1 (the same top clip as the JSON query),
//                         json_top1_in_top5 (the JSON's top clip among the image's first 5),
//                         strokes_ok (as many strokes read as drawn), failed (an error),
//                         joint_error (the image's joints against the JSON's: median over
//                         drawings of the mean distance, share of the figure's height),
//                         joint_error_unnamed (the same strokes given without parts:
//                         what the stroke reader's own part finding moves),
//                         moved_top1, moved_top1_in_top5 (the JSON's strokes, each moved
//                         by 1% of the figure's height at random, 30 times: how far the
//                         top clip itself holds when nothing is misread);
//                         per joint and figure medians to stderr, and each sketch's top clip
//                         read with names, without, and without at 1.37 times the size
//                         (the reading must not depend on the canvas's scale)
// The database is ../shared/mocap when present, else data/sample; the CPU backend.
// S2M_IMAGE_DUMP=DIR writes every drawing of BM_Agreement and its reading
// (engine::draw_reading) there as NAME-SEED.png and NAME-SEED-read.png.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <glm/geometric.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "bench/corpus.h"
#include "core/error.h"
#include "engine/search/collection.h"
#include "engine/sketch/image_strokes.h"
#include "tests/pencil.h"

namespace {

using namespace s2m;

constexpr int kVariants = 100;

const std::vector<testing::SketchFigure>& figures() {
  static const auto f = testing::sketch_figures(std::string(S2M_SOURCE_DIR) + "/data/sketches");
  return f;
}

const engine::Collection& collection() {
  static const core::Database db = bench::index_corpus(indexer::IndexOptions{});
  static const engine::Collection c(db, "corpus", [] {
    engine::SearcherOptions o;
    o.backend = engine::Backend::kCpu;
    return o;
  }());
  return c;
}

std::vector<int> top_clips(const engine::Query& q, int k) {
  engine::SearchRequest r;
  r.top = k;
  std::vector<int> out;
  const engine::SearchResult result = collection().search(q, r);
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
  collection();  // indexing and the matcher's set-up are not the query's
  for (auto _ : state) {
    const cv::Mat image = engine::decode_image(bytes, "bench");
    const engine::Query q = engine::image_query(engine::trace_strokes(image, "bench"), "bench");
    benchmark::DoNotOptimize(top_clips(q, 10));
  }
  state.SetLabel(figures()[f].name + ", " + collection().searcher(0).matcher().name() + " backend, " +
                 std::to_string(collection().database(0).snapshots.size()) + " snapshots");
}

void BM_JsonQuery(benchmark::State& state) {
  const size_t f = static_cast<size_t>(state.range(0));
  collection();
  for (auto _ : state) benchmark::DoNotOptimize(top_clips(figures()[f].query, 10));
  state.SetLabel(figures()[f].name);
}

void BM_Agreement(benchmark::State& state) {
  collection();
  double same = 0, in_top5 = 0, strokes_ok = 0, failed = 0, n = 0;
  std::vector<double> errors, unnamed_errors;
  double moved_same = 0, moved_in5 = 0, moved_n = 0;
  std::vector<std::array<std::vector<double>, core::kJoints>> per_figure(figures().size());
  for (auto _ : state) {
    for (size_t f = 0; f < figures().size(); ++f) {
      const engine::Sketch2D& json = figures()[f].query.poses.at(0).skeleton;
      const int want = top_clips(figures()[f].query, 1).at(0);
      {
        engine::ImageStrokes as_drawn;
        as_drawn.width = static_cast<int>(figures()[f].query.width);
        as_drawn.height = static_cast<int>(figures()[f].query.height);
        as_drawn.strokes = figures()[f].strokes;
        const engine::Query unnamed = engine::image_query(as_drawn, figures()[f].name);
        unnamed_errors.push_back(testing::joint_error(json, unnamed.poses.at(0).skeleton, 1.0));
        engine::ImageStrokes scaled = as_drawn;
        scaled.width = static_cast<int>(as_drawn.width * 1.37),
        scaled.height = static_cast<int>(as_drawn.height * 1.37);
        for (auto& st : scaled.strokes)
          for (auto& p : st) p *= 1.37f;
        const engine::Query big = engine::image_query(scaled, figures()[f].name);
        std::fprintf(stderr, "%s: top clip %d, unnamed %d, unnamed x1.37 %d\n", figures()[f].name.c_str(), want,
                     top_clips(unnamed, 1).at(0), top_clips(big, 1).at(0));
        float lo = 1e30f, hi = -1e30f;  // the figure's height, canvas units
        for (int j = 0; j < core::kJoints; ++j)
          if (json.present[j]) lo = std::min(lo, json.joints[j].y), hi = std::max(hi, json.joints[j].y);
        for (double sd : {0.005, 0.01, 0.02}) {
          std::mt19937 rng(5);
          std::normal_distribution<float> nd(0, static_cast<float>(sd * (hi - lo)));
          int agree = 0, in5 = 0;
          for (int v = 0; v < 30; ++v) {
            engine::ImageStrokes moved = as_drawn;
            for (auto& st : moved.strokes) {
              const glm::vec2 off(nd(rng), nd(rng));
              for (auto& p : st) p += off;
            }
            try {
              const auto got = top_clips(engine::image_query(moved, "moved"), 5);
              agree += got[0] == want;
              for (int c : got) in5 += c == want;
            } catch (const core::InputError&) {
            }
          }
          std::fprintf(stderr, "  strokes moved by %.3f of the height: same top clip %d of 30, in top 5 %d\n", sd,
                       agree, in5);
          if (sd == 0.01) moved_same += agree, moved_in5 += in5, moved_n += 30;
        }
      }
      int f_same = 0;
      for (uint32_t seed = 1; seed <= kVariants; ++seed) {
        ++n;
        try {
          const cv::Mat image = drawing(f, seed);
          const std::string dump = std::getenv("S2M_IMAGE_DUMP") ? std::getenv("S2M_IMAGE_DUMP") : "";
          const std::string stem = dump + "/" + figures()[f].name + "-" + std::to_string(seed);
          if (!dump.empty()) cv::imwrite(stem + ".png", image);
          const engine::ImageStrokes t = engine::trace_strokes(image, "variant");
          strokes_ok += t.strokes.size() == figures()[f].strokes.size();
          const engine::Query q = engine::image_query(t, "variant");
          if (!dump.empty()) {
            // The JSON's joints as black crosses over the reading.
            cv::Mat read = engine::draw_reading(image, q);
            const double sc = static_cast<double>(t.height) / figures()[f].query.height;
            for (int j = 0; j < core::kJoints; ++j)
              if (json.present[j])
                cv::drawMarker(
                    read, cv::Point(static_cast<int>(json.joints[j].x * sc), static_cast<int>(-json.joints[j].y * sc)),
                    cv::Scalar(0, 0, 0), cv::MARKER_CROSS, 14, 2);
            cv::imwrite(stem + "-read.png", read);
          }
          std::array<double, core::kJoints> per_joint{};
          // The image is the canvas scaled, its height rounded.
          const double scale = static_cast<double>(t.height) / figures()[f].query.height;
          errors.push_back(testing::joint_error(json, q.poses.at(0).skeleton, scale, &per_joint));
          for (int j = 0; j < core::kJoints; ++j)
            if (per_joint[j] >= 0) per_figure[f][j].push_back(per_joint[j]);
          const std::vector<int> got = top_clips(q, 5);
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
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  std::fprintf(stderr, "median joint error, share of the height:\n%-16s", "");
  for (size_t f = 0; f < figures().size(); ++f) std::fprintf(stderr, " %-12.12s", figures()[f].name.c_str());
  for (int j = 0; j < core::kJoints; ++j) {
    if (per_figure[0][j].empty() && (per_figure.size() < 2 || per_figure[1][j].empty())) continue;
    std::fprintf(stderr, "\n%-16s", std::string(core::kJointName[j]).c_str());
    for (size_t f = 0; f < figures().size(); ++f) std::fprintf(stderr, " %-12.3f", median(per_figure[f][j]));
  }
  std::fprintf(stderr, "\n");
  state.counters["drawings"] = n;
  state.counters["joint_error"] = median(errors);
  state.counters["joint_error_unnamed"] = median(unnamed_errors);
  state.counters["moved_top1"] = moved_same / std::max(1.0, moved_n);
  state.counters["moved_top1_in_top5"] = moved_in5 / std::max(1.0, moved_n);
  state.counters["agree_top1"] = same / n;
  state.counters["json_top1_in_top5"] = in_top5 / n;
  state.counters["strokes_ok"] = strokes_ok / n;
  state.counters["failed"] = failed;
  state.SetLabel(std::to_string(collection().database(0).motion.clips.size()) + " clips, " +
                 collection().searcher(0).matcher().name() + " backend");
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
