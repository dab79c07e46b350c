#include "eval/pose_floor.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <glm/geometric.hpp>

namespace s2m::engine {

namespace {

// Room for float rounding in pose_error: a cosine 2e-7 too large near 1 makes an angle
// up to 6.3e-4 radians (0.036 degrees) too small.
constexpr double kBoundSlack = 0.05 * M_PI / 180;  // radians of mean angle

std::array<glm::vec3, kBones> unit_bones(const core::JointPositions& p) {
  std::array<glm::vec3, kBones> u;
  for (int k = 0; k < kBones; ++k) u[k] = glm::normalize(p[kBoneJoint[k]] - p[kBoneParent[k]]);
  return u;
}

double elevation(const glm::vec3& v) { return std::asin(std::clamp(static_cast<double>(v.y), -1.0, 1.0)); }

// The closed form of a pair: cos t_k(yaw) = a[k] + r[k] cos(yaw - phi[k]) (pose_floor.h).
struct PairTerms {
  std::array<double, kBones> a, r, phi;
};

PairTerms pair_terms(const std::array<glm::vec3, kBones>& u, const glm::vec3* v, const std::array<int, kBones>& map) {
  PairTerms t;
  for (int k = 0; k < kBones; ++k) {
    const glm::vec3 w = v[map[k]];
    const double b = static_cast<double>(u[k].x) * w.x + static_cast<double>(u[k].z) * w.z;
    const double c = static_cast<double>(u[k].x) * w.z - static_cast<double>(u[k].z) * w.x;
    t.a[k] = static_cast<double>(u[k].y) * w.y;
    t.r[k] = std::sqrt(b * b + c * c);
    t.phi[k] = std::atan2(c, b);
  }
  return t;
}

// Whether splitting the turn into `intervals` equal yaw intervals, each bone at its own
// best yaw within each, puts every interval's mean angle at `limit` (radians) or above.
bool intervals_rule_out(const PairTerms& t, int intervals, double limit) {
  const double half = M_PI / intervals, budget = limit * kBones;
  for (int m = 0; m < intervals; ++m) {
    const double mid = (2 * m + 1) * half;
    double sum = 0;
    for (int k = 0; k < kBones && sum < budget; ++k) {
      const double off = std::max(0.0, std::abs(std::remainder(t.phi[k] - mid, 2 * M_PI)) - half);
      sum += std::acos(std::clamp(t.a[k] + t.r[k] * std::cos(off), -1.0, 1.0));
    }
    if (sum < budget) return false;
  }
  return true;
}

}  // namespace

PoseFloor::PoseFloor(const core::SnapshotDb& db) : db_(db), dir_(db.size() * kBones), elevation_(db.size() * kBones) {
  for (size_t s = 0; s < db.size(); ++s) {
    const std::array<glm::vec3, kBones> u = unit_bones(db.joints(static_cast<int32_t>(s)));
    for (int k = 0; k < kBones; ++k) {
      dir_[s * kBones + k] = u[k];
      elevation_[s * kBones + k] = elevation(u[k]);
    }
  }
  for (int c = 0; c < 4; ++c)
    for (int k = 0; k < kBones; ++k) {
      const int j = relabel(kBoneJoint[k], c), p = relabel(kBoneParent[k], c);
      int found = -1;
      for (int m = 0; m < kBones; ++m)
        if (kBoneJoint[m] == j && kBoneParent[m] == p) found = m;
      assert(found >= 0);  // a labelling maps every compared bone to a compared bone
      relabel_[c][k] = found;
    }
}

FloorResult PoseFloor::floor(const core::JointPositions& truth, const std::vector<uint8_t>& excluded_clip) const {
  const std::array<glm::vec3, kBones> u = unit_bones(truth);
  std::array<double, kBones> u_elevation;
  for (int k = 0; k < kBones; ++k) u_elevation[k] = elevation(u[k]);
  struct Candidate {
    double cos_sum;  // S*
    double bound;    // the larger of the cosine-sum and elevation bounds, radians
    int32_t snapshot;
    int labelling;
  };
  std::vector<Candidate> c;  // every pair (snapshot, labelling) searched
  c.reserve(db_.size() * 4);
  for (size_t s = 0; s < db_.size(); ++s) {
    if (!excluded_clip.empty() && excluded_clip[static_cast<size_t>(db_.clip[s])]) continue;
    const glm::vec3* v = dir_.data() + s * kBones;
    const double* e = elevation_.data() + s * kBones;
    for (int labelling = 0; labelling < 4; ++labelling) {
      const std::array<int, kBones>& map = relabel_[labelling];
      double a = 0, b = 0, cc = 0, el = 0;
      for (int k = 0; k < kBones; ++k) {
        const TurnCosine t = turn_cosine(u[k], v[map[k]]);
        a += t.a;
        b += t.b;
        cc += t.c;
        el += std::abs(u_elevation[k] - e[map[k]]);
      }
      const double cos_sum = a + std::sqrt(b * b + cc * cc);
      const double bound = std::max(2 * kAngleBound * (1 - cos_sum / kBones), el / kBones);
      c.push_back({cos_sum, bound, static_cast<int32_t>(s), labelling});
    }
  }
  FloorResult r;
  if (c.empty()) return r;
  // Best first by S*, ties to the lower snapshot and labelling.
  const auto first = [](const Candidate& x, const Candidate& y) {
    return x.cos_sum > y.cos_sum ||
           (x.cos_sum == y.cos_sum &&
            (x.snapshot < y.snapshot || (x.snapshot == y.snapshot && x.labelling < y.labelling)));
  };
  std::sort(c.begin(), c.end(), first);
  double best = INFINITY;  // degrees, as pose_error gives it
  for (size_t i = 0; i < c.size(); ++i) {
    const Candidate& x = c[i];
    if (i >= static_cast<size_t>(kFirstExact)) {
      const double limit = best * M_PI / 180 + kBoundSlack;
      if (x.bound >= limit) continue;
      const PairTerms t = pair_terms(u, dir_.data() + static_cast<size_t>(x.snapshot) * kBones, relabel_[x.labelling]);
      if (intervals_rule_out(t, kCoarseIntervals, limit) || intervals_rule_out(t, kFineIntervals, limit)) continue;
    }
    const double e = pose_error_labelled(truth, db_.joints(x.snapshot), x.labelling);
    ++r.evaluated;
    if (e < best) best = e, r.snapshot = x.snapshot;
  }
  r.error = best;
  return r;
}

}  // namespace s2m::engine
