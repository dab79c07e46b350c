#include "engine/match/pose_math.h"

#include <algorithm>
#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include "core/error.h"

namespace s2m::engine {

int relabel(int joint, int labelling) { return (labelling & swap_bit(joint)) ? core::kMirror[joint] : joint; }

PreparedSketch prepare_sketch(const Sketch2D& sketch, Cost cost) {
  PreparedSketch p;
  p.cost = cost;
  // The drawing's size, for telling a bone drawn with no length from a short one.
  glm::vec2 lo(INFINITY), hi(-INFINITY);
  for (int j = 0; j < core::kJoints; ++j)
    if (sketch.present[j]) lo = glm::min(lo, sketch.joints[j]), hi = glm::max(hi, sketch.joints[j]);
  const float extent = std::max(hi.x - lo.x, hi.y - lo.y);
  if (cost == Cost::kPoints) {
    if (!sketch.present[core::kPelvis]) throw core::InputError("", "the sketch needs a pelvis (the spine's lower end)");
    const glm::vec2 pelvis = sketch.joints[core::kPelvis];
    for (int c = 0; c < 4; ++c) {
      glm::vec2 sum(0.0f);  // relative to the pelvis, which keeps the sums small
      float count = 1;      // the pelvis
      for (int b = 0; b < kBones; ++b) {
        const int j = relabel(kBoneJoint[b], c);
        p.weight[c][b] = sketch.present[j] ? 1.0f : 0.0f;
        p.dir[c][b] = sketch.present[j] ? sketch.joints[j] - pelvis : glm::vec2(0.0f);
        sum += p.dir[c][b];
        count += p.weight[c][b];
      }
      if (count < 3) throw core::InputError("", "the sketch needs at least three joints to compare");
      const glm::vec2 centroid = sum / count;
      float size2 = glm::dot(centroid, centroid);  // the pelvis, at -centroid
      for (int b = 0; b < kBones; ++b) {
        if (p.weight[c][b] <= 0) continue;
        p.dir[c][b] -= centroid;
        size2 += glm::dot(p.dir[c][b], p.dir[c][b]);
      }
      if (!(size2 > 1e-12f * std::max(extent * extent, 1e-24f)))
        throw core::InputError("", "the sketch's joints all lie on one point");
      const float inv = 1.0f / std::sqrt(size2);
      for (int b = 0; b < kBones; ++b) p.dir[c][b] *= inv;
      p.weight_sum[c] = count;
    }
    return p;
  }
  for (int c = 0; c < 4; ++c) {
    float wsum = 0;
    int drawn = 0;
    for (int b = 0; b < kBones; ++b) {
      const int j = relabel(kBoneJoint[b], c), q = relabel(kBoneParent[b], c);
      glm::vec2 v(0.0f);
      float w = 0;
      if (sketch.present[j] && sketch.present[q]) {
        v = sketch.joints[j] - sketch.joints[q];
        // A bone drawn with no length (an arm started on the collar itself) says nothing.
        if (glm::length(v) > 1e-6f * std::max(extent, 1e-12f)) w = core::kMatchWeight[kBoneJoint[b]];
      }
      p.weight[c][b] = w;
      p.dir[c][b] = w > 0 ? glm::normalize(v) : glm::vec2(0.0f);
      wsum += w;
      drawn += w > 0;
    }
    if (drawn < 2) throw core::InputError("", "the sketch needs at least two bones with a matching weight");
    p.weight_sum[c] = wsum;
  }
  return p;
}

float score_projected(const PreparedSketch& p, int labelling, const std::array<glm::vec2, kBones>& r) {
  if (p.cost == Cost::kPoints) {
    // The projected points: the pelvis at 0 and each bone's end joint along the chain.
    std::array<glm::vec2, kBones> q;
    glm::vec2 sum(0.0f), pelvis_dir(0.0f);
    for (int b = 0; b < kBones; ++b) {
      q[b] = (kBoneParentBone[b] < 0 ? glm::vec2(0.0f) : q[kBoneParentBone[b]]) + r[b];
      const float w = p.weight[labelling][b];
      sum += w * q[b];
      pelvis_dir -= w * p.dir[labelling][b];
    }
    const glm::vec2 centroid = sum / p.weight_sum[labelling];
    // Both sets centred: the cosine between the stacked drawn and projected points.
    float n = glm::dot(pelvis_dir, -centroid), d = glm::dot(centroid, centroid);
    for (int b = 0; b < kBones; ++b) {
      const float w = p.weight[labelling][b];
      const glm::vec2 x = q[b] - centroid;
      n += w * glm::dot(p.dir[labelling][b], x);
      d += w * glm::dot(x, x);
    }
    return n > 0 && d > 0 ? n / std::sqrt(d) : 0.0f;
  }
  // Equation 3.2: weighted mean angle; a bone seen end-on (no projected length) is
  // perpendicular to anything drawn.
  float cost = 0;
  for (int b = 0; b < kBones; ++b) {
    const float w = p.weight[labelling][b];
    if (w <= 0) continue;
    const glm::vec2 v = p.dir[labelling][b];
    const float cross = v.x * r[b].y - v.y * r[b].x, dot = glm::dot(v, r[b]);
    const float angle = (cross == 0 && dot == 0) ? static_cast<float>(M_PI / 2) : std::atan2(std::abs(cross), dot);
    cost += w * angle;
  }
  return 1.0f - cost / (p.weight_sum[labelling] * static_cast<float>(M_PI));
}

float wrap_yaw(float yaw_radians) {
  const float two_pi = static_cast<float>(2 * M_PI);
  float y = std::fmod(yaw_radians, two_pi);
  if (y < 0) y += two_pi;
  if (y >= two_pi) y -= two_pi;
  return y;
}

float yaw_degrees(float yaw_radians) {
  float d = yaw_radians * static_cast<float>(180.0 / M_PI);
  d = std::fmod(d, 360.0f);
  if (d < 0) d += 360.0f;
  if (d >= 360.0f) d -= 360.0f;
  return d;
}

}  // namespace s2m::engine
