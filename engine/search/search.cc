#include "engine/search/search.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <sstream>
#include <glm/geometric.hpp>
#include <stdexcept>

#include "core/camera.h"
#include "engine/rank/action_labels.h"
#include "engine/rank/ground.h"
#include "engine/match/pose_math.h"
#include "engine/match/scored.h"

namespace s2m::engine {

namespace {

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

SnapshotHit make_hit(const core::SnapshotDb& db, const Sketch2D& sketch, int32_t snapshot, float score, float yaw,
                     float pitch, uint8_t swapped) {
  SnapshotHit h;
  h.snapshot = snapshot;
  h.clip = db.clip[static_cast<size_t>(snapshot)];
  h.score = score;
  h.yaw = wrap_yaw(yaw);
  h.pitch = pitch;
  h.swapped = swapped;
  h.projection = project_match(db, sketch, snapshot, h.yaw, pitch, swapped);
  return h;
}

std::vector<SnapshotHit> hits_of(const core::SnapshotDb& db, const Sketch2D& sketch, const MatchResults& r) {
  std::vector<SnapshotHit> out;
  for (size_t i = 0; i < r.size() && r.snapshot[i] >= 0; ++i)
    out.push_back(make_hit(db, sketch, r.snapshot[i], r.score[i], r.yaw[i], r.pitch[i], r.swapped[i]));
  return out;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// excluded[clip] = 1 for the clips `text` filters out; empty when it filters none.
// `labels` [clip] are the clips' action labels; `words` gets each word's counts.
std::vector<uint8_t> text_exclusions(const core::MotionDb& m, const std::vector<int>& labels, const std::string& text,
                                     int& searched, std::vector<TextWord>& words) {
  searched = static_cast<int>(m.clips.size());
  words.clear();
  std::vector<uint8_t> out;
  if (text.find_first_not_of(' ') == std::string::npos) return out;
  std::istringstream in(lower(text));
  for (std::string w; in >> w;) words.push_back({w, 0, 0});
  out.assign(m.clips.size(), 0);
  for (size_t c = 0; c < m.clips.size(); ++c) {
    const std::string hay = lower(m.clips[c].name + " " + m.clips[c].description);
    bool all = true;
    for (TextWord& w : words) {
      const bool described = hay.find(w.word) != std::string::npos;
      const bool labelled = word_names_label(w.word, labels[c]);
      w.described += described;
      w.labelled += labelled;
      all = all && (described || labelled);
    }
    if (!all) out[c] = 1, --searched;
  }
  return out;
}

}  // namespace

bool word_names_label(const std::string& word, int label) {
  if (label < 0 || static_cast<size_t>(label) >= action_labels().size()) return false;
  const std::string& name = action_labels()[static_cast<size_t>(label)];
  // The label and its inflections: kicks, kicked, kicking, kicker(s); punches; running,
  // sitting (the last consonant doubled); dancing, dancer (a final e dropped); thrown.
  static const char* const kEndings[] = {"", "s", "es", "ed", "ing", "er", "ers", "n"};
  auto inflects = [&](const std::string& stem, std::initializer_list<const char*> endings) {
    if (word.rfind(stem, 0) != 0) return false;
    const std::string rest = word.substr(stem.size());
    for (const char* e : endings)
      if (rest == e) return true;
    return false;
  };
  for (const char* e : kEndings)
    if (word == name + e) return true;
  if (inflects(name + name.back(), {"ing", "ed", "er", "ers"})) return true;
  return name.size() > 2 && name.back() == 'e' && inflects(name.substr(0, name.size() - 1), {"ing", "ed", "er", "ers", "es"});
}

Coverage coverage(const Sketch2D& sketch) {
  using namespace core;
  struct PartJoints {
    const char* name;
    std::array<int, 4> joints;  // -1 pads
  };
  // The compared points of each part (kBoneJoint, and the pelvis for the spine).
  static constexpr PartJoints kParts[] = {
      {"spine", {kPelvis, kLowerSpine, kUpperSpine, kCollar}},
      {"head", {kLowerNeck, kUpperNeck, kHead, -1}},
      {"left_arm", {kLeftShoulder, kLeftElbow, kLeftHand, -1}},
      {"right_arm", {kRightShoulder, kRightElbow, kRightHand, -1}},
      {"left_leg", {kLeftHip, kLeftKnee, kLeftFoot, -1}},
      {"right_leg", {kRightHip, kRightKnee, kRightFoot, -1}},
  };
  Coverage c;
  for (const PartJoints& p : kParts) {
    bool any = false;
    for (int j : p.joints) {
      if (j < 0) continue;
      ++c.compared;
      if (sketch.present[j]) ++c.drawn, any = true;
    }
    if (any) c.parts.push_back(p.name);
  }
  return c;
}

Projection project_match(const core::SnapshotDb& db, const Sketch2D& sketch, int32_t snapshot, float yaw, float pitch,
                         uint8_t swapped) {
  const core::CameraAxes cam = core::camera_axes(yaw, pitch);
  Projection out;
  for (int j = 0; j < core::kJoints; ++j) {
    const glm::vec3 p = db.joint(static_cast<size_t>(snapshot), j);
    out.joints[j] = glm::vec2(glm::dot(cam.ex, p), glm::dot(cam.ey, p));
  }
  // Snapshot joint j was compared with sketch joint relabel(j, swapped) (pose_math.h).
  glm::vec2 pm(0.0f), qm(0.0f);
  int n = 0;
  for (int j = 0; j < core::kJoints; ++j) {
    const int k = relabel(j, swapped);
    if (!sketch.present[k]) continue;
    pm += out.joints[j];
    qm += sketch.joints[k];
    ++n;
  }
  float scale = 0;
  if (n > 0) {
    pm /= static_cast<float>(n);
    qm /= static_cast<float>(n);
    float num = 0, den = 0;
    for (int j = 0; j < core::kJoints; ++j) {
      const int k = relabel(j, swapped);
      if (!sketch.present[k]) continue;
      num += glm::dot(out.joints[j] - pm, sketch.joints[k] - qm);
      den += glm::dot(out.joints[j] - pm, out.joints[j] - pm);
    }
    scale = den > 0 && num > 0 ? num / den : 0;
  }
  for (int j = 0; j < core::kJoints; ++j) out.overlay[j] = qm + scale * (out.joints[j] - pm);
  return out;
}

Searcher::Searcher(const core::Database& db, const SearcherOptions& options, NoteSink note)
    : db_(db), options_(options), note_(std::move(note)) {
  std::string message;
  matcher_ = make_matcher(db.snapshots, db.motion, options.backend, &message, options.max_results);
  if (!message.empty() && note_) note_(message);
  // The candidate hook: ANN candidates rescored by the exact search, the backend behind them.
  if (options.ann)
    matcher_ = make_ann_matcher(db.snapshots, db.motion.clips.size(), options.ann, options.ann_search, std::move(matcher_));
}

Searcher::~Searcher() = default;

MatchOptions Searcher::match_options(bool per_clip) const {
  MatchOptions m;
  m.cost = options_.cost;
  m.search = options_.search;
  m.per_clip = per_clip;
  return m;
}

const std::vector<float>& Searcher::heights() const {
  if (heights_.empty()) heights_ = pelvis_heights(db_);
  return heights_;
}

void Searcher::open_curves(bool trajectory) const {
  if (!tracks_) tracks_ = std::make_unique<JointTracks>(build_joint_tracks(db_.motion));
  if (trajectory && !curves_) {
    std::string message;
    curves_ = make_curve_matcher(*tracks_, options_.backend, &message);
    if (!message.empty() && note_) note_(message);
  }
}

SearchResult Searcher::search(const Query& query, const SearchRequest& request) const {
  const bool combined = query.poses.size() > 1 || !query.curves.empty();
  if (combined && request.all_snapshots)
    throw std::invalid_argument("all snapshots are listed for one key pose; this query has " +
                                std::to_string(query.poses.size()) + " key poses and " +
                                std::to_string(query.curves.size()) + " curves");
  if (request.top < 1 || request.top > options_.max_results)
    throw std::invalid_argument("a search returns 1 to " + std::to_string(options_.max_results) + " results, not " +
                                std::to_string(request.top));
  const std::lock_guard<std::mutex> lock(mutex_);
  SearchResult out;
  out.combined = combined;
  const MatchOptions mo = match_options(!request.all_snapshots);
  if (request.text.find_first_not_of(' ') != std::string::npos && clip_labels_.size() != db_.motion.clips.size())
    clip_labels_ = clip_action_labels(db_.motion);
  const std::vector<uint8_t> excluded =
      text_exclusions(db_.motion, clip_labels_, request.text, out.clips_searched, out.text_words);
  const std::vector<uint8_t>* mask = excluded.empty() ? nullptr : &excluded;
  if (!combined) {
    // One pose: the backend's own selection (on the GPU for Vulkan), or the CPU's over
    // the clips a text filter leaves.
    const Sketch2D& sketch = query.poses[0].skeleton;
    const auto start = std::chrono::steady_clock::now();
    // The best of each clip re-ranked by consensus (engine/rank/consensus.h) over at least
    // its candidates, then cut to `top`.
    const bool rerankable = mo.per_clip && options_.consensus.candidates > 1;
    const bool consensus = rerankable && request.rerank;
    const bool vary = mo.per_clip && request.vary_actions > 1;
    int fetch = rerankable ? std::max(request.top, options_.consensus.candidates) : request.top;
    if (vary) fetch = std::max(fetch, kVaryPool);
    // A ground line rescores every snapshot (engine/rank/ground.h), so the selection is the CPU's.
    const std::optional<GroundLine>& ground = query.poses[0].ground;
    MatchResults r;
    if (ground) {
      ScoredSnapshots scored = matcher_->score_all(sketch, mo);
      apply_ground(scored, db_.snapshots, heights(), sketch, *ground);
      r = select_top_k(scored, db_.snapshots, db_.motion.clips.size(), fetch, mo.per_clip, mask);
    } else {
      // A text filter is the matcher's mask (the CPU backend keeps its bounds with it).
      MatchOptions filtered = mo;
      filtered.excluded_clips = mask;
      r = matcher_->match(sketch, fetch, filtered);
    }
    std::vector<double> risk, spread;
    if (consensus)
      apply_consensus(db_.snapshots, r, options_.consensus, &risk,
                      options_.error_model ? options_.error_model->temperature : 0, &spread);
    if (vary && request.rerank) {
      if (clip_labels_.size() != db_.motion.clips.size()) clip_labels_ = clip_action_labels(db_.motion);
      apply_action_variety(db_.snapshots, clip_labels_, r, request.vary_actions, &risk, &spread);
    }
    if (request.rerank) r.resize(std::min(r.size(), static_cast<size_t>(request.top)));
    std::vector<SnapshotHit> hits = hits_of(db_.snapshots, sketch, r);
    if (!request.rerank)
      for (SnapshotHit& h : hits) h.pose = db_.snapshots.joints(h.snapshot);
    for (size_t i = 0; i < hits.size() && i < risk.size(); ++i) {
      hits[i].risk = risk[i];
      if (options_.error_model && i < spread.size() && spread[i] >= 0)
        hits[i].error_estimate = options_.error_model->estimate(spread[i], hits[i].score);
    }
    out.poses.push_back({std::move(hits), ms_since(start)});
    return out;
  }
  // Several poses or curves: each pose scored once, its own ranking selected from that
  // pass, and the passes combined.
  const auto start = std::chrono::steady_clock::now();
  std::vector<ScoredSnapshots> scored;
  for (const KeyPose& p : query.poses) {
    const auto pose_start = std::chrono::steady_clock::now();
    scored.push_back(matcher_->score_all(p.skeleton, mo));
    if (p.ground) apply_ground(scored.back(), db_.snapshots, heights(), p.skeleton, *p.ground);
    const MatchResults r =
        select_top_k(scored.back(), db_.snapshots, db_.motion.clips.size(), request.top, true, mask);
    out.poses.push_back({hits_of(db_.snapshots, p.skeleton, r), ms_since(pose_start)});
  }
  bool any_trajectory = false;
  for (const Curve& c : query.curves) any_trajectory |= c.kind == CurveKind::kTrajectory;
  if (!query.curves.empty()) open_curves(any_trajectory);
  SearchOptions so;
  so.match = mo;
  so.time_sigma = request.time_sigma;
  so.curve_weight = request.curve_weight;
  so.curve_window = request.curve_window;
  std::vector<ClipMatch> ranked =
      rank_clips(db_, scored, tracks_.get(), any_trajectory ? curves_.get() : nullptr, query, so);
  if (mask)
    std::erase_if(ranked, [&](const ClipMatch& m) { return excluded[static_cast<size_t>(m.clip)] != 0; });
  ranked.resize(std::min(ranked.size(), static_cast<size_t>(request.top)));
  for (ClipMatch& m : ranked) {
    RankedClip rc;
    for (size_t j = 0; j < m.poses.size(); ++j) {
      const PoseHit& h = m.poses[j];
      rc.projections.push_back(
          project_match(db_.snapshots, query.poses[j].skeleton, h.snapshot, h.yaw, h.pitch, h.swapped));
    }
    rc.match = std::move(m);
    out.clips.push_back(std::move(rc));
  }
  out.milliseconds = ms_since(start);
  if (any_trajectory) out.curve_backend = curves_->name();
  return out;
}

}  // namespace s2m::engine
