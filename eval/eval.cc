#include "eval/eval.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <random>

#include "core/pose.h"
#include "engine/match/pose_math.h"
#include "engine/rank/combine.h"
#include "eval/eval_protocol.h"
#include "eval/pose_floor.h"

namespace s2m::engine {

namespace {

bool is_extremity(int j) {
  return j == core::kLeftHand || j == core::kRightHand || j == core::kLeftFoot || j == core::kRightFoot;
}

}  // namespace

Sketch2D draw_joints(const core::JointPositions& pose, float yaw, float pitch, double jitter, double extremity_jitter,
                     double distort, std::mt19937_64& rng, float* height_out) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Camera cam = camera_axes(yaw, pitch);
  std::array<glm::vec2, core::kJoints> p;
  for (int j = 0; j < core::kJoints; ++j) p[j] = glm::vec2(glm::dot(cam.ex, pose[j]), glm::dot(cam.ey, pose[j]));
  float lo = p[0].y, hi = p[0].y;
  for (const glm::vec2& x : p) lo = std::min(lo, x.y), hi = std::max(hi, x.y);
  const double height = std::max(hi - lo, 1e-3f);
  if (height_out) *height_out = static_cast<float>(height);
  // Rough proportions: every bone scaled on its own, its children carried along.
  std::array<glm::vec2, core::kJoints> d = p;
  if (distort > 0) {
    for (int j = 1; j < core::kJoints; ++j) {
      const int parent = core::kParent[j];
      const double f = 1.0 + distort * (2 * u(rng) - 1);
      d[j] = d[parent] + static_cast<float>(f) * (p[j] - p[parent]);
    }
  }
  Sketch2D sketch;
  for (int j = 0; j < core::kJoints; ++j) {
    // Every joint moves by exactly jitter * height, in a random direction.
    const double r = (is_extremity(j) && extremity_jitter >= 0 ? extremity_jitter : jitter) * height;
    const double a = u(rng) * 2 * M_PI;
    sketch.joints[j] = d[j] + glm::vec2(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)));
    // Nobody draws the hand dummies.
    sketch.present[j] = j != core::kLeftHandDummy && j != core::kRightHandDummy;
  }
  return sketch;
}

EvalQuery make_eval_query(const core::SnapshotDb& db, uint64_t seed, int index, double jitter, double extremity_jitter,
                          double distort) {
  // One generator per query, so queries do not depend on how many came before.
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(index));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  EvalQuery q;
  q.snapshot = static_cast<int32_t>(std::min<double>(u(rng) * db.size(), db.size() - 1));
  q.yaw = static_cast<float>(u(rng) * 2 * M_PI);
  q.pitch = static_cast<float>(u(rng) * M_PI / 4);
  q.sketch = draw_joints(db.joints(q.snapshot), q.yaw, q.pitch, jitter, extremity_jitter, distort, rng, &q.height);
  return q;
}

double pose_error_labelled(const core::JointPositions& a, const core::JointPositions& b, int c) {
  std::array<glm::vec3, kBones> da, db_;
  for (int k = 0; k < kBones; ++k) da[k] = glm::normalize(a[kBoneJoint[k]] - a[kBoneParent[k]]);
  for (int k = 0; k < kBones; ++k)
    db_[k] = glm::normalize(b[relabel(kBoneJoint[k], c)] - b[relabel(kBoneParent[k], c)]);
  auto mean_angle = [&](double yaw) {
    const double cy = std::cos(yaw), sy = std::sin(yaw);
    double sum = 0;
    for (int k = 0; k < kBones; ++k) {
      const glm::vec3 v = db_[k];
      const glm::vec3 r(static_cast<float>(cy * v.x + sy * v.z), v.y, static_cast<float>(-sy * v.x + cy * v.z));
      sum += std::acos(std::clamp(static_cast<double>(glm::dot(da[k], r)), -1.0, 1.0));
    }
    return sum / kBones;
  };
  // 1-degree grid, then 0.05-degree steps around the best.
  double by = 0, bv = INFINITY;
  for (int i = 0; i < 360; ++i) {
    const double v = mean_angle(i * M_PI / 180);
    if (v < bv) bv = v, by = i * M_PI / 180;
  }
  for (int i = -20; i <= 20; ++i) bv = std::min(bv, mean_angle(by + i * 0.05 * M_PI / 180));
  return bv * 180 / M_PI;
}

double pose_error(const core::JointPositions& a, const core::JointPositions& b) {
  double best = INFINITY;
  for (int c = 0; c < 4; ++c) best = std::min(best, pose_error_labelled(a, b, c));
  return best;
}

double pose_error(const core::SnapshotDb& db, int32_t a, int32_t b) { return pose_error(db.joints(a), db.joints(b)); }

std::vector<glm::vec2> make_eval_curve(const core::Database& db, const JointTracks& tracks, const EvalQuery& q,
                                       uint64_t seed, int index, int joint, double duration, double jitter) {
  // A generator of its own, so the poses are the same with and without curves.
  std::mt19937_64 rng((seed ^ 0xC2B2AE3D27D4EB4Full) * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(index));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const size_t s = static_cast<size_t>(q.snapshot);
  const int32_t clip = db.snapshots.clip[s];
  const double t = db.snapshots.time[s];
  const int32_t first = tracks.sample_at(clip, t - duration / 2), last = tracks.sample_at(clip, t + duration / 2);
  std::vector<glm::vec2> out;
  if (last - first < 1) return out;
  const Camera cam = camera_axes(q.yaw, q.pitch);
  const int64_t base = tracks.first[static_cast<size_t>(clip)];
  const double r = jitter * q.height;
  const int32_t knot = std::max(1, static_cast<int32_t>(std::lround(kCurveKnotSeconds * kTrackRate)));
  const int32_t knots = (last - first + knot - 1) / knot + 1;
  std::vector<glm::vec2> offset(static_cast<size_t>(knots));
  for (glm::vec2& o : offset) {
    const double a = u(rng) * 2 * M_PI;
    o = glm::vec2(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)));
  }
  double path = 0;
  for (int32_t k = first + 1; k <= last; ++k) {
    const glm::vec3 a = tracks.position(joint, base + k - 1), b = tracks.position(joint, base + k);
    path += glm::length(glm::vec2(glm::dot(cam.ex, b - a), glm::dot(cam.ey, b - a)));
  }
  if (path < kCurveMinPath * q.height) return out;
  for (int32_t k = first; k <= last; ++k) {
    const glm::vec3 P = tracks.position(joint, base + k);
    const int32_t i = (k - first) / knot;
    const float f = static_cast<float>((k - first) % knot) / static_cast<float>(knot);
    const glm::vec2 o =
        offset[static_cast<size_t>(i)] * (1 - f) + offset[static_cast<size_t>(std::min(i + 1, knots - 1))] * f;
    out.push_back(glm::vec2(glm::dot(cam.ex, P), glm::dot(cam.ey, P)) + o);
  }
  return out;
}

namespace {

// The rank (1-based) of `clip` among the first `top` of `order`, else top + 1.
int rank_of(const std::vector<const ClipMatch*>& order, int32_t clip, int top) {
  for (size_t k = 0; k < order.size() && static_cast<int>(k) < top; ++k)
    if (order[k]->clip == clip) return static_cast<int>(k) + 1;
  return top + 1;
}

// The least pose error among the first kBestOf of `order` against snapshot `truth`.
double best_of(const core::SnapshotDb& db, const std::vector<const ClipMatch*>& order, int32_t truth) {
  double best = 180.0;
  for (size_t k = 0; k < order.size() && k < static_cast<size_t>(kBestOf); ++k)
    best = std::min(best, pose_error(db, truth, order[k]->poses[0].snapshot));
  return best;
}

void finish_row(EvalRow& row, std::vector<double>& errors, std::vector<double>& best8, std::vector<double>& floor,
                std::vector<int8_t> own_first, int queries, uint64_t seed) {
  row.ci = bootstrap_intervals({errors, best8, floor, {}, {}, std::move(own_first)}, seed);
  for (double& s : row.success) s /= queries;
  row.queries = queries;
  row.top1 = summarise_errors(errors);
  row.best8 = summarise_errors(best8);
  row.floor = summarise_errors(floor);
  row.median_pose_error = row.top1.median;
  row.share_under_15 = row.top1.under_15;
  const bool ratio = row.floor.median >= kMinFloorForRatio;
  row.top1_ratio = ratio ? row.top1.median / row.floor.median : NAN;
  row.best8_ratio = ratio ? row.best8.median / row.floor.median : NAN;
}

}  // namespace

std::vector<EvalRow> evaluate(const Collection& collection, const JointTracks& tracks, const CurveMatcher& curves,
                              const EvalOptions& options) {
  if (options.curve_joint < 0) return evaluate(collection, options);
  if (collection.size() != 1)
    throw std::invalid_argument("the accuracy test searches one database, not " + std::to_string(collection.size()));
  const core::Database& db = collection.database(0);
  const Matcher& matcher = collection.searcher(0).matcher();
  std::vector<EvalRow> rows;
  const int top = kSuccessRanks.back();
  const PoseFloor floor(db.snapshots);
  for (double jitter : options.jitter) {
    for (Cost cost : options.costs) {
      CombineOptions so;
      so.match.cost = cost;
      so.match.search = collection.searcher(0).options().search;
      so.curve_weight = options.curve_weight;
      so.curve_window = options.curve_window;
      EvalRow plain, with;
      plain.cost = with.cost = cost;
      plain.jitter = with.jitter = jitter;
      with.curve_joint = options.curve_joint;
      std::vector<double> plain_errors, with_errors, plain_best, with_best, floors;
      std::vector<int8_t> plain_own, with_own;
      for (int i = 0; i < options.queries; ++i) {
        const EvalQuery q =
            make_eval_query(db.snapshots, options.seed, i, jitter, options.extremity_jitter, options.distort);
        Query query;
        query.poses.push_back(
            KeyPose{.time = std::nullopt, .strokes = {}, .skeleton = q.sketch, .ground = std::nullopt});
        Curve curve;
        curve.joint = options.curve_joint;
        curve.points =
            make_eval_curve(db, tracks, q, options.seed, i, options.curve_joint, options.curve_duration, jitter);
        if (curve.points.size() >= 2) {
          query.curves.push_back(std::move(curve));
          with.curve_share += 1.0 / options.queries;
        }
        const std::vector<ClipMatch> ranked = search_clips(db, matcher, &tracks, &curves, query, so);
        // Pose only: the same matches ordered by their pose score, as evaluate() ranks them.
        std::vector<const ClipMatch*> by_pose, by_final;
        for (const ClipMatch& m : ranked) by_final.push_back(&m);
        by_pose = by_final;
        std::stable_sort(by_pose.begin(), by_pose.end(), [](const ClipMatch* a, const ClipMatch* b) {
          return a->pose_score > b->pose_score || (a->pose_score == b->pose_score && a->clip < b->clip);
        });
        const int32_t clip = db.snapshots.clip[static_cast<size_t>(q.snapshot)];
        const int r_plain = rank_of(by_pose, clip, top), r_with = rank_of(by_final, clip, top);
        for (size_t n = 0; n < kSuccessRanks.size(); ++n) {
          plain.success[n] += r_plain <= kSuccessRanks[n];
          with.success[n] += r_with <= kSuccessRanks[n];
        }
        plain_own.push_back(r_plain == 1);
        with_own.push_back(r_with == 1);
        plain_errors.push_back(by_pose.empty() ? 180.0
                                               : pose_error(db.snapshots, q.snapshot, by_pose[0]->poses[0].snapshot));
        with_errors.push_back(by_final.empty() ? 180.0
                                               : pose_error(db.snapshots, q.snapshot, by_final[0]->poses[0].snapshot));
        plain_best.push_back(best_of(db.snapshots, by_pose, q.snapshot));
        with_best.push_back(best_of(db.snapshots, by_final, q.snapshot));
        const FloorResult f = floor.floor(db.snapshots.joints(q.snapshot), {});
        floors.push_back(f.error);
      }
      std::vector<double> floors2 = floors;
      const uint64_t seed = eval_seed(options.seed, rows.size(), 500);
      finish_row(plain, plain_errors, plain_best, floors, plain_own, options.queries, seed);
      finish_row(with, with_errors, with_best, floors2, with_own, options.queries, seed);
      rows.push_back(plain);
      rows.push_back(with);
    }
  }
  return rows;
}

}  // namespace s2m::engine
