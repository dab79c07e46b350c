#include "engine/search/collection.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <stdexcept>

#include "core/error.h"
#include "engine/match/pose_math.h"

namespace s2m::engine {

namespace {

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

// One entry of a merged list: its database and its place in that database's list.
struct Entry {
  size_t database, rank;
  double score;
};

// The lists' entries by score, best first; ties: the earlier database, then its own order.
std::vector<Entry> merge_by_score(const std::vector<std::vector<double>>& scores) {
  std::vector<Entry> out;
  for (size_t k = 0; k < scores.size(); ++k)
    for (size_t r = 0; r < scores[k].size(); ++r) out.push_back({k, r, scores[k][r]});
  if (scores.size() > 1)
    std::stable_sort(out.begin(), out.end(), [](const Entry& a, const Entry& b) { return a.score > b.score; });
  return out;
}

// Adds one database's text-filter counts to the collection's (the same words in each).
void add_text_counts(SearchResult& out, int searched, const std::vector<TextWord>& words) {
  out.clips_searched += searched;
  if (out.text_words.empty()) {
    out.text_words = words;
    return;
  }
  for (size_t w = 0; w < words.size() && w < out.text_words.size(); ++w) {
    out.text_words[w].described += words[w].described;
    out.text_words[w].labelled += words[w].labelled;
  }
}

template <typename T>
void permute(std::vector<T>& v, const std::vector<size_t>& order) {
  if (v.size() < order.size()) return;
  const std::vector<T> copy(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(order.size()));
  for (size_t i = 0; i < order.size(); ++i) v[i] = copy[order[i]];
}

}  // namespace

Collection::Collection(std::vector<Member> members, NoteSink note) : members_(std::move(members)) {
  if (members_.empty()) throw std::invalid_argument("a collection needs at least one database");
  first_clip_.push_back(0);
  for (const Member& m : members_) {
    if (!m.db) throw std::invalid_argument("a collection's database is missing (" + m.name + ")");
    searchers_.push_back(std::make_unique<Searcher>(*m.db, m.options, note));
    first_clip_.push_back(first_clip_.back() + m.db->motion.clips.size());
  }
}

Collection::Collection(const core::Database& db, const std::string& name, const SearcherOptions& options, NoteSink note)
    : Collection(std::vector<Member>{Member{&db, name, options}}, std::move(note)) {}

Collection::~Collection() = default;

size_t Collection::snapshot_count() const {
  size_t n = 0;
  for (const Member& m : members_) n += m.db->snapshots.size();
  return n;
}

std::string Collection::clip_name(size_t database, int32_t clip) const {
  const std::string& name = members_[database].db->motion.clips[static_cast<size_t>(clip)].name;
  return members_.size() == 1 ? name : std::to_string(database) + ":" + name;
}

std::pair<size_t, int32_t> Collection::find_clip(const std::string& name, const std::string& origin) const {
  if (members_.size() == 1) return {0, core::find_clip(members_[0].db->motion, name, origin)};
  const size_t colon = name.find(':');
  size_t k = members_.size();
  if (colon != std::string::npos && colon > 0 && colon <= 4 && name.find_first_not_of("0123456789") == colon)
    k = std::stoul(name.substr(0, colon));
  if (k >= members_.size()) {
    std::string files;
    for (size_t i = 0; i < members_.size(); ++i) files += (i ? ", " : "") + std::to_string(i) + ": " + members_[i].name;
    throw core::UnknownClipError(origin, "no clip \"" + name + "\": with " + std::to_string(members_.size()) +
                                             " databases a clip is named K:NAME, K the database (" + files + ")");
  }
  return {k, core::find_clip(members_[k].db->motion, name.substr(colon + 1), origin)};
}

std::span<const uint8_t> Collection::excluded(const SearchRequest& request, size_t k) const {
  if (request.excluded_clips.empty()) return {};
  return request.excluded_clips.subspan(first_clip_[k], first_clip_[k + 1] - first_clip_[k]);
}

SearchResult Collection::search(const Query& query, const SearchRequest& request) const {
  request.check(query, "query");
  for (size_t k = 0; k < members_.size(); ++k)
    if (request.top > members_[k].options.max_results)
      throw std::invalid_argument("a search returns 1 to " + std::to_string(members_[k].options.max_results) +
                                  " results, not " + std::to_string(request.top));
  if (!request.excluded_clips.empty() && request.excluded_clips.size() != clip_count())
    throw std::invalid_argument("a search's excluded clips are " + std::to_string(request.excluded_clips.size()) +
                                " flags for a collection of " + std::to_string(clip_count()) + " clips");
  return query.combined() ? search_combined(query, request) : search_pose(query, request);
}

SearchResult Collection::search_pose(const Query& query, const SearchRequest& request) const {
  const auto start = std::chrono::steady_clock::now();
  const ConsensusOptions& consensus = members_[0].options.consensus;
  const bool per_clip = !request.all_snapshots;
  // The best of each clip re-ranked by consensus over at least its candidates, then by
  // action variety over at least its pool, then cut to `top`.
  const bool rerank = per_clip && consensus.candidates > 1;
  const bool vary = per_clip && request.vary_actions > 1;
  int fetch = rerank ? std::max(request.top, consensus.candidates) : request.top;
  if (vary) fetch = std::max(fetch, kVaryPool);

  SearchResult out;
  std::vector<MatchResults> lists;
  std::vector<std::vector<double>> scores;
  for (size_t k = 0; k < members_.size(); ++k) {
    int searched = 0;
    std::vector<TextWord> words;
    lists.push_back(searchers_[k]->best_of_pose(query, request, fetch, excluded(request, k), searched, words));
    add_text_counts(out, searched, words);
    const MatchResults& r = lists.back();
    std::vector<double> s;
    for (size_t i = 0; i < r.size() && r.snapshot[i] >= 0; ++i) s.push_back(r.score[i]);
    scores.push_back(std::move(s));
  }
  std::vector<Entry> entries = merge_by_score(scores);
  std::vector<uint8_t> promoted;
  if (entries.size() > static_cast<size_t>(fetch)) entries.resize(static_cast<size_t>(fetch));
  auto snapshot_of = [&](const Entry& e) { return lists[e.database].snapshot[e.rank]; };

  // Consensus over the merged list; each entry's spread under its own database's error
  // model's temperature (kSpreadTemperature without one), what its estimate reads.
  std::vector<double> risk, spread;
  std::vector<core::JointPositions> poses;  // of the consensus candidates, in the merged order
  std::vector<float> merged_scores;
  auto temperature = [&](size_t k) {
    const std::optional<ErrorModel>& model = members_[k].options.error_model;
    return model ? model->temperature : kSpreadTemperature;
  };
  auto pose_of = [&](const Entry& e) {
    return members_[e.database].db->snapshots.joints(static_cast<size_t>(snapshot_of(e)));
  };
  if (rerank && entries.size() > 1) {
    for (const Entry& e : entries) {
      merged_scores.push_back(lists[e.database].score[e.rank]);
      if (poses.size() < static_cast<size_t>(consensus.candidates)) poses.push_back(pose_of(e));
    }
    const ConsensusOrder order = consensus_order(poses, merged_scores, consensus, temperature(entries[0].database));
    std::vector<Entry> reordered;
    for (size_t i = 0; i < entries.size(); ++i) reordered.push_back(entries[order.order[i]]);
    risk = order.risk;
    spread = order.spread;
    // Databases whose model reads another temperature: their entries' spread under it.
    std::map<double, std::vector<double>> other;
    for (size_t i = 0; i < reordered.size() && i < poses.size(); ++i) {
      const double t = temperature(reordered[i].database);
      if (t == temperature(entries[0].database)) continue;
      auto it = other.find(t);
      if (it == other.end()) it = other.emplace(t, consensus_order(poses, merged_scores, consensus, t).spread).first;
      spread[i] = it->second[i];
    }
    entries = std::move(reordered);
  }
  if (vary && entries.size() > 1) {
    std::vector<int> labels;
    for (const Entry& e : entries)
      labels.push_back(searchers_[e.database]->clip_labels().at(
          static_cast<size_t>(members_[e.database].db->snapshots.clip[static_cast<size_t>(snapshot_of(e))])));
    const std::vector<size_t> order = vary_actions_order(labels, request.vary_actions);
    permute(entries, order);
    permute(risk, order);
    permute(spread, order);
    promoted.assign(entries.size(), 0);
    for (size_t i = 0; i < order.size(); ++i) promoted[i] = order[i] > i;
  }
  if (entries.size() > static_cast<size_t>(request.top)) entries.resize(static_cast<size_t>(request.top));
  // A spread for every result shown: one past the candidates (or moved in from past them
  // by variety) disagrees with the candidates by the same weights, w_k = exp((score_k -
  // score_1) / T) over the first n of the merged list by score.
  if (!poses.empty())
    for (size_t i = 0; i < entries.size(); ++i) {
      if (i < spread.size() && spread[i] >= 0) continue;
      const double t = temperature(entries[i].database);
      const core::JointPositions p = pose_of(entries[i]);
      double sum = 0, wsum = 0;
      for (size_t k = 0; k < poses.size(); ++k) {
        const double w = std::exp((static_cast<double>(merged_scores[k]) - merged_scores[0]) / t);
        sum += w * pose_distance(p, poses[k]);
        wsum += w;
      }
      if (spread.size() <= i) spread.resize(i + 1, -1);
      spread[i] = sum / wsum;
    }

  PoseRanking ranking;
  const Sketch2D& sketch = query.poses[0].skeleton;
  for (size_t i = 0; i < entries.size(); ++i) {
    const Entry& e = entries[i];
    const MatchResults& r = lists[e.database];
    const core::SnapshotDb& snaps = members_[e.database].db->snapshots;
    SnapshotHit h;
    h.database = static_cast<int32_t>(e.database);
    h.snapshot = r.snapshot[e.rank];
    h.clip = snaps.clip[static_cast<size_t>(h.snapshot)];
    h.score = r.score[e.rank];
    h.yaw = wrap_yaw(r.yaw[e.rank]);
    h.pitch = r.pitch[e.rank];
    h.labelling = r.labelling[e.rank];
    h.projection = project_match(snaps, sketch, h.snapshot, h.yaw, h.pitch, h.labelling);
    if (i < risk.size()) h.risk_deg = risk[i];
    if (i < spread.size()) h.spread_deg = spread[i];
    const std::optional<ErrorModel>& model = members_[e.database].options.error_model;
    if (model && h.spread_deg >= 0) h.error_estimate_deg = model->estimate(h.spread_deg, h.score);
    h.promoted = i < promoted.size() && promoted[i];
    ranking.hits.push_back(std::move(h));
  }
  ranking.milliseconds = ms_since(start);
  out.poses.push_back(std::move(ranking));
  return out;
}

SearchResult Collection::search_combined(const Query& query, const SearchRequest& request) const {
  if (members_.size() == 1) return searchers_[0]->combined(query, request, excluded(request, 0), 0);
  std::vector<SearchResult> each;
  for (size_t k = 0; k < members_.size(); ++k)
    each.push_back(searchers_[k]->combined(query, request, excluded(request, k), static_cast<int32_t>(k)));
  SearchResult out;
  out.combined = true;
  for (const SearchResult& r : each) {
    add_text_counts(out, r.clips_searched, r.text_words);
    out.milliseconds += r.milliseconds;  // one database after the other
    if (out.curve_backend.empty()) out.curve_backend = r.curve_backend;
  }
  const size_t top = static_cast<size_t>(request.top);
  for (size_t p = 0; p < query.poses.size(); ++p) {
    std::vector<std::vector<double>> scores;
    PoseRanking ranking;
    for (const SearchResult& r : each) {
      std::vector<double> s;
      for (const SnapshotHit& h : r.poses[p].hits) s.push_back(h.score);
      scores.push_back(std::move(s));
      ranking.milliseconds += r.poses[p].milliseconds;
    }
    for (const Entry& e : merge_by_score(scores)) {
      if (ranking.hits.size() == top) break;
      ranking.hits.push_back(each[e.database].poses[p].hits[e.rank]);
    }
    out.poses.push_back(std::move(ranking));
  }
  std::vector<std::vector<double>> scores;
  for (const SearchResult& r : each) {
    std::vector<double> s;
    for (const RankedClip& c : r.clips) s.push_back(c.match.score);
    scores.push_back(std::move(s));
  }
  for (const Entry& e : merge_by_score(scores)) {
    if (out.clips.size() == top) break;
    out.clips.push_back(each[e.database].clips[e.rank]);
  }
  return out;
}

}  // namespace s2m::engine
