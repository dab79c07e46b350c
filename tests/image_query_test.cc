// A drawing on paper as a query (engine/sketch/image_strokes.h): the sketches of data/sketches
// drawn in pencil on paper at test time (tests/pencil.h) read back into strokes must
// find the clips the JSON finds; bad images get a message saying what is wrong.
// bench/image_bench.cc measures the agreement over hundreds of drawings.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "app/server_api.h"
#include "app/sketch_pad.h"
#include "core/error.h"
#include "core/skeleton.h"
#include "engine/search/collection.h"
#include "engine/sketch/image_strokes.h"
#include "tests/pencil.h"
#include "tests/test_util.h"

namespace s2m::engine {
namespace {

using testing::draw_pencil;
using testing::pencil_style;
using testing::SketchFigure;

const std::vector<SketchFigure>& figures() {
  static const std::vector<SketchFigure> f = testing::sketch_figures(std::string(S2M_SOURCE_DIR) + "/data/sketches");
  return f;
}

const Collection& searcher() {
  static const Collection s(testing::sample_database(), "test", [] {
    SearcherOptions o;
    o.backend = Backend::kCpu;
    return o;
  }());
  return s;
}

int top_clip(const Query& q) {
  SearchRequest r;
  r.top = 3;
  const SearchResult res = searcher().search(q, r);
  return res.poses.at(0).hits.at(0).clip;
}

std::string message_of(const cv::Mat& image) {
  try {
    image_query(trace_strokes(image, "drawing.png"), "drawing.png");
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// The sample indexed by the binary, once, for the command-line tests.
const std::filesystem::path& sample_db() { return testing::sample_database_file(); }

cv::Mat paper(int w, int h, uint32_t seed) {
  cv::Mat page(h, w, CV_32F);
  cv::setRNGSeed(static_cast<int>(seed));
  cv::randn(page, 220, 6);
  cv::Mat out;
  page.convertTo(out, CV_8U);
  return out;
}

TEST(ImageQueryTest, SketchesDrawnInPencilFindTheJsonQuerysTopClip) {
  ASSERT_GE(figures().size(), 3u);
  int drawings = 0, same = 0;
  for (const SketchFigure& fig : figures()) {
    // squat is a side view: both arms and both legs drawn over each other, one line each
    // in the image, the spine turning into the thigh at a corner (image_query splits it
    // there and gives the lone arm and leg their other side on the same line).
    const int want = top_clip(fig.query);
    for (uint32_t seed : {1u, 3u, 4u, 21u}) {
      SCOPED_TRACE(fig.name + ", pencil seed " + std::to_string(seed));
      const testing::PencilStyle style = pencil_style(seed);
      const cv::Mat image = draw_pencil(fig.strokes, fig.query.width, fig.query.height, style);
      const ImageStrokes traced = trace_strokes(image, fig.name);
      EXPECT_EQ(traced.width, image.cols);
      EXPECT_EQ(traced.height, image.rows);
      // The ink's width includes the blur's fringe the threshold takes for ink.
      EXPECT_GT(traced.line_width, 0.7 * style.width);
      EXPECT_LT(traced.line_width, 2.5 * style.width + 1);
      ++drawings;
      Query q;
      try {
        q = image_query(traced, fig.name);
      } catch (const core::InputError& e) {
        // Every one of these drawings reads (squat 21 has its knee traced as a corner
        // between two strokes).
        ADD_FAILURE() << e.what();
        continue;
      }
      ASSERT_EQ(q.poses.size(), 1u);
      // Every part of the figure read: drawn over each other, squat's arms and legs are
      // one line each in the image, and both sides take it.
      EXPECT_EQ(q.poses[0].strokes.size(), fig.strokes.size());
      same += top_clip(q) == want;
      // The joints lie where the JSON's are (the image's pixels are canvas units * scale),
      // sides aside: on average within 2.5% of the figure's height, the body's junctions
      // (pelvis, collar, hips, shoulders) each within 5%. Before forks were moved back to
      // where the lines cross, the thinned forks put the collar 7.5% low (median).
      std::array<double, core::kJoints> per_joint{};
      const double error = testing::joint_error(fig.query.poses[0].skeleton, q.poses[0].skeleton,
                                                static_cast<double>(image.rows) / fig.query.height, &per_joint);
      std::printf("%s seed %u: joints %.4f of the height off\n", fig.name.c_str(), seed, error);
      EXPECT_LT(error, 0.025);
      for (int j : {core::kCollar, core::kLeftHip, core::kRightHip, core::kLeftShoulder, core::kRightShoulder}) {
        EXPECT_GE(per_joint[j], 0) << core::kJointName[j];
        EXPECT_LT(per_joint[j], 0.05) << core::kJointName[j];
      }
    }
  }
  std::printf("the JSON query's top clip found by %d of %d pencil drawings\n", same, drawings);
  // 4 of 6 (walks only) when this test was first written, 12 of 12 when forks were moved
  // back and side views read; bench/image_bench.cc measures the agreement over hundreds
  // of drawings on a real library (docs/drawing-on-paper.md).
  EXPECT_GE(same, 10);
}

TEST(ImageQueryTest, PencilDrawingsOfStrokesReadBackInTheirCanvasUnits) {
  // eval --input image: strokes drawn on a page around them and read back, the skeleton
  // mapped back to the strokes' own canvas (y up), as the stroke reader reads them.
  for (const SketchFigure& fig : figures()) {
    if (fig.name != "walk") continue;
    for (uint32_t seed : {1u, 4u}) {
      const std::optional<Sketch2D> read = read_pencil_drawing(fig.strokes, seed);
      ASSERT_TRUE(read.has_value()) << "seed " << seed;
      std::array<double, core::kJoints> per_joint{};
      EXPECT_LT(testing::joint_error(fig.query.poses[0].skeleton, *read, 1.0, &per_joint), 0.025) << "seed " << seed;
      EXPECT_LT(per_joint[core::kHead], 0.02);
    }
  }
  // Nothing drawn: nothing read.
  EXPECT_FALSE(read_pencil_drawing({}, 1).has_value());
}

TEST(ImageQueryTest, EvalReadsItsQueriesFromPencilDrawings) {
  const auto r = testing::run_app("eval " + q(sample_db()) + " --input image --queries 12 --cost points --backend cpu");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("drawn in pencil on paper and read back"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("  image  "), std::string::npos) << r.output;
  const auto unnamed = testing::run_app("eval " + q(sample_db()) + " --input image --unnamed --queries 2");
  EXPECT_EQ(unnamed.exit_code, 2) << unnamed.output;
  EXPECT_NE(unnamed.output.find("--unnamed applies to --input strokes"), std::string::npos) << unnamed.output;
}

TEST(ImageQueryTest, AnEmptyPageSaysNoInk) {
  EXPECT_NE(message_of(paper(640, 480, 3)).find("drawing.png: no ink found: the page is empty"), std::string::npos)
      << message_of(paper(640, 480, 3));
  // Uneven light alone (a photo's shading) is no ink either.
  cv::Mat shaded = paper(640, 480, 4);
  for (int y = 0; y < shaded.rows; ++y)
    for (int x = 0; x < shaded.cols; ++x) shaded.at<uchar>(y, x) = cv::saturate_cast<uchar>(shaded.at<uchar>(y, x) * (1 - 0.4 * x / 640.0));
  EXPECT_NE(message_of(shaded).find("no ink found"), std::string::npos) << message_of(shaded);
}

TEST(ImageQueryTest, OneBlobIsNotLines) {
  cv::Mat page = paper(640, 480, 5);
  cv::circle(page, {320, 240}, 60, cv::Scalar(40), cv::FILLED);
  const std::string m = message_of(page);
  EXPECT_NE(m.find("the ink is one blob, not lines"), std::string::npos) << m;
}

TEST(ImageQueryTest, InkCoveringThePageIsNotALineDrawing) {
  // A photograph of a pattern, not of lines: dark and light squares everywhere.
  cv::Mat page = paper(640, 480, 6);
  for (int y = 0; y < page.rows; ++y)
    for (int x = 0; x < page.cols; ++x)
      if ((x / 16 + y / 16) % 2) page.at<uchar>(y, x) = 60;
  const std::string m = message_of(page);
  EXPECT_NE(m.find("% of the image (at most 25%): not a line drawing"), std::string::npos) << m;
}

TEST(ImageQueryTest, TooManyStrokesAreCountedAndNamed) {
  const SketchFigure& fig = figures().back();
  cv::Mat page = draw_pencil(fig.strokes, fig.query.width, fig.query.height, pencil_style(7));
  // Writing beside the figure: four separate short lines.
  for (int k = 0; k < 4; ++k) cv::line(page, {40 + 30 * k, 40}, {60 + 30 * k, 110}, cv::Scalar(60), 3);
  const std::string m = message_of(page);
  EXPECT_NE(m.find(" strokes traced, more than a stick figure's 6 (spine, head, two arms, two legs)"),
            std::string::npos)
      << m;
}

TEST(ImageQueryTest, StrokesThatMakeNoFigureAreReportedByTheStrokeReader) {
  // Two loops: the reader has no place for a second head.
  cv::Mat page = paper(640, 480, 8);
  cv::circle(page, {200, 240}, 50, cv::Scalar(50), 3);
  cv::circle(page, {440, 240}, 50, cv::Scalar(50), 3);
  const std::string m = message_of(page);
  EXPECT_NE(m.find("drawing.png: the 2 strokes traced do not make a stick figure: "), std::string::npos) << m;
}

TEST(ImageQueryTest, UnreadableFilesSayWhy) {
  testing::TempDir dir;
  auto message = [](const std::string& path) {
    try {
      read_image(path);
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(message((dir / "missing.png").string()).find("missing.png: cannot open the image"), std::string::npos);
  testing::write_text(dir / "empty.png", "");
  EXPECT_NE(message((dir / "empty.png").string()).find("empty.png: the image is empty (0 bytes)"), std::string::npos);
  testing::write_text(dir / "text.png", "{\"width\": 800, \"height\": 600}\n");
  EXPECT_NE(message((dir / "text.png").string()).find("text.png: not an image OpenCV can read"), std::string::npos);
  // A PNG cut short.
  std::vector<uchar> png;
  cv::imencode(".png", paper(200, 200, 9), png);
  testing::write_text(dir / "cut.png", std::string(png.begin(), png.begin() + png.size() / 3));
  EXPECT_NE(message((dir / "cut.png").string()).find("cut.png: not an image OpenCV can read"), std::string::npos)
      << message((dir / "cut.png").string());
  cv::imwrite((dir / "tiny.png").string(), paper(20, 300, 10));
  EXPECT_NE(message((dir / "tiny.png").string()).find("tiny.png: the image is 20 x 300 pixels; each side must be 32 to"),
            std::string::npos);
}

// A small file whose header claims a huge image (a 948 KB PNG of 30000 x 30000 cost 854 MiB
// and 4 s before the size was refused; a PGM header of 2000000000 x 2000000000 answered with
// OpenCV's assertion) is refused from its header, in our words, before a pixel is decoded.
TEST(ImageQueryTest, AHugeImageIsRefusedFromItsHeaderBeforeDecoding) {
  auto be32 = [](uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
                       static_cast<char>(v)};
  };
  auto le16 = [](uint32_t v) { return std::string{static_cast<char>(v), static_cast<char>(v >> 8)}; };
  auto le32 = [&](uint32_t v) { return le16(v & 0xFFFF) + le16(v >> 16); };
  std::vector<uchar> real;
  cv::imencode(".jpg", paper(200, 200, 9), real);
  std::string jpeg(real.begin(), real.end());
  // The JPEG's start of frame, its height and width set to 60000.
  for (size_t i = 2; i + 9 < jpeg.size();) {
    const unsigned char m = static_cast<unsigned char>(jpeg[i + 1]);
    if (m >= 0xC0 && m <= 0xC2) {
      jpeg[i + 5] = jpeg[i + 7] = static_cast<char>(0xEA), jpeg[i + 6] = jpeg[i + 8] = 0x60;
      break;
    }
    i += 2 + ((static_cast<unsigned char>(jpeg[i + 2]) << 8) | static_cast<unsigned char>(jpeg[i + 3]));
  }
  const std::vector<std::pair<std::string, std::string>> files = {
      {"\x89PNG\r\n\x1a\n" + be32(13) + "IHDR" + be32(30000) + be32(30000) + std::string(900, '\0'), "30000 x 30000"},
      {"P5\n# a comment\n2000000000 2000000000\n255\n" + std::string(64, '\0'), "2000000000 x 2000000000"},
      {"GIF89a" + le16(20000) + le16(100) + std::string(64, '\0'), "20000 x 100"},
      {"BM" + std::string(16, '\0') + le32(50000) + le32(50000) + std::string(64, '\0'), "50000 x 50000"},
      {jpeg, "60000 x 60000"},
      {"RIFF" + le32(100) + "WEBPVP8X" + le32(10) + std::string(4, '\0') + std::string("\x3f\x9c\x00\x3f\x9c\x00", 6) +
           std::string(64, '\0'),
       "40000 x 40000"},
  };
  for (const auto& [bytes, size] : files) {
    SCOPED_TRACE(size);
    try {
      decode_image(bytes, "huge");
      ADD_FAILURE() << "decoded";
    } catch (const core::InputError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("huge: the image is " + size + " pixels (its header says"), std::string::npos) << m;
      EXPECT_EQ(m.find("OpenCV("), std::string::npos) << m;
    }
  }
  // A header within the limits is decoded as before.
  EXPECT_EQ(decode_image(std::string(real.begin(), real.end()), "ok").cols, 200);
}

// The command line: --image reads, --image-debug draws what was read, bad images exit 1.
TEST(ImageQueryTest, TheImageReaderIsLoadedOnlyWhenADrawingIsRead) {
  // The program does not link OpenCV's image codecs (engine/sketch/image_library.h): they and
  // GDAL's 140 libraries would load at every start of every command.
  const std::string needed = testing::needed_libraries();
  ASSERT_FALSE(needed.empty());
  EXPECT_EQ(needed.find("libopencv"), std::string::npos) << needed;

  testing::TempDir dir;
  const SketchFigure& fig = figures().back();
  cv::imwrite((dir / "drawing.png").string(),
              draw_pencil(fig.strokes, fig.query.width, fig.query.height, pencil_style(1)));
  const std::string db = q(sample_db()), missing = (dir / "no" / "libs2m_image.so").string();
  const std::string env = "S2M_IMAGE_LIBRARY='" + missing + "' ";
  // A sketch query does not need it.
  const auto json_query = testing::run_app_env(
      env, "query " + db + " '" + (testing::source_dir() / "data" / "sketches" / "walk.json").string() + "' --top 1");
  EXPECT_EQ(json_query.exit_code, 0) << json_query.output;
  // A drawing does, and says which file it tried and why it did not load.
  const auto image_query = testing::run_app_env(env, "query " + db + " --image " + (dir / "drawing.png").string());
  EXPECT_EQ(image_query.exit_code, 1) << image_query.output;
  EXPECT_NE(
      image_query.output.find("libs2m_image.so: cannot load the image reader (OpenCV); tried:\n  " + missing + ": "),
      std::string::npos)
      << image_query.output;
}

TEST(ImageQueryTest, QueryCommandReadsADrawing) {
  testing::TempDir dir;
  const SketchFigure& fig = figures().back();
  cv::imwrite((dir / "drawing.png").string(), draw_pencil(fig.strokes, fig.query.width, fig.query.height, pencil_style(1)));
  const std::string db = q(sample_db());
  const auto ok = testing::run_app("query " + db + " --image " + (dir / "drawing.png").string() + " --image-debug " +
                                   (dir / "read.png").string() + " --backend cpu --top 3");
  ASSERT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_NE(ok.output.find("6 strokes: "), std::string::npos) << ok.output;
  EXPECT_NE(ok.output.find("rank"), std::string::npos) << ok.output;
  const cv::Mat debug = cv::imread((dir / "read.png").string());
  ASSERT_FALSE(debug.empty());
  EXPECT_EQ(debug.cols, cv::imread((dir / "drawing.png").string()).cols);

  // Too many strokes (writing beside the figure): refused, and what was traced is drawn.
  cv::Mat crowded = draw_pencil(fig.strokes, fig.query.width, fig.query.height, pencil_style(7));
  for (int k = 0; k < 4; ++k) cv::line(crowded, {40 + 30 * k, 40}, {60 + 30 * k, 110}, cv::Scalar(60), 3);
  cv::imwrite((dir / "crowded.png").string(), crowded);
  const auto seven = testing::run_app("query " + db + " --image " + (dir / "crowded.png").string() + " --image-debug " +
                                      (dir / "crowded-read.png").string());
  EXPECT_EQ(seven.exit_code, 1) << seven.output;
  EXPECT_NE(seven.output.find("strokes traced, more than a stick figure's 6"), std::string::npos) << seven.output;
  EXPECT_EQ(cv::imread((dir / "crowded-read.png").string()).cols, crowded.cols);

  cv::imwrite((dir / "blank.png").string(), paper(300, 300, 12));
  const auto blank = testing::run_app("query " + db + " --image " + (dir / "blank.png").string());
  EXPECT_EQ(blank.exit_code, 1) << blank.output;
  EXPECT_NE(blank.output.find("blank.png: no ink found"), std::string::npos) << blank.output;

  const auto both = testing::run_app("query " + db + " " + S2M_SOURCE_DIR + "/data/sketches/walk.json --image " +
                                     (dir / "drawing.png").string());
  EXPECT_EQ(both.exit_code, 2) << both.output;
  EXPECT_NE(both.output.find("give a sketch JSON or --image DRAWING, not both"), std::string::npos) << both.output;
  const auto neither = testing::run_app("query " + db);
  EXPECT_EQ(neither.exit_code, 2) << neither.output;
  EXPECT_NE(neither.output.find("a sketch is required: SKETCH.json, or --image DRAWING"), std::string::npos)
      << neither.output;
}

}  // namespace
}  // namespace s2m::engine

namespace s2m::app {
namespace {

// POST /api/query-image on the sketch pad's own routes (app/sketch_pad.h), served on a
// loopback port in this process.
TEST(ImageQueryRouteTest, AnswersTheStrokesReadAndTheQueryOfThem) {
  EngineArgs engine;
  engine.backend = "cpu";
  const SketchPad pad(testing::sample_database(), "sample", engine);
  httplib::Server svr;
  pad.install(svr);
  const int port = svr.bind_to_any_port("127.0.0.1");
  ASSERT_GT(port, 0);
  std::thread serving([&] { svr.listen_after_bind(); });
  httplib::Client c("127.0.0.1", port);

  const auto& figs = engine::figures();
  const auto& fig = figs.back();
  std::vector<uchar> png;
  cv::imencode(".png", testing::draw_pencil(fig.strokes, fig.query.width, fig.query.height, testing::pencil_style(1)),
               png);
  auto r = c.Post("/api/query-image?top=3", std::string(png.begin(), png.end()), "image/png");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const nlohmann::json j = nlohmann::json::parse(r->body);
  ASSERT_EQ(j["poses"].size(), 1u);
  EXPECT_EQ(j["poses"][0]["results"].size(), 3u);
  EXPECT_EQ(j["poses"][0]["results"][0]["clip"], testing::sample_database().motion.clips[static_cast<size_t>(engine::top_clip(fig.query))].name);
  ASSERT_EQ(j["image"]["strokes"].size(), 6u);
  EXPECT_EQ(j["image"]["width"], static_cast<int>(std::lround(fig.query.width * testing::pencil_style(1).scale)));
  std::vector<std::string> parts;
  for (const auto& s : j["image"]["strokes"]) {
    parts.push_back(s["part"]);
    EXPECT_GE(s["points"].size(), 2u);
  }
  std::sort(parts.begin(), parts.end());
  EXPECT_EQ(parts, (std::vector<std::string>{"head", "left_arm", "left_leg", "right_arm", "right_leg", "spine"}));

  // Bad uploads: 400 with what was wrong.
  r = c.Post("/api/query-image", "", "image/png");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("the request has no body; send the image file"), std::string::npos) << r->body;
  r = c.Post("/api/query-image", "not an image", "image/png");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("image: not an image OpenCV can read"), std::string::npos) << r->body;
  std::vector<uchar> blank;
  cv::imencode(".png", engine::paper(300, 200, 2), blank);
  r = c.Post("/api/query-image", std::string(blank.begin(), blank.end()), "image/png");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("image: no ink found"), std::string::npos) << r->body;
  r = c.Post("/api/query-image?top=0", std::string(png.begin(), png.end()), "image/png");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("?top= must be a whole number from 1 to 100"), std::string::npos) << r->body;
  for (const char* bad : {"x", "33", "-1", ""}) {
    r = c.Post(std::string("/api/query-image?vary_actions=") + bad, std::string(png.begin(), png.end()), "image/png");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << bad;
    EXPECT_NE(r->body.find("?vary_actions= must be a whole number from 0 to 32"), std::string::npos) << r->body;
  }
  // Action variety keeps the first result and the same results, in another order.
  r = c.Post("/api/query-image?top=8&vary_actions=4", std::string(png.begin(), png.end()), "image/png");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const nlohmann::json v = nlohmann::json::parse(r->body);
  EXPECT_EQ(v["poses"][0]["results"][0]["clip"], j["poses"][0]["results"][0]["clip"]);
  EXPECT_EQ(v["poses"][0]["results"].size(), 8u);
  r = c.Get("/api/query-image");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);

  svr.stop();
  serving.join();
}

}  // namespace
}  // namespace s2m::app
