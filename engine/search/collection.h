#pragma once
// One or more databases searched as one: the search every front end calls (`query`,
// `serve` and the Blender add-on's requests through it, `eval`).
//
// Each database keeps its own Searcher (its matcher, its error model). A one-pose query
// takes each database's best results by score and merges them: every list is the best
// of its database by a score that depends on the sketch and that database's clip only,
// so the best of the union lie among the databases' best and merging by score finds
// them (ties: the earlier database, then its own order). The merged list is then ranked
// once, as one database holding them all would rank it: consensus over its first
// candidates (engine/rank/consensus.h; each result's error estimate from the error model
// of its own database), action variety, the cut to `top`. Several key poses or curves:
// each database's best clips and each pose's best snapshots, merged by score.
//
// Results carry their database's place (SnapshotHit::database, RankedClip::database);
// with several databases a clip is named "K:NAME" (clip_name), K that place.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/database.h"
#include "engine/search/search.h"

namespace s2m::engine {

class Collection {
 public:
  // One database of the collection: `db` must outlive the collection; `name` is what
  // results call it (the file as given).
  struct Member {
    const core::Database* db = nullptr;
    std::string name;
    SearcherOptions options;
  };
  // Throws std::invalid_argument for no member or a null database, and as Searcher does.
  explicit Collection(std::vector<Member> members, NoteSink note = {});
  Collection(const core::Database& db, const std::string& name, const SearcherOptions& options, NoteSink note = {});
  ~Collection();
  Collection(const Collection&) = delete;
  Collection& operator=(const Collection&) = delete;

  // request.check() first (core::InputError naming "query"); throws std::invalid_argument
  // for a `top` past a database's SearcherOptions::max_results or excluded clips that are
  // not one flag per clip of the collection, and core::InputError as the matchers do.
  // Thread-safe; each database serves one search at a time.
  SearchResult search(const Query& query, const SearchRequest& request) const;

  size_t size() const { return members_.size(); }
  const core::Database& database(size_t k) const { return *members_[k].db; }
  const std::string& name(size_t k) const { return members_[k].name; }
  const Searcher& searcher(size_t k) const { return *searchers_[k]; }
  // The first clip of database k in the collection's numbering (SearchRequest::excluded_clips).
  size_t first_clip(size_t k) const { return first_clip_[k]; }
  size_t clip_count() const { return first_clip_.back(); }
  size_t snapshot_count() const;

  // A clip as results name it: "NAME" with one database, "K:NAME" with several.
  std::string clip_name(size_t database, int32_t clip) const;
  // The database and clip a name (as clip_name gives it) refers to; throws
  // core::UnknownClipError naming `origin`, and with several databases the K:NAME rule.
  std::pair<size_t, int32_t> find_clip(const std::string& name, const std::string& origin) const;

 private:
  SearchResult search_pose(const Query& query, const SearchRequest& request) const;
  SearchResult search_combined(const Query& query, const SearchRequest& request) const;
  std::span<const uint8_t> excluded(const SearchRequest& request, size_t k) const;

  std::vector<Member> members_;
  std::vector<std::unique_ptr<Searcher>> searchers_;
  std::vector<size_t> first_clip_;  // [database], and the total last
};

}  // namespace s2m::engine
