#include "engine/search/search.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <glm/geometric.hpp>
#include <sstream>
#include <stdexcept>

#include "core/camera.h"
#include "core/error.h"
#include "engine/match/pose_math.h"
#include "engine/match/scored.h"
#include "engine/rank/action_labels.h"
#include "engine/rank/ground.h"
#include "engine/rank/hubness.h"

namespace s2m::engine {

namespace {

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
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

void SearchRequest::check(const Query& query, const std::string& origin) const {
  // The messages the HTTP API gives for the same fields (app/server_api.cc).
  auto range = [&](const char* field, double v, double lo, double hi, bool whole) {
    if (!(v >= lo && v <= hi))
      throw core::InputError(origin, std::string("\"") + field + "\" must be a " + (whole ? "whole " : "") +
                                         "number from " + number(lo) + " to " + number(hi) + ", not " + number(v));
  };
  range("top", top, 1, kMaxTop, true);
  range("vary_actions", vary_actions, 0, kVaryPool, true);
  range("time_sigma", time_sigma, kMinTimeSigma, kMaxTimeSigma, false);
  range("curve_weight", curve_weight, 0, 1, false);
  range("curve_window", curve_window, kMinCurveWindow, kMaxCurveWindow, false);
  if (text.size() > kMaxTextBytes)
    throw core::InputError(origin, "\"text\" must be at most " + std::to_string(kMaxTextBytes) +
                                       " bytes: words the clips' names, descriptions or actions must contain");
  if (all_snapshots && query.combined())
    throw core::InputError(origin, "\"all_snapshots\" lists one key pose's snapshots; this query has " +
                                       std::to_string(query.poses.size()) + " key poses and " +
                                       std::to_string(query.curves.size()) + " curves");
}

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
  return name.size() > 2 && name.back() == 'e' &&
         inflects(name.substr(0, name.size() - 1), {"ing", "ed", "er", "ers", "es"});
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
                         uint8_t labelling) {
  const core::CameraAxes cam = core::camera_axes(yaw, pitch);
  Projection out;
  for (int j = 0; j < core::kJoints; ++j) {
    const glm::vec3 p = db.joint(static_cast<size_t>(snapshot), j);
    out.joints[j] = glm::vec2(glm::dot(cam.ex, p), glm::dot(cam.ey, p));
  }
  // Snapshot joint j was compared with sketch joint relabel(j, labelling) (pose_math.h).
  glm::vec2 pm(0.0f), qm(0.0f);
  int n = 0;
  for (int j = 0; j < core::kJoints; ++j) {
    const int k = relabel(j, labelling);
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
      const int k = relabel(j, labelling);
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
    matcher_ =
        make_ann_matcher(db.snapshots, db.motion.clips.size(), options.ann, options.ann_search, std::move(matcher_));
}

Searcher::~Searcher() = default;

MatchOptions Searcher::match_options(const SearchRequest& request) const {
  MatchOptions m;
  m.cost = request.cost.value_or(options_.cost);
  m.search = options_.search;
  m.per_clip = !request.all_snapshots;
  return m;
}

const std::vector<int>& Searcher::clip_labels() const {
  const std::lock_guard<std::mutex> lock(labels_mutex_);
  if (clip_labels_.size() != db_.motion.clips.size()) clip_labels_ = clip_action_labels(db_.motion);
  return clip_labels_;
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

std::vector<uint8_t> Searcher::searched_clips(const SearchRequest& request, std::span<const uint8_t> excluded,
                                              int& searched, std::vector<TextWord>& words) const {
  const bool text = request.text.find_first_not_of(' ') != std::string::npos;
  static const std::vector<int> kNoLabels;
  std::vector<uint8_t> out =
      text_exclusions(db_.motion, text ? clip_labels() : kNoLabels, request.text, searched, words);
  if (excluded.empty()) return out;
  if (excluded.size() != db_.motion.clips.size())
    throw std::invalid_argument("a search's excluded clips are " + std::to_string(excluded.size()) +
                                " flags for a database of " + std::to_string(db_.motion.clips.size()) + " clips");
  if (out.empty()) out.assign(excluded.size(), 0);
  for (size_t c = 0; c < out.size(); ++c) out[c] = out[c] || excluded[c];
  return out;
}

const std::vector<float>& Searcher::typical(const MatchOptions& mo, const SearchRequest& request,
                                            const std::vector<uint8_t>& mask) const {
  auto key = std::make_tuple(static_cast<int>(mo.cost), request.hub.references, request.hub.neighbours,
                             request.hub.seed, mask);
  auto it = typical_.find(key);
  if (it == typical_.end())
    it = typical_
             .emplace(std::move(key),
                      typical_similarity(db_, *matcher_, mo, request.hub, mask.empty() ? nullptr : &mask))
             .first;
  return it->second;
}

MatchResults Searcher::best_of_pose(const Query& query, const SearchRequest& request, int fetch,
                                    std::span<const uint8_t> excluded, int& searched,
                                    std::vector<TextWord>& words) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const MatchOptions mo = match_options(request);
  const std::vector<uint8_t> mask = searched_clips(request, excluded, searched, words);
  const std::vector<uint8_t>* masked = mask.empty() ? nullptr : &mask;
  const KeyPose& pose = query.poses.at(0);
  // A ground line or the hubs' correction rescores every snapshot (engine/rank/ground.h,
  // hubness.h), so the selection is the CPU's; else the backend's own (on the GPU for
  // Vulkan), the mask the matcher's (the CPU backend keeps its bounds with it).
  if (pose.ground || request.hub_weight != 0) {
    ScoredSnapshots scored = matcher_->score_all(pose.skeleton, mo);
    if (request.hub_weight != 0)
      suppress_hubs(scored, typical(mo, request, mask), static_cast<float>(request.hub_weight));
    if (pose.ground) apply_ground(scored, db_.snapshots, heights(), pose.skeleton, *pose.ground, request.ground_weight);
    return select_top_k(scored, db_.snapshots, db_.motion.clips.size(), fetch, mo.per_clip, masked);
  }
  MatchOptions filtered = mo;
  filtered.excluded_clips = masked;
  return matcher_->match(pose.skeleton, fetch, filtered);
}

SearchResult Searcher::combined(const Query& query, const SearchRequest& request, std::span<const uint8_t> excluded,
                                int32_t database) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  SearchResult out;
  out.combined = true;
  MatchOptions mo = match_options(request);
  mo.per_clip = true;
  const std::vector<uint8_t> mask = searched_clips(request, excluded, out.clips_searched, out.text_words);
  const std::vector<uint8_t>* masked = mask.empty() ? nullptr : &mask;
  // Each pose scored once, its own ranking selected from that pass, and the passes combined.
  const auto start = std::chrono::steady_clock::now();
  std::vector<ScoredSnapshots> scored;
  for (const KeyPose& p : query.poses) {
    const auto pose_start = std::chrono::steady_clock::now();
    scored.push_back(matcher_->score_all(p.skeleton, mo));
    if (request.hub_weight != 0)
      suppress_hubs(scored.back(), typical(mo, request, mask), static_cast<float>(request.hub_weight));
    if (p.ground) apply_ground(scored.back(), db_.snapshots, heights(), p.skeleton, *p.ground, request.ground_weight);
    const MatchResults r =
        select_top_k(scored.back(), db_.snapshots, db_.motion.clips.size(), request.top, true, masked);
    PoseRanking ranking;
    for (size_t i = 0; i < r.size() && r.snapshot[i] >= 0; ++i) {
      SnapshotHit h;
      h.database = database;
      h.snapshot = r.snapshot[i];
      h.clip = db_.snapshots.clip[static_cast<size_t>(h.snapshot)];
      h.score = r.score[i];
      h.yaw = wrap_yaw(r.yaw[i]);
      h.pitch = r.pitch[i];
      h.labelling = r.labelling[i];
      h.projection = project_match(db_.snapshots, p.skeleton, h.snapshot, h.yaw, h.pitch, h.labelling);
      ranking.hits.push_back(std::move(h));
    }
    ranking.milliseconds = ms_since(pose_start);
    out.poses.push_back(std::move(ranking));
  }
  bool any_trajectory = false;
  for (const Curve& c : query.curves) any_trajectory |= c.kind == CurveKind::kTrajectory;
  if (!query.curves.empty()) open_curves(any_trajectory);
  CombineOptions so;
  so.match = mo;
  so.time_sigma = request.time_sigma;
  so.curve_weight = request.curve_weight;
  so.curve_window = request.curve_window;
  std::vector<ClipMatch> ranked =
      rank_clips(db_, scored, tracks_.get(), any_trajectory ? curves_.get() : nullptr, query, so);
  if (masked) std::erase_if(ranked, [&](const ClipMatch& m) { return mask[static_cast<size_t>(m.clip)] != 0; });
  ranked.resize(std::min(ranked.size(), static_cast<size_t>(request.top)));
  for (ClipMatch& m : ranked) {
    RankedClip rc;
    rc.database = database;
    for (size_t j = 0; j < m.poses.size(); ++j) {
      const PoseHit& h = m.poses[j];
      rc.projections.push_back(
          project_match(db_.snapshots, query.poses[j].skeleton, h.snapshot, h.yaw, h.pitch, h.labelling));
    }
    rc.match = std::move(m);
    out.clips.push_back(std::move(rc));
  }
  out.milliseconds = ms_since(start);
  if (any_trajectory) out.curve_backend = curves_->name();
  return out;
}

}  // namespace s2m::engine
