#pragma once
// One search for every front end (`query`, `serve`, the benchmarks): a Searcher holds
// the database, the pose matcher and, made when a query first needs them, the joint
// tracks and the curve matcher. search() scores each key pose once and returns each
// pose's own ranking, the combined ranking of clips for several key poses or curves
// (engine/rank/combine.h: Equations 3.5 and 3.6), and every result's snapshot seen through
// the camera its match found. Angles are radians; the JSON and text edges (app/) turn
// them into degrees.

#include <array>
#include <functional>
#include <glm/vec2.hpp>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/database.h"
#include "engine/match/ann.h"
#include "engine/rank/combine.h"
#include "engine/rank/consensus.h"
#include "engine/match/curve.h"
#include "engine/match/curve_matcher.h"
#include "engine/match/matcher.h"
#include "engine/sketch/query.h"

namespace s2m::engine {

struct SearcherOptions {
  Backend backend = Backend::kAuto;
  Cost cost = Cost::kPoints;
  CameraSearch search;
  int max_results = 10;  // the most results a request will ask for (the Vulkan backend has a limit)
  // When set, pose matching takes its candidates from this ANN index (engine/match/ann.h) and
  // rescores them exactly; `backend` still serves sketches the index cannot describe.
  std::shared_ptr<const AnnIndex> ann;
  AnnSearch ann_search;
  // One key pose's results re-ranked by consensus (engine/rank/consensus.h); candidates <= 1: off.
  ConsensusOptions consensus;
  // Maps a result's risk and score to an estimate of its pose error; none: no estimate.
  std::optional<ErrorModel> error_model;
};

struct SearchRequest {
  int top = 10;                // results per key pose, and combined clips
  bool all_snapshots = false;  // a one-pose query: every snapshot, not the best of each clip
  double time_sigma = 0.5;     // SearchOptions (combine.h)
  double curve_weight = 0.01;
  double curve_window = 1.0;
  // Words that filter the clips searched ("kick", "walk slow"): each must occur in a
  // clip's name or description (any case) or name its action label (word_names_label:
  // "kick" finds Mawashigeri, "punches" boxing); empty: every clip.
  std::string text;
  // A one-pose query re-ranked by consensus and diversity (SearcherOptions::consensus).
  // false: the best of each clip by score, at least consensus.candidates of them (more
  // than `top`), each with its pose, for a re-ranking across several databases
  // (app/shards.h re-ranks their merged list as one database's search would).
  bool rerank = true;
  // A one-pose query: places 2 to vary_actions go to actions not yet shown among the
  // first kVaryPool clips (engine/rank/consensus.h, action variety); 0 or 1: off. Applied
  // after consensus, with rerank.
  int vary_actions = 0;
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
  int32_t snapshot = -1;
  int32_t clip = -1;
  float score = 0;
  float yaw = 0, pitch = 0;  // radians, yaw in [0, 2 pi)
  uint8_t swapped = 0;       // bit 0: arms swapped, bit 1: legs swapped
  Projection projection;
  double risk = -1;            // consensus risk, degrees (engine/rank/consensus.h); -1: not re-ranked
  double error_estimate = -1;  // estimated pose error, degrees (SearcherOptions::error_model); -1: none
  std::optional<core::JointPositions> pose;  // the snapshot's joints, when SearchRequest::rerank is false
};

// A key pose matched on its own: its best `top` results, best first.
struct PoseRanking {
  std::vector<SnapshotHit> hits;
  double milliseconds = 0;
};

// A clip of the combined ranking, with the projection of each key pose's hit.
struct RankedClip {
  ClipMatch match;
  std::vector<Projection> projections;  // [key pose]
};

struct SearchResult {
  std::vector<PoseRanking> poses;  // [key pose]
  bool combined = false;           // several key poses or any curve: `clips` holds the ranking
  std::vector<RankedClip> clips;   // the best `top` clips
  double milliseconds = 0;         // the combined ranking, scoring included
  std::string curve_backend;       // empty when no trajectory curve was matched
  int clips_searched = 0;          // clips the text filter let through (all without one)
  std::vector<TextWord> text_words;  // per word of the filter, what each left; empty without one
};

// `where` messages (backend fallbacks) go to `note`.
using NoteSink = std::function<void(const std::string&)>;

class Searcher {
 public:
  // `db` must outlive the searcher. Throws as make_matcher does.
  Searcher(const core::Database& db, const SearcherOptions& options, NoteSink note = {});
  ~Searcher();

  // Thread-safe: searches run one at a time (each already uses every core, or the one
  // GPU queue). Throws std::invalid_argument for all_snapshots with several poses or
  // curves, and core::InputError as the matchers do for a sketch too small to compare.
  SearchResult search(const Query& query, const SearchRequest& request) const;

  const core::Database& database() const { return db_; }
  const Matcher& matcher() const { return *matcher_; }
  const SearcherOptions& options() const { return options_; }
  MatchOptions match_options(bool per_clip) const;

 private:
  void open_curves(bool trajectory) const;
  // Each snapshot's pelvis height over its clip's floor, made on the first query with a
  // ground line (engine/rank/ground.h).
  const std::vector<float>& heights() const;

  const core::Database& db_;
  SearcherOptions options_;
  NoteSink note_;
  std::unique_ptr<Matcher> matcher_;
  mutable std::mutex mutex_;
  // Made on the first query with curves: the tracks hold every joint of every clip.
  mutable std::unique_ptr<JointTracks> tracks_;
  mutable std::unique_ptr<CurveMatcher> curves_;
  mutable std::vector<float> heights_;
  // Each clip's action label (clip_action_labels), made on the first query asking for
  // action variety: off the path of every other query.
  mutable std::vector<int> clip_labels_;
};

// How much of the figure a sketch gives the matcher: the compared points (the pelvis
// and the 18 joints ending a compared bone, pose_math.h) it drew, and the parts those
// belong to. After the spine alone every snapshot fits; results say so.
struct Coverage {
  int drawn = 0;                           // compared points drawn
  int compared = 0;                        // compared points in all (19)
  std::vector<std::string> parts;          // "spine", "head", "left_arm", ... with a drawn point
  double share() const { return compared ? static_cast<double>(drawn) / compared : 0.0; }
};
Coverage coverage(const Sketch2D& sketch);

// Snapshot `snapshot` seen through camera (yaw, pitch), fitted over `sketch` with
// labelling `swapped` (Projection).
Projection project_match(const core::SnapshotDb& db, const Sketch2D& sketch, int32_t snapshot, float yaw, float pitch,
                         uint8_t swapped);

}  // namespace s2m::engine
