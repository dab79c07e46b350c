#pragma once
// The search of one database: a Searcher holds the database, its pose matcher and, made
// when a query first needs them, the joint tracks and the curve matcher. It scores each
// key pose once and returns the best results by score: one pose's best snapshots (the
// best of each clip), or, for several key poses or curves, each pose's own best and the
// combined ranking of clips (engine/rank/combine.h: Equations 3.5 and 3.6).
//
// Front ends do not call it: they call engine::Collection (collection.h), which searches
// one or more databases as one and ranks one pose's results (consensus, action variety)
// once, over all of them. The request (SearchRequest) and the results (SearchResult)
// are defined here. Angles are radians; the JSON and text edges (app/) turn them into
// degrees.

#include <array>
#include <cstdint>
#include <functional>
#include <glm/vec2.hpp>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "core/database.h"
#include "engine/match/ann.h"
#include "engine/match/curve.h"
#include "engine/match/curve_matcher.h"
#include "engine/match/matcher.h"
#include "engine/rank/combine.h"
#include "engine/rank/consensus.h"
#include "engine/rank/ground.h"
#include "engine/rank/hubness.h"
#include "engine/sketch/query.h"

namespace s2m::engine {

// How one database is searched, fixed for its life.
struct SearcherOptions {
  Backend backend = Backend::kAuto;
  Cost cost = Cost::kPoints;
  CameraSearch search;
  int max_results = 10;  // the most results a request will ask for (SearchRequest::top; the Vulkan backend has a limit)
  // When set, pose matching takes its candidates from this ANN index (engine/match/ann.h)
  // and rescores them exactly; `backend` still serves sketches the index cannot describe.
  std::shared_ptr<const AnnIndex> ann;
  AnnSearch ann_search;
  // One key pose's results re-ranked by consensus (engine/rank/consensus.h); candidates
  // <= 1: off. A collection ranks with its first database's.
  ConsensusOptions consensus;
  // Maps a result's risk and score to an estimate of its pose error; none: no estimate.
  std::optional<ErrorModel> error_model;
};

// One search's request: the same for every front end (the command line, the HTTP API,
// the accuracy test), checked by check() with the same bounds everywhere.
struct SearchRequest {
  static constexpr int kDefaultTop = 10;
  static constexpr int kMaxTop = 1000;  // within the Vulkan backend's kVulkanMaxResults
  static constexpr size_t kMaxTextBytes = 200;
  static constexpr double kMinTimeSigma = 0.01, kMaxTimeSigma = 60;    // seconds
  static constexpr double kMinCurveWindow = 0.1, kMaxCurveWindow = 5;  // seconds

  int top = kDefaultTop;       // results per key pose, and combined clips
  bool all_snapshots = false;  // a one-pose query: every snapshot, not the best of each clip
  double time_sigma = 0.5;     // CombineOptions (engine/rank/combine.h)
  double curve_weight = 0.01;
  double curve_window = 1.0;
  // Words that filter the clips searched ("kick", "walk slow"): each must occur in a
  // clip's name or description (any case) or name its action label (word_names_label:
  // "kick" finds Mawashigeri, "punches" boxing); empty: every clip.
  std::string text;
  // A one-pose query: places 2 to vary_actions go to actions not yet shown among the
  // first kVaryPool clips (engine/rank/consensus.h, action variety); 0 or 1: off.
  // Applied after consensus.
  int vary_actions = 0;

  // What the accuracy test (eval/) varies; a user's request leaves them as they are.
  std::optional<Cost> cost;  // instead of the database's (SearcherOptions::cost)
  // [clip of the collection, the first database's clips first]: nonzero for a clip left
  // out of the search (eval's leave-out of subjects); empty: none.
  std::span<const uint8_t> excluded_clips;
  // Every score less hub_weight times the snapshot's typical similarity over `hub`'s
  // reference drawings of the searched clips (engine/rank/hubness.h); 0: off.
  double hub_weight = 0;
  HubnessOptions hub;
  double ground_weight = kGroundWeight;  // of a key pose's ground line (engine/rank/ground.h)

  // Throws core::InputError naming `origin` and the field ("top", "vary_actions",
  // "time_sigma", "curve_weight", "curve_window", "text", "all_snapshots") for a value
  // out of its bounds or one `query` cannot take (all_snapshots of several key poses).
  void check(const Query& query, const std::string& origin) const;
};

// Whether `word` names action label `label` (lower case; the label or an inflection of
// it: "kicks", "kicking", "running", "dancer"; not "runway" or "situation"). False for -1.
bool word_names_label(const std::string& word, int label);

// One word of a text filter and how many clips it leaves, by what: "0 described as punch;
// 3 labelled punch" (a clip may count in both).
struct TextWord {
  std::string word;   // lower case
  int described = 0;  // clips whose name or description has it
  int labelled = 0;   // clips whose action label it names
};

// A matched snapshot seen through its matched camera.
struct Projection {
  // Screen metres, x right, y up, pelvis at the origin: the snapshot's joints.
  std::array<glm::vec2, core::kJoints> joints{};
  // The same figure scaled and moved (least squares over the drawn joints, each
  // snapshot joint paired with the sketch joint its labelling compared it with) to lie
  // over the sketch: sketch units, y up.
  std::array<glm::vec2, core::kJoints> overlay{};
};

// One snapshot as a key pose matched it.
struct SnapshotHit {
  int32_t database = 0;  // its database's place in the collection
  int32_t snapshot = -1;
  int32_t clip = -1;  // of its database
  float score = 0;
  float yaw = 0, pitch = 0;  // radians, yaw in [0, 2 pi)
  uint8_t labelling = 0;     // bit 0: arms swapped, bit 1: legs swapped (engine/match/pose_math.h)
  Projection projection;
  double risk_deg = -1;  // consensus risk (engine/rank/consensus.h); -1: not among the candidates re-ranked
  // Its expected disagreement with the consensus candidates under the error model's
  // temperature (kSpreadTemperature without one): what the estimate reads. Every result
  // of a re-ranked one-pose search has it, those past the candidates and those variety
  // promoted included; -1: not re-ranked.
  double spread_deg = -1;
  double error_estimate_deg = -1;  // estimated pose error (SearcherOptions::error_model); -1: none
  bool promoted = false;           // action variety moved it up to show another action
};

// A key pose matched on its own: its best `top` results, best first.
struct PoseRanking {
  std::vector<SnapshotHit> hits;
  double milliseconds = 0;
};

// A clip of the combined ranking, with the projection of each key pose's hit.
struct RankedClip {
  int32_t database = 0;  // its database's place in the collection; match.clip is of that database
  ClipMatch match;
  std::vector<Projection> projections;  // [key pose]
};

struct SearchResult {
  std::vector<PoseRanking> poses;    // [key pose]
  bool combined = false;             // several key poses or any curve: `clips` holds the ranking
  std::vector<RankedClip> clips;     // the best `top` clips
  double milliseconds = 0;           // the combined ranking, scoring included
  std::string curve_backend;         // empty when no trajectory curve was matched
  int clips_searched = 0;            // clips the text filter let through (all without one)
  std::vector<TextWord> text_words;  // per word of the filter, what each left; empty without one
};

// `where` messages (backend fallbacks) go to `note`.
using NoteSink = std::function<void(const std::string&)>;

class Searcher {
 public:
  // `db` must outlive the searcher. Throws as make_matcher does.
  Searcher(const core::Database& db, const SearcherOptions& options, NoteSink note = {});
  ~Searcher();

  // One key pose's best `fetch` results by score, best first (the best of each clip
  // unless request.all_snapshots), over the clips neither the text filter nor
  // `excluded` ([clip], nonzero: out; empty: none) leaves out. `searched` and `words`
  // receive what the text filter left. Thread-safe (one search at a time: each already
  // uses every core, or the one GPU queue). Throws core::InputError as the matchers do
  // for a sketch too small to compare.
  MatchResults best_of_pose(const Query& query, const SearchRequest& request, int fetch,
                            std::span<const uint8_t> excluded, int& searched, std::vector<TextWord>& words) const;
  // Several key poses or curves: each pose's best `request.top` snapshots (the best of
  // each clip) and the best `request.top` clips by Equations 3.5 and 3.6, with
  // projections; hits and clips name database `database`.
  SearchResult combined(const Query& query, const SearchRequest& request, std::span<const uint8_t> excluded,
                        int32_t database) const;

  const core::Database& database() const { return db_; }
  const Matcher& matcher() const { return *matcher_; }
  const SearcherOptions& options() const { return options_; }
  MatchOptions match_options(const SearchRequest& request) const;
  // Each clip's action label (clip_action_labels), made on first use.
  const std::vector<int>& clip_labels() const;

 private:
  void open_curves(bool trajectory) const;
  // Each snapshot's pelvis height over its clip's ground level, made on the first query with a
  // ground line (engine/rank/ground.h).
  const std::vector<float>& heights() const;
  // The clips searched: the text filter's and `excluded` together; empty when every clip is.
  std::vector<uint8_t> searched_clips(const SearchRequest& request, std::span<const uint8_t> excluded, int& searched,
                                      std::vector<TextWord>& words) const;
  // The typical similarities of request.hub over the clips `mask` leaves (hubness.h),
  // made on first use for each cost, mask and reference count.
  const std::vector<float>& typical(const MatchOptions& mo, const SearchRequest& request,
                                    const std::vector<uint8_t>& mask) const;

  const core::Database& db_;
  SearcherOptions options_;
  NoteSink note_;
  std::unique_ptr<Matcher> matcher_;
  mutable std::mutex mutex_;
  // Made on the first query with curves: the tracks hold every joint of every clip.
  mutable std::unique_ptr<JointTracks> tracks_;
  mutable std::unique_ptr<CurveMatcher> curves_;
  mutable std::vector<float> heights_;
  // Made on the first query asking for labels (a text filter, action variety): off the
  // path of every other query.
  mutable std::vector<int> clip_labels_;
  mutable std::mutex labels_mutex_;
  // By cost, references, neighbours, seed and mask.
  mutable std::map<std::tuple<int, int, int, uint64_t, std::vector<uint8_t>>, std::vector<float>> typical_;
};

// How much of the figure a sketch gives the matcher: the compared points (the pelvis
// and the 18 joints ending a compared bone, pose_math.h) it drew, and the parts those
// belong to. After the spine alone every snapshot fits; results say so.
struct Coverage {
  int drawn = 0;                   // compared points drawn
  int compared = 0;                // compared points in all (19)
  std::vector<std::string> parts;  // "spine", "head", "left_arm", ... with a drawn point
  double share() const { return compared ? static_cast<double>(drawn) / compared : 0.0; }
};
Coverage coverage(const Sketch2D& sketch);

// Snapshot `snapshot` seen through camera (yaw, pitch), fitted over `sketch` with
// `labelling` (Projection).
Projection project_match(const core::SnapshotDb& db, const Sketch2D& sketch, int32_t snapshot, float yaw, float pitch,
                         uint8_t labelling);

}  // namespace s2m::engine
