// The seed corpora, generated from data/sample and data/sketches (nothing is copied
// from outside the repository): the files themselves, short versions of the motion
// files (a fuzzer mutates small inputs faster), and what our own writers make of them.

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/database.h"
#include "fuzz/fixtures.h"
#include "fuzz/targets.h"
#include "indexer/collection.h"
#include "indexer/name_map.h"
#include "viewer/blend.h"
#include "viewer/bvh_export.h"
#include "viewer/timeline.h"

namespace s2m::fuzz {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

void put(const fs::path& dir, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary);
  out << bytes;
}

const char* kClips[] = {"walk", "run", "jump", "kick", "punch", "sit", "squat", "wave"};

// A builtin name map in the --map format.
std::string map_json(const indexer::NameMap& m) {
  json joints = json::object();
  for (int j = 0; j < core::kJoints; ++j) {
    const indexer::MapPoint& p = m.joints[j];
    if (p.toward.empty())
      joints[core::kJointName[j]] = p.from;
    else
      joints[core::kJointName[j]] = {{"between", {p.from, p.toward}}, {"at", p.at}};
  }
  return json{{"name", m.name}, {"cmu_units", m.cmu_units}, {"joints", joints}}.dump();
}

std::string http_post(const std::string& path, const std::string& body) {
  return "POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: " +
         std::to_string(body.size()) + "\r\n\r\n" + body;
}
std::string http_get(const std::string& target) { return "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"; }

}  // namespace

void write_seeds(const fs::path& dir) {
  const fs::path sketches = fs::path(S2M_SOURCE_DIR) / "data" / "sketches";
  const std::string asf = read_bytes(sample_dir() / "sample.asf");
  put(dir / "asf", "sample.asf", asf);

  for (const char* c : kClips) {
    const std::string amc = read_bytes(sample_dir() / (std::string(c) + ".amc"));
    put(dir / "amc", std::string(c) + "_3.amc", first_frames(amc, 3));
  }
  put(dir / "amc", "walk_12.amc", first_frames(read_bytes(sample_dir() / "walk.amc"), 12));

  // Our BVH export of short stretches of the sample: the file `blend` writes.
  const core::Database& db = sample_database();
  for (const char* c : {"walk", "wave"}) {
    viewer::Timeline t;
    t.fps = 20;
    t.transition = 0.0;
    t.ranges.push_back({c, viewer::TimeValue{0.0}, viewer::TimeValue{0.25}, std::nullopt, false, "seed"});
    put(dir / "bvh", std::string(c) + ".bvh", viewer::format_bvh(viewer::blend_timeline(db.motion, t)));
  }

  // The sample's skeleton is CMU's ASF: the BVH maps do not fit it ("refused_").
  for (const indexer::NameMap& m : indexer::builtin_name_maps())
    put(dir / "name_map", (m.name == "cmu-asf" ? "" : "refused_") + m.name + ".json", map_json(m));

  std::vector<std::pair<std::string, json>> queries;
  for (const auto& e : fs::directory_iterator(sketches)) {
    std::ifstream in(e.path());
    queries.push_back({e.path().stem().string(), json::parse(in)});
  }
  std::sort(queries.begin(), queries.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [name, q] : queries) put(dir / "query", name + ".json", q.dump());

  const char* timelines[] = {
      R"({"ranges": [{"clip": "walk", "start": 0.5, "end": 2.0}]})",
      R"({"fps": 24, "transition": 0.3, "skeleton": "run", "bind_pose": "mean", "camera": {"yaw": 30, "pitch": 10},
          "ranges": [{"clip": "walk", "start": "30f", "end": "150f"}, {"clip": "run", "start": 0, "end": "1.5", "at": 0.8}]})",
      R"({"ranges": [{"clip": "jump"}, {"clip": "kick", "at": "48f"}, {"clip": "wave", "clamp": true, "start": 0, "end": 9}]})",
  };
  for (size_t i = 0; i < std::size(timelines); ++i)
    put(dir / "timeline", std::string("t").append(std::to_string(i)).append(".json"),
        timelines[i]);  // GCC 12 -Wrestrict

  // A database of two clips of three frames each, indexed as `index` does.
  {
    const fs::path tmp = fs::temp_directory_path() / ("s2m-fuzz-seeds-" + std::to_string(::getpid()));
    fs::create_directories(tmp);
    put(tmp, "sample.asf", asf);
    for (const char* c : {"walk", "wave"})
      put(tmp, std::string(c) + ".amc", first_frames(read_bytes(sample_dir() / (std::string(c) + ".amc")), 3));
    indexer::IndexOptions options;
    options.jobs = 1;
    std::vector<indexer::Rejected> rejected;
    const auto files = indexer::find_motion_files({tmp}, options, rejected);
    core::write_database(indexer::index_files(files, options, {}).database, tmp / "tiny.s2m");
    put(dir / "database", "tiny.s2m", read_bytes(tmp / "tiny.s2m"));
    fs::remove_all(tmp);
  }

  // Drawings as the image target reads them: the sketches' strokes at 0.3 pixels per
  // canvas unit (a 240 x 180 page), lines 2 pixels wide in ink grey 60 on paper grey 230.
  for (const auto& [name, q] : queries) {
    constexpr int kW = 240, kH = 180;
    std::string page(2 + kW * kH, static_cast<char>(230));
    page[0] = static_cast<char>(kW - 32), page[1] = static_cast<char>(kH - 32);
    bool drawn = false;
    for (const json& pose : q["poses"])
      for (const json& st : pose.value("strokes", json::array())) {
        const json& pts = st["points"];
        for (size_t k = 1; k < pts.size(); ++k) {
          const double x0 = pts[k - 1][0].get<double>() * 0.3, y0 = pts[k - 1][1].get<double>() * 0.3;
          const double x1 = pts[k][0].get<double>() * 0.3, y1 = pts[k][1].get<double>() * 0.3;
          const int steps = 1 + static_cast<int>(4 * std::hypot(x1 - x0, y1 - y0));
          for (int i = 0; i <= steps; ++i) {
            const double x = x0 + (x1 - x0) * i / steps, y = y0 + (y1 - y0) * i / steps;
            for (int dy = 0; dy < 2; ++dy)
              for (int dx = 0; dx < 2; ++dx) {
                const int px = static_cast<int>(x) + dx, py = static_cast<int>(y) + dy;
                if (px >= 0 && py >= 0 && px < kW && py < kH) page[2 + static_cast<size_t>(py * kW + px)] = 60;
              }
          }
          drawn = true;
        }
      }
    if (drawn) put(dir / "image", name + ".raw", page);
  }

  const fs::path http = dir / "http";
  // Named "refused_*" when the answer is a 4xx.
  const std::pair<const char*, const char*> gets[] = {{"page", "/"},
                                                      {"script", "/app.js"},
                                                      {"style", "/style.css"},
                                                      {"database", "/api/database"},
                                                      {"skeleton", "/api/skeleton"},
                                                      {"clip", "/api/clip?name=walk"},
                                                      {"refused_clip", "/api/clip?name=moonwalk"},
                                                      {"refused_get_query", "/api/query"},
                                                      {"refused_endpoint", "/api/nothing"},
                                                      {"refused_path", "/%2e%2e/etc/passwd"}};
  for (const auto& [name, target] : gets) put(http, std::string(name) + ".http", http_get(target));
  for (const auto& [name, q] : queries) {
    put(http, "query_" + name + ".http", http_post("/api/query", q.dump()));
    json opts = q;
    opts["top"] = 3;
    opts["text"] = "walk";
    put(http, "query_" + name + "_opts.http", http_post("/api/query", opts.dump()));
  }
  put(http, "blend.http", http_post("/api/blend", timelines[1]));
  put(http, "pipelined.http",
      http_get("/api/skeleton") + http_post("/api/query", queries.front().second.dump()) + http_get("/api/database"));
  put(
      http, "chunked.http",
      "POST /api/blend HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nTransfer-Encoding: "
      "chunked\r\n\r\n" +
          [&] {
            const std::string body = timelines[0];
            char size[16];
            std::snprintf(size, sizeof size, "%zx", body.size());
            return std::string(size) + "\r\n" + body + "\r\n0\r\n\r\n";
          }());
}

}  // namespace s2m::fuzz
