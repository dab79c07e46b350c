#pragma once
// The sketch pad's HTTP side without a socket: its routes, its limits and its error
// answers, installed on an httplib::Server. `serve` (serve_command.cc) binds, listens,
// logs and stops; the HTTP fuzz target (fuzz/) drives raw requests through the same
// Server in-process, so both see one dispatcher.
//   GET  /                  the page (index.html, app.js, style.css)
//   POST /api/query         sketch JSON as for `query` -> ranked results per key pose, and
//                           one combined ranking for several key poses or curves
//                           (engine/search.h; the answer's format is app/result_json.h)
//   POST /api/query-image?top=K&text=WORDS   a drawing on paper (the image file's bytes,
//                           PNG or JPEG) -> the strokes read from it (engine/image_strokes.h)
//                           and the one-pose answer of /api/query for them
//   GET  /api/clip?name=N   a clip's frames as standard-skeleton joint positions, 30 fps
//   POST /api/blend         a timeline of clip ranges -> the merged animation as BVH, or
//                           with ?format=json as joint positions per frame
//   GET  /api/database      the clips, the request limits and the API's version
//   GET  /api/skeleton      the standard skeleton
//   GET  /api/name_maps     the shipped name maps (for the Blender add-on's retargeting)
// Every answer of the API is JSON except the BVH; errors are {"error": "..."} with a
// 4xx status (500 only for our own bugs). The README documents the fields.

#include <httplib.h>

#include <filesystem>
#include <map>
#include <string>

#include "app/matching.h"
#include "app/web_resources.h"
#include "core/database.h"
#include "engine/search.h"

namespace s2m::app {

class SketchPad {
 public:
  // `database_name` is what /api/database calls it; `web_dir`, when not empty, serves the
  // page from that folder instead of the copy built in. Throws core::InputError for a
  // `web_dir` that is not a folder.
  SketchPad(core::Database db, const std::string& database_name, const EngineArgs& engine,
            const std::string& web_dir = "");
  SketchPad(const SketchPad&) = delete;
  SketchPad& operator=(const SketchPad&) = delete;

  const core::Database& db() const { return db_; }
  const engine::Matcher& matcher() const { return searcher_.matcher(); }

  // The routes, the body-size limit, and the answers for httplib's own errors (413 for a
  // body over kMaxBodyBytes, 400 for an unreadable request line) and for exceptions.
  void install(httplib::Server& svr) const;

 private:
  void query(const httplib::Request& req, httplib::Response& res) const;
  void query_image(const httplib::Request& req, httplib::Response& res) const;
  void clip(const httplib::Request& req, httplib::Response& res) const;
  void blend(const httplib::Request& req, httplib::Response& res) const;
  void page(const httplib::Request& req, httplib::Response& res) const;

  core::Database db_;
  engine::Searcher searcher_;
  std::map<std::string, const EmbeddedFile*> embedded_;
  std::filesystem::path web_root_;
  std::string database_json_, skeleton_json_;
};

}  // namespace s2m::app
