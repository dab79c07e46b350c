#pragma once
// The sketch pad's HTTP side without a socket: its routes, its limits and its error
// answers, installed on an httplib::Server. `serve` (serve_run.cc) binds, listens,
// logs and stops; the HTTP fuzz target (fuzz/) drives raw requests through the same
// Server in-process, so both see one dispatcher.
//   GET  /                  the page (index.html, app.js, style.css)
//   POST /api/query         sketch JSON as for `query` -> ranked results per key pose, and
//                           one combined ranking for several key poses or curves
//                           (engine/search/search.h; the answer's format is app/result_json.h)
//   POST /api/query-image?top=K&text=WORDS   a drawing on paper (the image file's bytes,
//                           PNG or JPEG) -> the strokes read from it (engine/sketch/image_strokes.h)
//                           and the one-pose answer of /api/query for them
//   GET  /api/clip?name=N   a clip's frames as standard-skeleton joint positions, 30 fps
//   POST /api/blend         a timeline of clip ranges -> the merged animation as BVH, or
//                           with ?format=json as joint positions per frame
//   GET  /api/database      the clips, the request limits and the API's version
//   GET  /api/skeleton      the standard skeleton
//   GET  /api/name_maps     the shipped name maps (for the Blender add-on's retargeting)
//   POST /api/rig_map       an armature's bones -> the indexer's map for it (server_api.h)
// Every answer of the API is JSON except the BVH; errors are {"error": "..."} with a
// 4xx status (500 only for our own bugs). docs/api.md documents the fields.
//
// Several database files are served as one collection (engine/search/collection.h),
// searched and ranked as one database holding them all would be. A clip is then
// named "K:NAME" everywhere in the API, K its file's position in the list (0, 1, ...):
// in results, in /api/clip and /api/blend's timelines and in /api/database's clip list,
// as `query` prints them. A timeline may take ranges from several files.

#include <httplib.h>

#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "app/matching.h"
#include "app/web_resources.h"
#include "core/database.h"
#include "engine/search/collection.h"

namespace s2m::app {

class SketchPad {
 public:
  // `database_name` is what /api/database calls it; `web_dir`, when not empty, serves the
  // page from that folder instead of the copy built in. Throws core::InputError for a
  // `web_dir` that is not a folder.
  SketchPad(core::Database db, const std::string& database_name, const EngineArgs& engine,
            const std::string& web_dir = "");
  // Several databases, `names[k]` and `engines[k]` (its ANN index, its error model) for
  // `dbs[k]`. Throws std::invalid_argument when the lists differ in length or are empty.
  SketchPad(std::vector<core::Database> dbs, const std::vector<std::string>& names,
            const std::vector<EngineArgs>& engines, const std::string& web_dir = "");
  SketchPad(const SketchPad&) = delete;
  SketchPad& operator=(const SketchPad&) = delete;

  // The first database and its matcher; the counts are over all of them.
  const core::Database& db() const { return dbs_.front(); }
  const engine::Matcher& matcher() const { return collection_->searcher(0).matcher(); }
  const engine::Collection& collection() const { return *collection_; }
  size_t database_count() const { return collection_->size(); }
  size_t clip_count() const { return collection_->clip_count(); }
  size_t snapshot_count() const { return collection_->snapshot_count(); }

  // The routes, the body-size limit (for every body: with a Content-Length, chunked or
  // neither, refused as it arrives), admit() as the pre-routing handler, and the answers
  // for httplib's own errors (413 for a body over kMaxBodyBytes, 400 for an unreadable
  // request line) and for exceptions.
  void install(httplib::Server& svr) const;

  // A Host name served besides localhost, 127.0.0.1 and [::1] (serve's --host, --allowed-host).
  void allow_host(const std::string& name);
  // Before a request's body is read: 403 for a Host this server does not answer to (a page
  // on another site whose name was pointed at this machine: DNS rebinding), 431 for more
  // than kMaxHeaders headers, 415 for a POST whose Content-Type the route does not take (a
  // cross-origin form can only send form and text types). Handled when refused.
  httplib::Server::HandlerResponse admit(const httplib::Request& req, httplib::Response& res) const;

 private:
  void query(const httplib::Request& req, httplib::Response& res) const;
  void query_image(const httplib::Request& req, httplib::Response& res) const;
  void clip(const httplib::Request& req, httplib::Response& res) const;
  void blend(const httplib::Request& req, httplib::Response& res) const;
  void page(const httplib::Request& req, httplib::Response& res) const;

  // The answer of the collection to one query, as JSON (app/result_json.h).
  nlohmann::json search(const engine::Query& query, const engine::SearchRequest& request) const;

  std::vector<std::string> allowed_hosts_ = {"localhost", "127.0.0.1", "::1"};
  std::vector<core::Database> dbs_;  // never resized after construction: the collection refers to them
  std::unique_ptr<engine::Collection> collection_;
  std::map<std::string, const EmbeddedFile*> embedded_;
  std::filesystem::path web_root_;
  std::string database_json_, skeleton_json_;
};

}  // namespace s2m::app
