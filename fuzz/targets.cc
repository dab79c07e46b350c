#include "fuzz/targets.h"

#include <httplib.h>
#define XXH_INLINE_ALL  // header-only, as core/database.cc uses it
#include <xxhash.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <nlohmann/json.hpp>

#include "app/sketch_pad.h"
#include "app/timeline_io.h"
#include "core/database.h"
#include "core/error.h"
#include "core/json_text.h"
#include "engine/sketch/image_strokes.h"
#include "engine/sketch/query.h"
#include "fuzz/fixtures.h"
#include "indexer/builder.h"
#include "indexer/name_map.h"
#include "indexer/readers.h"
#include "indexer/resample.h"
#include "viewer/blend.h"
#include "viewer/bvh_export.h"
#include "viewer/timeline.h"

namespace s2m::fuzz {

namespace {

// "" when `f` returns, the message when it throws InputError; any other exception
// escapes to the fuzzer (or the test), which reports it.
template <class F>
std::string outcome(F f) {
  try {
    f();
    return "";
  } catch (const core::InputError& e) {
    return e.what();
  }
}

// A raw clip through the rest of the indexer: the standard skeleton, then both resamplings.
void build_and_resample(const indexer::RawClip& raw, const indexer::BuildOptions& options = {}) {
  const indexer::StandardClip clip = indexer::build_standard_clip(raw, options);
  core::ResampleParams p;
  indexer::resample(clip, p);
  p.method = core::ResampleMethod::kTime;
  indexer::resample(clip, p);
}

std::string run_asf(std::string_view in) {
  return outcome([&] {
    indexer::RawClip raw;
    raw.name = "fuzz";
    raw.source = raw.skeleton_source = "fuzz.asf";
    raw.skeleton = indexer::parse_asf(in, "fuzz.asf");
    // Two frames of the rest pose: the skeleton alone through the builder.
    raw.frame_count = 2;
    raw.values.assign(static_cast<size_t>(2 * raw.skeleton.channel_count), 0.0f);
    build_and_resample(raw);
  });
}

std::string run_amc(std::string_view in) {
  return outcome([&] { build_and_resample(indexer::parse_amc(in, "fuzz.amc", sample_skeleton(), "sample.asf", 120)); });
}

std::string run_bvh(std::string_view in) {
  return outcome([&] { build_and_resample(indexer::parse_bvh(in, "fuzz.bvh")); });
}

// A user map on the sample's skeleton, through the builder (joints between two points
// included) with a few frames of its walk.
std::string run_name_map(std::string_view in) {
  return outcome([&] {
    const indexer::NameMap map = indexer::parse_name_map(in, "fuzz.json", "fuzz");
    indexer::BuildOptions options;
    options.user_map = &map;
    build_and_resample(short_walk(), options);
  });
}

std::string run_query(std::string_view in) {
  return outcome([&] { engine::parse_query(core::parse_json(in, "fuzz.json"), "fuzz.json"); });
}

// A timeline read, settled and placed on the sample's clips, as `blend --timeline` and
// POST /api/blend do; blended when it is short (the cost of a long one is the server's
// limit, not the reader's).
std::string run_timeline(std::string_view in) {
  return outcome([&] {
    viewer::Timeline t = app::parse_timeline_json(in, "fuzz.json");
    app::settle_timeline(t, "fuzz.json", 0.4);
    const core::MotionDb& db = sample_database().motion;
    const auto ranges = viewer::resolve_timeline(t, db, *t.fps, *t.transition);
    double end = 0;
    for (const auto& r : ranges) end = std::max(end, r.out_end());
    if (ranges.size() <= 8 && end <= 5) viewer::format_bvh(viewer::blend_timeline(db, t));
  });
}

// A drawing on paper (engine/sketch/image_strokes.h) as raw grey pixels, so that mutations reach
// the tracing and the stroke reader rather than the PNG decoder (OpenCV's): the first two
// bytes give the width and height (32 + byte % 225 each), the rest the pixels row by row,
// paper grey (230) past the input's end. Read into strokes, then into a figure.
std::string run_image(std::string_view in) {
  return outcome([&] {
    const int w = 32 + (in.size() > 0 ? static_cast<unsigned char>(in[0]) : 0) % 225;
    const int h = 32 + (in.size() > 1 ? static_cast<unsigned char>(in[1]) : 0) % 225;
    cv::Mat image(h, w, CV_8U, cv::Scalar(230));
    for (size_t i = 2; i < in.size() && i - 2 < image.total(); ++i) image.data[i - 2] = static_cast<uchar>(in[i]);
    engine::image_query(engine::trace_strokes(image, "fuzz.png"), "fuzz.png");
  });
}

// The input as given (nearly every mutation breaks a section's hash, which the reader
// must notice), then with every hash the section table holds recomputed, and the table's
// own, so that mutations reach the sections' contents and the validation behind the
// hashes. The layout is core/database.h's (versions 2 and 3): a 16-byte header, 32-byte entries
// {tag, zero, offset, size, xxh3}, then the XXH3-64 of every byte before it.
std::string run_database(std::string_view in) {
  const std::string as_given =
      outcome([&] { core::parse_database(std::span<const char>(in.data(), in.size()), "fuzz.s2m"); });
  std::string fixed(in);
  if (fixed.size() >= 16) {
    uint32_t count;
    std::memcpy(&count, fixed.data() + 12, 4);
    const uint64_t table_end = 16 + 32 * static_cast<uint64_t>(count);
    for (uint64_t i = 0; i < count && 16 + 32 * (i + 1) <= fixed.size(); ++i) {
      char* entry = fixed.data() + 16 + 32 * i;
      uint64_t offset, size;
      std::memcpy(&offset, entry + 8, 8);
      std::memcpy(&size, entry + 16, 8);
      if (offset > fixed.size() || size > fixed.size() - offset) continue;
      const uint64_t hash = XXH3_64bits(fixed.data() + offset, size);
      std::memcpy(entry + 24, &hash, 8);
    }
    if (table_end + 8 <= fixed.size()) {
      const uint64_t hash = XXH3_64bits(fixed.data(), table_end);
      std::memcpy(fixed.data() + table_end, &hash, 8);
    }
  }
  const std::string checked =
      outcome([&] { core::parse_database(std::span<const char>(fixed.data(), fixed.size()), "fuzz.s2m"); });
  return fixed == in ? as_given : checked;
}

// ---- http ---------------------------------------------------------------------------

// The input as the bytes a client sent; what the server writes is kept.
class MemoryStream : public httplib::Stream {
 public:
  explicit MemoryStream(std::string_view in) : in_(in) {}
  bool is_readable() const override { return pos_ < in_.size(); }
  bool is_writable() const override { return true; }
  ssize_t read(char* ptr, size_t size) override {
    const size_t n = std::min(size, in_.size() - pos_);
    std::memcpy(ptr, in_.data() + pos_, n);
    pos_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    out_.append(ptr, size);
    return static_cast<ssize_t>(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 40000;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 8080;
  }
  socket_t socket() const override { return INVALID_SOCKET; }
  bool done() const { return pos_ >= in_.size(); }

 private:
  std::string_view in_;
  size_t pos_ = 0;
  std::string out_;
};

// The sketch pad's Server, one request at a time from a stream (httplib's own request
// parsing, then our dispatcher), as its socket loop would call it.
class InProcessServer : public httplib::Server {
 public:
  bool serve_one(httplib::Stream& stream, bool last) {
    bool closed = false;
    return process_request(stream, last, closed, nullptr);
  }
};

struct Pad {
  app::SketchPad pad;
  InProcessServer server;
  std::mutex mutex;  // one request at a time: `answers` belongs to it
  std::string answers;
  explicit Pad(const app::EngineArgs& engine) : pad(sample_database(), "sample.s2m", engine) {
    pad.install(server);
    server.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
      if (res.status >= 500) {
        // Our bug, not the client's: the fuzzer stops here with the request.
        std::fprintf(stderr, "fuzz http: %s %s answered %d: %s\n", req.method.c_str(), req.path.c_str(), res.status,
                     res.body.c_str());
        std::abort();
      }
      if (res.status >= 300) answers += std::to_string(res.status) + " " + res.body + "\n";
    });
  }
};

Pad& pad() {
  static Pad* p = [] {
    app::EngineArgs engine;
    engine.backend = "cpu";
    return new Pad(engine);
  }();
  return *p;
}

// Up to four requests of one connection (keep-alive, pipelined), each answered.
std::string run_http(std::string_view in) {
  Pad& p = pad();
  std::lock_guard<std::mutex> lock(p.mutex);
  p.answers.clear();
  MemoryStream stream(in);
  for (int i = 0; i < 4 && !stream.done(); ++i)
    if (!p.server.serve_one(stream, i == 3)) break;
  return p.answers;
}

constexpr Target kTargets[] = {
    {"asf", "indexer::parse_asf, the skeleton through the builder", run_asf},
    {"amc", "indexer::parse_amc on data/sample's skeleton, through the builder and both resamplings", run_amc},
    {"bvh", "indexer::parse_bvh, through the builder (builtin maps, unit guess) and both resamplings", run_bvh},
    {"name_map", "indexer::parse_name_map (--map JSON), then building the sample walk with it", run_name_map},
    {"query", "engine::parse_query on the JSON (sketch files, POST /api/query), stroke extraction included", run_query},
    {"timeline", "app::parse_timeline_json, settle_timeline, resolve_timeline on data/sample, blend when short",
     run_timeline},
    {"database", "core::parse_database (the database file's bytes)", run_database},
    {"image", "engine::trace_strokes and image_query on raw grey pixels (a drawing on paper)", run_image},
    {"http", "raw HTTP requests through httplib and the sketch pad's dispatcher on data/sample (no 500s)", run_http},
};

}  // namespace

std::span<const Target> targets() { return kTargets; }

const Target* find_target(std::string_view name) {
  for (const Target& t : kTargets)
    if (name == t.name) return &t;
  return nullptr;
}

}  // namespace s2m::fuzz
