#include "engine/rank/combine.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <stdexcept>

namespace s2m::engine {

namespace {

// A chain of running maxima: value[j][s] is the best sum of poses first..j with pose j
// at snapshot s and every earlier pose at or before it; from[j][s] the snapshot of pose
// j - 1 on that chain. f(j, s) is pose j's term. Poses before `first` are not chained;
// pose `first` may start only at `lo` or later.
struct Chain {
  std::vector<std::vector<double>> value;
  std::vector<std::vector<int32_t>> from;
};

template <class Term>
void run_chain(Chain& c, int first, int poses, int32_t lo, int32_t n, double base, const Term& f) {
  // assign() keeps the rows' memory from the previous run.
  c.value.resize(static_cast<size_t>(poses));
  c.from.resize(static_cast<size_t>(poses));
  for (int j = 0; j < poses; ++j) {
    c.value[static_cast<size_t>(j)].assign(static_cast<size_t>(n), -INFINITY);
    c.from[static_cast<size_t>(j)].assign(static_cast<size_t>(n), -1);
  }
  for (int32_t s = lo; s < n; ++s) c.value[static_cast<size_t>(first)][static_cast<size_t>(s)] = base + f(first, s);
  for (int j = first + 1; j < poses; ++j) {
    double run = -INFINITY;
    int32_t arg = -1;
    for (int32_t s = lo; s < n; ++s) {
      const double prev = c.value[static_cast<size_t>(j - 1)][static_cast<size_t>(s)];
      if (prev > run) run = prev, arg = s;  // strictly greater: the earliest best
      c.value[static_cast<size_t>(j)][static_cast<size_t>(s)] = run + f(j, s);
      c.from[static_cast<size_t>(j)][static_cast<size_t>(s)] = arg;
    }
  }
}

// The best end of a chain and the snapshots along it, poses first..last.
double best_end(const Chain& c, int first, int last, int32_t n, std::vector<int32_t>& pick) {
  double best = -INFINITY;
  int32_t at = -1;
  for (int32_t s = 0; s < n; ++s)
    if (c.value[static_cast<size_t>(last)][static_cast<size_t>(s)] > best)
      best = c.value[static_cast<size_t>(last)][static_cast<size_t>(s)], at = s;
  for (int j = last; j >= first && at >= 0; --j) {
    pick[static_cast<size_t>(j)] = at;
    at = c.from[static_cast<size_t>(j)][static_cast<size_t>(at)];
  }
  return best;
}

}  // namespace

PoseSequence best_pose_sequence(std::span<const std::span<const float>> scores, std::span<const float> times,
                                std::span<const std::optional<double>> desired, double sigma) {
  const int poses = static_cast<int>(scores.size());
  const auto n = static_cast<int32_t>(times.size());
  PoseSequence out;
  out.pick.assign(static_cast<size_t>(poses), -1);
  out.weight.assign(static_cast<size_t>(poses), 1.0f);
  if (poses == 0 || n == 0) return out;
  assert(desired.size() == scores.size());
  int anchor = -1, timed = 0;
  for (int j = 0; j < poses; ++j)
    if (desired[static_cast<size_t>(j)]) {
      if (anchor < 0) anchor = j;
      ++timed;
    }
  const auto M = [&](int j, int32_t s) {
    return static_cast<double>(scores[static_cast<size_t>(j)][static_cast<size_t>(s)]);
  };
  const double inv2s2 = 1.0 / (2 * sigma * sigma);
  const auto gauss = [&](int j, int32_t s, int32_t sa) {
    if (!desired[static_cast<size_t>(j)] || j == anchor) return 1.0;
    const double x = (times[static_cast<size_t>(s)] - times[static_cast<size_t>(sa)]) -
                     (*desired[static_cast<size_t>(j)] - *desired[static_cast<size_t>(anchor)]);
    const double e = x * x * inv2s2;
    return e > 50 ? 0.0 : std::exp(-e);  // beyond 10 sigma: 0 to double precision anyway
  };

  Chain chain;
  if (timed < 2) {
    // Only the order counts.
    run_chain(chain, 0, poses, 0, n, 0.0, M);
    out.total = best_end(chain, 0, poses - 1, n, out.pick);
    return out;
  }
  // Poses before the anchor have no time: one chain for all anchor snapshots, read at
  // its running maximum up to the anchor's snapshot.
  std::vector<double> before(static_cast<size_t>(n), 0.0);
  std::vector<int32_t> before_at(static_cast<size_t>(n), -1);
  Chain pre;
  if (anchor > 0) {
    run_chain(pre, 0, anchor, 0, n, 0.0, M);
    double run = -INFINITY;
    int32_t arg = -1;
    for (int32_t s = 0; s < n; ++s) {
      if (pre.value[static_cast<size_t>(anchor - 1)][static_cast<size_t>(s)] > run)
        run = pre.value[static_cast<size_t>(anchor - 1)][static_cast<size_t>(s)], arg = s;
      before[static_cast<size_t>(s)] = run;
      before_at[static_cast<size_t>(s)] = arg;
    }
  }
  double best = -INFINITY;
  int32_t best_sa = -1;
  for (int32_t sa = 0; sa < n; ++sa) {
    // The anchor's chain starts at sa; later poses at or after it.
    const auto term = [&](int j, int32_t s) {
      return j == anchor ? (s == sa ? M(j, s) : -INFINITY) : M(j, s) * gauss(j, s, sa);
    };
    run_chain(chain, anchor, poses, sa, n, before[static_cast<size_t>(sa)], term);
    double end = -INFINITY;
    for (int32_t s = sa; s < n; ++s)
      end = std::max(end, chain.value[static_cast<size_t>(poses - 1)][static_cast<size_t>(s)]);
    if (end > best) best = end, best_sa = sa;
  }
  // Again for the best anchor snapshot, keeping the path.
  const auto term = [&](int j, int32_t s) {
    return j == anchor ? (s == best_sa ? M(j, s) : -INFINITY) : M(j, s) * gauss(j, s, best_sa);
  };
  run_chain(chain, anchor, poses, best_sa, n, before[static_cast<size_t>(best_sa)], term);
  out.total = best_end(chain, anchor, poses - 1, n, out.pick);
  if (anchor > 0) {
    // The pre-anchor chain ends where its running maximum up to best_sa was found.
    int32_t at = before_at[static_cast<size_t>(best_sa)];
    for (int j = anchor - 1; j >= 0 && at >= 0; --j) {
      out.pick[static_cast<size_t>(j)] = at;
      at = pre.from[static_cast<size_t>(j)][static_cast<size_t>(at)];
    }
  }
  for (int j = 0; j < poses; ++j)
    out.weight[static_cast<size_t>(j)] = static_cast<float>(gauss(j, out.pick[static_cast<size_t>(j)], best_sa));
  return out;
}

std::vector<ClipMatch> search_clips(const core::Database& db, const Matcher& matcher, const JointTracks* tracks,
                                    const CurveMatcher* curves, const Query& query, const CombineOptions& options) {
  std::vector<ScoredSnapshots> scored;
  for (const KeyPose& p : query.poses) scored.push_back(matcher.score_all(p.skeleton, options.match));
  return rank_clips(db, scored, tracks, curves, query, options);
}

std::vector<ClipMatch> rank_clips(const core::Database& db, std::span<const ScoredSnapshots> scored,
                                  const JointTracks* tracks, const CurveMatcher* curves, const Query& query,
                                  const CombineOptions& options) {
  const core::SnapshotDb& snaps = db.snapshots;
  const size_t poses = query.poses.size();
  if (scored.size() != poses) throw std::invalid_argument("rank_clips: one scoring pass per key pose");
  std::vector<std::optional<double>> desired;
  for (const KeyPose& p : query.poses) desired.push_back(p.time);

  std::vector<ClipMatch> out;
  for (size_t c = 0; c < db.motion.clips.size(); ++c) {
    const core::ClipInfo& info = db.motion.clips[c];
    if (info.snapshot_count <= 0) continue;
    const auto first = static_cast<size_t>(info.first_snapshot), n = static_cast<size_t>(info.snapshot_count);
    ClipMatch m;
    m.clip = static_cast<int32_t>(c);
    m.poses.resize(poses);
    std::vector<std::span<const float>> per_pose;
    for (const ScoredSnapshots& s : scored) per_pose.emplace_back(s.score.data() + first, n);
    const PoseSequence seq =
        best_pose_sequence(per_pose, std::span<const float>(snaps.time.data() + first, n), desired, options.time_sigma);
    for (size_t j = 0; j < poses; ++j) {
      const size_t s = first + static_cast<size_t>(seq.pick[j]);
      PoseHit& h = m.poses[j];
      h.snapshot = static_cast<int32_t>(s);
      h.score = scored[j].score[s];
      h.weight = seq.weight[j];
      h.yaw = scored[j].yaw[s];
      h.pitch = scored[j].pitch[s];
      h.labelling = scored[j].labelling[s];
    }
    m.pose_score = static_cast<float>(seq.total / static_cast<double>(poses));
    out.push_back(std::move(m));
  }

  if (!query.curves.empty()) {
    if (!tracks) throw std::invalid_argument("the query has curves but no joint tracks were given");
    const int32_t half = static_cast<int32_t>(std::lround(options.curve_window * kTrackRate));
    const std::vector<int32_t> lengths = sub_window_lengths(2 * half + 1);
    for (const Curve& curve : query.curves) {
      std::vector<TrajectoryWindow> windows;
      for (const ClipMatch& m : out) {
        const PoseHit& h = m.poses[static_cast<size_t>(curve.pose)];
        const double t = snaps.time[static_cast<size_t>(h.snapshot)];
        TrajectoryWindow w;
        w.clip = m.clip;
        w.joint = relabel(curve.joint, h.labelling);  // the sketch's joint as this match labels it
        w.first = tracks->sample_at(m.clip, t - options.curve_window);
        w.count = tracks->sample_at(m.clip, t + options.curve_window) - w.first + 1;
        if (options.curve_through_pose) w.anchor = std::min(tracks->sample_at(m.clip, t) - w.first, w.count - 1);
        w.camera = camera_axes(h.yaw, h.pitch);
        windows.push_back(w);
      }
      std::vector<TrajectoryHit> hits;
      if (curve.kind == CurveKind::kTrajectory) {
        if (!curves) throw std::invalid_argument("the query has a trajectory curve but no curve matcher was given");
        hits = curves->match(encode_drawn_curve(curve.points), windows, lengths);
      } else {
        const DrawnRotation drawn = analyse_rotation_curve(curve.points);
        for (const TrajectoryWindow& w : windows)
          hits.push_back(best_rotation_window(drawn, *tracks, w.joint,
                                              tracks->first[static_cast<size_t>(w.clip)] + w.first, w.count, w.anchor,
                                              w.camera, lengths));
      }
      for (size_t i = 0; i < out.size(); ++i) {
        CurveHit ch;
        ch.score = hits[i].score;
        ch.joint = windows[i].joint;
        ch.start = (windows[i].first + hits[i].start) / kTrackRate;
        ch.end = (windows[i].first + hits[i].start + std::max(hits[i].length - 1, 0)) / kTrackRate;
        out[i].curves.push_back(ch);
      }
    }
  }
  const auto w = static_cast<float>(options.curve_weight);
  for (ClipMatch& m : out) {
    if (m.curves.empty()) {
      m.score = m.pose_score;
      continue;
    }
    float sum = 0;
    for (const CurveHit& h : m.curves) sum += h.score;
    m.curve_score = sum / static_cast<float>(m.curves.size());
    m.score = (1 - w) * m.pose_score + w * m.curve_score;
  }
  std::stable_sort(out.begin(), out.end(), [](const ClipMatch& a, const ClipMatch& b) { return a.score > b.score; });
  return out;
}

}  // namespace s2m::engine
