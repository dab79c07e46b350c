// The accuracy test's measures (eval/eval.h): every query of every row drawn,
// matched and scored against its true pose and the library floor.

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <random>
#include <stdexcept>

#include <glm/geometric.hpp>

#include "core/error.h"
#include "engine/match/pose_math.h"
#include "engine/match/scored.h"
#include "engine/rank/action_labels.h"
#include "engine/rank/ground.h"
#include "eval/eval.h"
#include "eval/eval_protocol.h"
#include "eval/pose_floor.h"

namespace s2m::engine {

ErrorSummary summarise_errors(std::vector<double>& errors) {
  ErrorSummary out;
  std::sort(errors.begin(), errors.end());
  if (errors.empty()) return out;
  const size_t m = errors.size() / 2;
  out.median = errors.size() % 2 ? errors[m] : 0.5 * (errors[m - 1] + errors[m]);
  const auto share_under = [&](double limit) {
    return static_cast<double>(std::lower_bound(errors.begin(), errors.end(), limit) - errors.begin()) / errors.size();
  };
  out.under_15 = share_under(15.0);
  out.under_20 = share_under(20.0);
  return out;
}

namespace {

// The 2.5th and 97.5th percentiles of `samples` (NaN ones left out, as when a resample
// drew no labelled query); NaN when more than half are NaN.
Interval percentiles(std::vector<double>& samples) {
  const size_t n = samples.size();
  samples.erase(std::remove_if(samples.begin(), samples.end(), [](double x) { return std::isnan(x); }), samples.end());
  if (samples.empty() || samples.size() * 2 < n) return {};
  std::sort(samples.begin(), samples.end());
  const auto at = [&](double q) {
    const double x = q * static_cast<double>(samples.size() - 1);
    const size_t i = static_cast<size_t>(x);
    const double f = x - static_cast<double>(i);
    return i + 1 < samples.size() ? samples[i] * (1 - f) + samples[i + 1] * f : samples[i];
  };
  return {at(0.025), at(0.975)};
}

}  // namespace

RowIntervals bootstrap_intervals(const QueryMeasures& m, uint64_t seed) {
  const size_t n = m.top1.size();
  RowIntervals out;
  if (n == 0) return out;
  if (m.best8.size() != n || m.floor.size() != n || (!m.first.empty() && m.first.size() != n) ||
      (!m.first4.empty() && m.first4.size() != n) || (!m.own_first.empty() && m.own_first.size() != n))
    throw std::invalid_argument("bootstrap_intervals: measures of different lengths");
  enum { kTop1, kTop1Under15, kTop1Under20, kBest8, kBest8Under20, kTop1Ratio, kBest8Ratio, kFirst, kFirst4, kOwn, kN };
  std::array<std::vector<double>, kN> samples;
  for (auto& v : samples) v.reserve(kBootstrapResamples);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  std::vector<double> top1(n), best8(n), floor(n);
  for (int b = 0; b < kBootstrapResamples; ++b) {
    double first = 0, first4 = 0, labelled = 0, own = 0, own_n = 0;
    for (size_t k = 0; k < n; ++k) {
      const size_t i = pick(rng);
      top1[k] = m.top1[i], best8[k] = m.best8[i], floor[k] = m.floor[i];
      if (!m.first.empty() && m.first[i] >= 0) labelled += 1, first += m.first[i], first4 += m.first4[i];
      if (!m.own_first.empty() && m.own_first[i] >= 0) own_n += 1, own += m.own_first[i];
    }
    // The row's own summaries (finish), of the resample.
    const ErrorSummary t = summarise_errors(top1), e = summarise_errors(best8), f = summarise_errors(floor);
    samples[kTop1].push_back(t.median);
    samples[kTop1Under15].push_back(t.under_15);
    samples[kTop1Under20].push_back(t.under_20);
    samples[kBest8].push_back(e.median);
    samples[kBest8Under20].push_back(e.under_20);
    const bool ratio = f.median >= kMinFloorForRatio;
    samples[kTop1Ratio].push_back(ratio ? t.median / f.median : NAN);
    samples[kBest8Ratio].push_back(ratio ? e.median / f.median : NAN);
    samples[kFirst].push_back(labelled > 0 ? first / labelled : NAN);
    samples[kFirst4].push_back(labelled > 0 ? first4 / labelled : NAN);
    samples[kOwn].push_back(own_n > 0 ? own / own_n : NAN);
  }
  out.top1_median = percentiles(samples[kTop1]);
  out.top1_under_15 = percentiles(samples[kTop1Under15]);
  out.top1_under_20 = percentiles(samples[kTop1Under20]);
  out.best8_median = percentiles(samples[kBest8]);
  out.best8_under_20 = percentiles(samples[kBest8Under20]);
  out.top1_ratio = percentiles(samples[kTop1Ratio]);
  out.best8_ratio = percentiles(samples[kBest8Ratio]);
  out.action_first = percentiles(samples[kFirst]);
  out.action_first4 = percentiles(samples[kFirst4]);
  out.own_clip_first = percentiles(samples[kOwn]);
  return out;
}

namespace {

// A row being filled.
struct Tally {
  EvalRow row;
  std::vector<double> top1, best8, floor;
  std::vector<LabelScore> labels = std::vector<LabelScore>(action_labels().size());
  QueryMeasures measures;  // per query, for the intervals
};

void finish(Tally& t, uint64_t seed) {
  EvalRow& r = t.row;
  t.measures.top1 = t.top1, t.measures.best8 = t.best8, t.measures.floor = t.floor;
  r.ci = bootstrap_intervals(t.measures, seed);
  r.queries = static_cast<int>(t.top1.size());
  for (double& s : r.success) s /= std::max(r.queries, 1);
  r.top1 = summarise_errors(t.top1);
  r.best8 = summarise_errors(t.best8);
  r.floor = summarise_errors(t.floor);
  r.median_pose_error = r.top1.median;
  r.share_under_15 = r.top1.under_15;
  const bool ratio = r.floor.median >= kMinFloorForRatio;
  r.top1_ratio = ratio ? r.top1.median / r.floor.median : NAN;
  r.best8_ratio = ratio ? r.best8.median / r.floor.median : NAN;
  for (LabelScore& l : t.labels) {
    r.action.queries += l.queries;
    r.action.top1 += l.top1, r.action.top4 += l.top4, r.action.chance += l.chance;
    if (l.queries == 0) continue;
    l.top1 /= l.queries, l.top4 /= l.queries, l.chance /= l.queries;
  }
  if (r.action.queries > 0) {
    r.action.top1 /= r.action.queries, r.action.top4 /= r.action.queries, r.action.chance /= r.action.queries;
  }
  r.per_label = t.labels;
}

// A query as drawn: its 2D skeleton and, with EvalOptions::ground, its ground line.
struct DrawnQuery {
  Sketch2D sketch;
  std::optional<GroundLine> ground;
};

// The ground line a person draws under figure `fig` of pose `t`: through the floor
// under the support foot (the lower one in the world), placed as far below the drawn
// foot as the foot's clearance over the floor projects (so it touches a standing foot
// however the figure's proportions came out), then off by up to twice the wobble of
// the figure's height and turned by up to 5 degrees, half a figure wide. Canvas units,
// y up, as the extracted sketch.
GroundLine draw_ground(const core::Database& db, const TestPose& t, const DrawnFigure& fig, double wobble,
                       uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const float height = frame_pelvis_height(db, t.clip, t.frame);
  const int foot = t.pose[core::kLeftFoot].y <= t.pose[core::kRightFoot].y ? core::kLeftFoot : core::kRightFoot;
  const Camera cam = camera_axes(t.yaw, t.pitch);
  const glm::vec3 floor_point(t.pose[foot].x, -height, t.pose[foot].z);
  const float clearance = glm::dot(cam.ey, t.pose[foot]) - glm::dot(cam.ey, floor_point);  // screen metres
  const glm::vec2 anchor(fig.drawn[foot].x, -fig.drawn[foot].y);                           // y up
  const float y = anchor.y - clearance * fig.scale + static_cast<float>(2 * wobble * u(rng)) * fig.height;
  const float tilt = static_cast<float>(u(rng) * 5.0 * M_PI / 180.0), half = 0.25f * fig.height;
  const glm::vec2 along(std::cos(tilt), std::sin(tilt));
  const glm::vec2 centre(anchor.x, y);
  return {centre - half * along, centre + half * along};
}

// The 2D skeleton query `index` draws of pose `t` at noise `level`; nullopt when the
// stroke extractor rejects the strokes. The same random numbers at every level.
// `stream` shifts every random stream (0: the first key pose; kSecondPoseStream: the second).
std::optional<DrawnQuery> draw_query(const core::Database& db, const EvalOptions& o, EvalPoses kind, const TestPose& t,
                                     int index, double level, uint64_t stream = 0) {
  const uint64_t i = static_cast<uint64_t>(index), k = static_cast<uint64_t>(kind) + stream;
  if (o.input == EvalInput::kJoints && t.snapshot >= 0)
    return DrawnQuery{make_eval_query(db.snapshots, o.seed, index, level, o.extremity_jitter, o.distort).sketch, {}};
  if (o.input == EvalInput::kJoints) {
    std::mt19937_64 rng(eval_seed(o.seed, i, 100 + k));
    return DrawnQuery{draw_joints(t.pose, t.yaw, t.pitch, level, o.extremity_jitter, o.distort, rng), {}};
  }
  DrawOptions d = o.draw;
  d.wobble = level;
  d.distort = o.distort;
  const DrawnFigure fig = draw_figure(t.pose, t.yaw, t.pitch, d, eval_seed(o.seed, i, 200 + k));
  try {
    DrawnQuery q;
    if (o.input == EvalInput::kImage) {
      if (!o.read_drawing) throw std::logic_error("eval --input image without EvalOptions::read_drawing");
      std::vector<std::vector<glm::vec2>> lines;
      for (const Stroke& st : fig.strokes) lines.push_back(st.canvas_points);
      const std::optional<Sketch2D> read = o.read_drawing(lines, static_cast<uint32_t>(eval_seed(o.seed, i, 400 + k)));
      if (!read) return std::nullopt;
      q.sketch = *read;
    } else if (o.unnamed_strokes) {
      std::vector<Stroke> strokes = fig.strokes;
      read_parts(strokes, std::vector<StrokeName>(strokes.size()), "eval query " + std::to_string(index));
      q.sketch = extract_skeleton(strokes, "eval query " + std::to_string(index));
    } else {
      q.sketch = extract_skeleton(fig.strokes, "eval query " + std::to_string(index));
    }
    if (o.ground) q.ground = draw_ground(db, t, fig, level, eval_seed(o.seed, i, 300 + k));
    return q;
  } catch (const core::InputError&) {
    return std::nullopt;
  }
}

constexpr uint64_t kSecondPoseStream = 50;  // past every stream of the first pose (100 + kind, ...)

// The second key pose of query `t`: the frame key_pose_gap seconds later in its clip.
TestPose second_pose(const core::Database& db, const TestPose& t, const EvalOptions& o) {
  const core::ClipInfo& clip = db.motion.clips[static_cast<size_t>(t.clip)];
  TestPose u = t;
  u.snapshot = -1;  // a frame, drawn as frames are
  u.frame = std::min(clip.frame_count - 1, t.frame + static_cast<int32_t>(std::lround(o.key_pose_gap * clip.fps)));
  const core::JointPositions world = db.motion.frame_joints(u.clip, u.frame);
  for (int j = 0; j < core::kJoints; ++j) u.pose[j] = world[j] - world[core::kPelvis];
  return u;
}

// Two key poses: the combined ranking's clips as hits, each its first pose's match.
std::optional<std::vector<SnapshotHit>> search_two_poses(const Collection& collection, const DrawnQuery& a,
                                                         const DrawnQuery& b, Cost cost, const TestPose& t,
                                                         const EvalOptions& o) {
  Query query;
  query.poses.push_back(KeyPose{.time = 0.0, .strokes = {}, .skeleton = a.sketch, .ground = a.ground});
  query.poses.push_back(KeyPose{.time = o.key_pose_gap, .strokes = {}, .skeleton = b.sketch, .ground = b.ground});
  SearchRequest request;
  request.top = kSuccessRanks.back();
  request.cost = cost;
  if (t.excluded) request.excluded_clips = *t.excluded;
  request.hub_weight = o.hub_weight;
  request.hub = o.hub;
  request.ground_weight = o.ground_weight;
  try {
    std::vector<SnapshotHit> hits;
    for (const RankedClip& c : collection.search(query, request).clips) {
      SnapshotHit h;
      h.snapshot = c.match.poses.at(0).snapshot;
      h.clip = c.match.clip;
      h.score = c.match.score;
      hits.push_back(h);
    }
    return hits;
  } catch (const core::InputError&) {
    return std::nullopt;
  }
}

// The first kSuccessRanks.back() results for the drawn query through the collection's
// search, as `query` runs it, over the clips `t` searches, with `cost`; nullopt when the
// matcher finds too little drawn to compare.
std::optional<std::vector<SnapshotHit>> search_query(const Collection& collection, const DrawnQuery& q, Cost cost,
                                                     const TestPose& t, const EvalOptions& o) {
  Query query;
  query.poses.push_back(KeyPose{.time = std::nullopt, .strokes = {}, .skeleton = q.sketch, .ground = q.ground});
  SearchRequest request;
  request.top = kSuccessRanks.back();
  request.cost = cost;
  request.vary_actions = o.vary_actions;
  if (t.excluded) request.excluded_clips = *t.excluded;
  request.hub_weight = o.hub_weight;
  request.hub = o.hub;
  request.ground_weight = o.ground_weight;
  try {
    return collection.search(query, request).poses.at(0).hits;
  } catch (const core::InputError&) {
    return std::nullopt;
  }
}

// Adds one query's results (nullopt: unreadable) to its row; fills the trace's measures.
void tally_query(Tally& tl, const core::SnapshotDb& snaps, const EvalProtocol& protocol, const TestPose& t,
                 const std::optional<std::vector<SnapshotHit>>& r, double floor, EvalTrace& trace) {
  const int label = protocol.label(t.clip);
  tl.floor.push_back(floor);
  trace.floor = floor;
  LabelScore* score = label >= 0 ? &tl.labels[static_cast<size_t>(label)] : nullptr;
  if (score) {
    score->queries += 1;
    score->chance += protocol.chance(t.mask, label);
  }
  QueryMeasures& m = tl.measures;
  m.first.push_back(score ? 0 : -1);
  m.first4.push_back(score ? 0 : -1);
  m.own_first.push_back(t.excluded ? -1 : 0);
  if (!r) {
    ++tl.row.unreadable;
    tl.top1.push_back(180.0);
    tl.best8.push_back(180.0);
    trace.readable = false;
    return;
  }
  for (const SnapshotHit& h : *r) {
    trace.results.push_back(h.snapshot);
    trace.scores.push_back(h.score);
  }
  if (!t.excluded) {
    int rank = kSuccessRanks.back() + 1;
    for (size_t k = 0; k < r->size() && rank > kSuccessRanks.back(); ++k)
      if ((*r)[k].clip == t.clip) rank = static_cast<int>(k) + 1;
    for (size_t n = 0; n < kSuccessRanks.size(); ++n) tl.row.success[n] += rank <= kSuccessRanks[n];
    m.own_first.back() = rank == 1;
  }
  double top1 = 180.0, best = 180.0;
  bool hit1 = false, hit4 = false;
  for (size_t k = 0; k < r->size() && k < static_cast<size_t>(kBestOf); ++k) {
    const double e = pose_error(t.pose, snaps.joints(static_cast<size_t>((*r)[k].snapshot)));
    if (k == 0) top1 = e;
    best = std::min(best, e);
    const bool same = label >= 0 && protocol.label((*r)[k].clip) == label;
    hit1 |= same && k == 0;
    hit4 |= same && k < static_cast<size_t>(kActionRanks);
  }
  tl.top1.push_back(top1);
  tl.best8.push_back(best);
  trace.top1 = top1;
  trace.best8 = best;
  if (score) {
    score->top1 += hit1, score->top4 += hit4;
    m.first.back() = hit1, m.first4.back() = hit4;
  }
}

}  // namespace

std::vector<EvalRow> evaluate(const Collection& collection, const EvalOptions& o) {
  if (collection.size() != 1)
    throw std::invalid_argument("the accuracy test searches one database, not " + std::to_string(collection.size()));
  const core::Database& db = collection.database(0);
  EvalProtocol protocol(db, o);
  const PoseFloor floor(db.snapshots);
  const std::vector<double>& levels = drawn_input(o.input) ? o.wobble : o.jitter;
  std::vector<EvalRow> rows;
  for (EvalPoses kind : o.poses) {
    if (kind == EvalPoses::kCharacteristic) protocol.prepare_characteristic();
    // Rows of this pose kind: [level * costs + cost].
    std::vector<Tally> tally(levels.size() * o.costs.size());
    for (size_t n = 0; n < tally.size(); ++n) {
      EvalRow& r = tally[n].row;
      r.cost = o.costs[n % o.costs.size()];
      r.jitter = levels[n / o.costs.size()];
      r.input = o.input;
      r.poses = kind;
      r.own_clip_searched = !protocol.leave_out();
      r.key_poses = o.key_poses;
    }
    for (int i = 0; i < o.queries; ++i) {
      const TestPose t = protocol.pose(kind, i);
      const double floor_error = floor.floor(t.pose, t.excluded ? *t.excluded : std::vector<uint8_t>{}).error;
      const std::optional<TestPose> t2 =
          o.key_poses == 2 ? std::optional<TestPose>(second_pose(db, t, o)) : std::nullopt;
      for (size_t l = 0; l < levels.size(); ++l) {
        const std::optional<DrawnQuery> sketch = draw_query(db, o, kind, t, i, levels[l]);
        const std::optional<DrawnQuery> sketch2 =
            t2 ? draw_query(db, o, kind, *t2, i, levels[l], kSecondPoseStream) : std::nullopt;
        for (size_t c = 0; c < o.costs.size(); ++c) {
          std::optional<std::vector<SnapshotHit>> r;
          if (sketch && !t2) r = search_query(collection, *sketch, o.costs[c], t, o);
          if (sketch && sketch2) r = search_two_poses(collection, *sketch, *sketch2, o.costs[c], t, o);
          EvalTrace trace;
          if (r && !r->empty()) {
            trace.risk = r->front().risk_deg;
            trace.spread = r->front().spread_deg;
            trace.score = r->front().score;
          }
          trace.row = rows.size() + l * o.costs.size() + c;
          trace.query = i;
          trace.clip = t.clip;
          trace.frame = t.frame;
          trace.truth = &t.pose;
          tally_query(tally[l * o.costs.size() + c], db.snapshots, protocol, t, r, floor_error, trace);
          if (o.trace) o.trace(trace);
        }
      }
    }
    for (Tally& t : tally) {
      for (size_t l = 0; l < t.labels.size(); ++l) t.labels[l].subjects = protocol.label_subjects(static_cast<int>(l));
      finish(t, eval_seed(o.seed, rows.size(), 500));
      rows.push_back(std::move(t.row));
    }
  }
  return rows;
}

}  // namespace s2m::engine
