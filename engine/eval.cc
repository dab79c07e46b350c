#include "engine/eval.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <random>

#include "engine/pose_math.h"

namespace s2m::engine {

namespace {

glm::vec3 joint(const core::SnapshotDb& db, int32_t s, int j) {
  const float* p = db.positions.data() + (static_cast<size_t>(s) * core::kJoints + j) * 3;
  return glm::vec3(p[0], p[1], p[2]);
}

bool is_extremity(int j) {
  return j == core::kLeftHand || j == core::kRightHand || j == core::kLeftFoot || j == core::kRightFoot;
}

}  // namespace

EvalQuery make_eval_query(const core::SnapshotDb& db, uint64_t seed, int index, double jitter,
                          double extremity_jitter, double distort) {
  // One generator per query, so queries do not depend on how many came before.
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(index));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  EvalQuery q;
  q.snapshot = static_cast<int32_t>(std::min<double>(u(rng) * db.size(), db.size() - 1));
  q.yaw = static_cast<float>(u(rng) * 2 * M_PI);
  q.pitch = static_cast<float>(u(rng) * M_PI / 4);
  const Camera cam = camera_axes(q.yaw, q.pitch);
  std::array<glm::vec2, core::kJoints> p;
  for (int j = 0; j < core::kJoints; ++j) {
    const glm::vec3 P = joint(db, q.snapshot, j);
    p[j] = glm::vec2(glm::dot(cam.ex, P), glm::dot(cam.ey, P));
  }
  float lo = p[0].y, hi = p[0].y;
  for (const glm::vec2& x : p) lo = std::min(lo, x.y), hi = std::max(hi, x.y);
  const double height = std::max(hi - lo, 1e-3f);
  // Rough proportions: every bone scaled on its own, its children carried along.
  std::array<glm::vec2, core::kJoints> d = p;
  if (distort > 0) {
    for (int j = 1; j < core::kJoints; ++j) {
      const int parent = core::kParent[j];
      const double f = 1.0 + distort * (2 * u(rng) - 1);
      d[j] = d[parent] + static_cast<float>(f) * (p[j] - p[parent]);
    }
  }
  for (int j = 0; j < core::kJoints; ++j) {
    // Uniform in a disc of radius jitter * height.
    const double r = (is_extremity(j) && extremity_jitter >= 0 ? extremity_jitter : jitter) * height * std::sqrt(u(rng));
    const double a = u(rng) * 2 * M_PI;
    q.sketch.joints[j] = d[j] + glm::vec2(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)));
    // Nobody draws the hand dummies.
    q.sketch.present[j] = j != core::kLeftHandDummy && j != core::kRightHandDummy;
  }
  return q;
}

double pose_error(const core::SnapshotDb& db, int32_t a, int32_t b) {
  std::array<glm::vec3, kBones> da, db_[4];
  for (int k = 0; k < kBones; ++k) da[k] = glm::normalize(joint(db, a, kBoneJoint[k]) - joint(db, a, kBoneParent[k]));
  for (int c = 0; c < 4; ++c)
    for (int k = 0; k < kBones; ++k)
      db_[c][k] = glm::normalize(joint(db, b, relabel(kBoneJoint[k], c)) - joint(db, b, relabel(kBoneParent[k], c)));
  auto mean_angle = [&](int c, double yaw) {
    const double cy = std::cos(yaw), sy = std::sin(yaw);
    double sum = 0;
    for (int k = 0; k < kBones; ++k) {
      const glm::vec3 v = db_[c][k];
      const glm::vec3 r(static_cast<float>(cy * v.x + sy * v.z), v.y, static_cast<float>(-sy * v.x + cy * v.z));
      sum += std::acos(std::clamp(static_cast<double>(glm::dot(da[k], r)), -1.0, 1.0));
    }
    return sum / kBones;
  };
  double best = INFINITY;
  for (int c = 0; c < 4; ++c) {
    // 1-degree grid, then 0.05-degree steps around the best.
    double by = 0, bv = INFINITY;
    for (int i = 0; i < 360; ++i) {
      const double v = mean_angle(c, i * M_PI / 180);
      if (v < bv) bv = v, by = i * M_PI / 180;
    }
    for (int i = -20; i <= 20; ++i) bv = std::min(bv, mean_angle(c, by + i * 0.05 * M_PI / 180));
    best = std::min(best, bv);
  }
  return best * 180 / M_PI;
}

std::vector<EvalRow> evaluate(const core::SnapshotDb& db, const Matcher& matcher, const EvalOptions& options) {
  std::vector<EvalRow> rows;
  const int top = kSuccessRanks.back();
  for (double jitter : options.jitter) {
    for (Cost cost : options.costs) {
      MatchOptions mo;
      mo.cost = cost;
      mo.search = options.search;
      mo.per_clip = true;
      EvalRow row;
      row.cost = cost;
      row.jitter = jitter;
      std::vector<double> errors;
      for (int i = 0; i < options.queries; ++i) {
        const EvalQuery q =
            make_eval_query(db, options.seed, i, jitter, options.extremity_jitter, options.distort);
        const MatchResults r = matcher.match(q.sketch, top, mo);
        const int32_t clip = db.clip[static_cast<size_t>(q.snapshot)];
        int rank = top + 1;
        for (size_t k = 0; k < r.size(); ++k)
          if (r.snapshot[k] >= 0 && db.clip[static_cast<size_t>(r.snapshot[k])] == clip) {
            rank = static_cast<int>(k) + 1;
            break;
          }
        for (size_t n = 0; n < kSuccessRanks.size(); ++n) row.success[n] += rank <= kSuccessRanks[n];
        errors.push_back(r.snapshot[0] >= 0 ? pose_error(db, q.snapshot, r.snapshot[0]) : 180.0);
      }
      for (double& s : row.success) s /= options.queries;
      std::sort(errors.begin(), errors.end());
      if (!errors.empty()) {
        const size_t m = errors.size() / 2;
        row.median_pose_error = errors.size() % 2 ? errors[m] : 0.5 * (errors[m - 1] + errors[m]);
        row.share_under_15 =
            static_cast<double>(std::lower_bound(errors.begin(), errors.end(), 15.0) - errors.begin()) / errors.size();
      }
      rows.push_back(row);
    }
  }
  return rows;
}

}  // namespace s2m::engine
