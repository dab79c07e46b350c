#include "eval/draw_model.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <random>

#include "engine/match/pose_math.h"

namespace s2m::engine {

namespace {

using core::kJoints;

// A generator of its own for each part, so dropping one part leaves the others' strokes
// as they were (splitmix64 of the seed and the part).
std::mt19937_64 part_rng(uint64_t seed, int part) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * static_cast<uint64_t>(part + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return std::mt19937_64(z ^ (z >> 31));
}

double uniform(std::mt19937_64& rng) { return std::uniform_real_distribution<double>(0.0, 1.0)(rng); }

// Moves the ends of an open polyline along their end segments: by e0 (first end) and e1
// (last end) times the segment's length, outward when positive.
void move_ends(std::vector<glm::vec2>& p, float e0, float e1) {
  const size_t n = p.size();
  const glm::vec2 first = p[0] - p[1], last = p[n - 1] - p[n - 2];
  p[0] += e0 * first;
  p[n - 1] += e1 * last;
}

// Points every `step` along the polyline, keeping its corners.
std::vector<glm::vec2> densify(const std::vector<glm::vec2>& p, float step) {
  std::vector<glm::vec2> out = {p.front()};
  for (size_t i = 1; i < p.size(); ++i) {
    const int n = std::max(1, static_cast<int>(std::ceil(glm::distance(p[i - 1], p[i]) / step)));
    for (int k = 1; k <= n; ++k) out.push_back(p[i - 1] + (p[i] - p[i - 1]) * (static_cast<float>(k) / n));
  }
  return out;
}

// Adds the hand's wobble: offsets of exactly `amplitude` in random directions at knots
// every `knot` along the stroke, blended by smoothstep between knots.
void wobble(std::vector<glm::vec2>& p, float amplitude, float knot, std::mt19937_64& rng) {
  std::vector<float> along(p.size(), 0.0f);
  for (size_t i = 1; i < p.size(); ++i) along[i] = along[i - 1] + glm::distance(p[i - 1], p[i]);
  const size_t knots = static_cast<size_t>(along.back() / knot) + 2;
  std::vector<glm::vec2> offset(knots);
  for (glm::vec2& o : offset) {
    const double a = uniform(rng) * 2 * M_PI;
    o = amplitude * glm::vec2(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)));
  }
  for (size_t i = 0; i < p.size(); ++i) {
    const float t = along[i] / knot;
    const size_t k = std::min(static_cast<size_t>(t), knots - 2);
    const float f = std::clamp(t - static_cast<float>(k), 0.0f, 1.0f);
    p[i] += offset[k] + (offset[k + 1] - offset[k]) * (f * f * (3 - 2 * f));
  }
}

}  // namespace

DrawnFigure draw_figure(const std::array<glm::vec3, kJoints>& pose, float yaw, float pitch, const DrawOptions& o,
                        uint64_t seed) {
  const Camera cam = camera_axes(yaw, pitch);
  std::array<glm::vec2, kJoints> p;
  for (int j = 0; j < kJoints; ++j) p[j] = glm::vec2(glm::dot(cam.ex, pose[j]), glm::dot(cam.ey, pose[j]));
  glm::vec2 lo = p[0], hi = p[0];
  for (const glm::vec2& x : p) lo = glm::min(lo, x), hi = glm::max(hi, x);
  const float height = std::max(hi.y - lo.y, 1e-3f);
  const glm::vec2 centre = 0.5f * (lo + hi);

  // The figure as drawn, screen units, y up: foreshortening as people draw it, then
  // rough proportions. One factor per bone is drawn even when distort is 0, so the rest
  // of the randomness does not depend on it.
  std::mt19937_64 rng = part_rng(seed, -1);
  std::array<glm::vec2, kJoints> d = p;
  for (int j = 1; j < kJoints; ++j) {
    const int parent = core::kParent[j];
    const glm::vec2 v = p[j] - p[parent];
    const float projected = glm::length(v), full = glm::distance(pose[j], pose[parent]);
    const float drawn = projected + static_cast<float>(o.foreshortening) * (full - projected);
    const float scale = static_cast<float>(1.0 + o.distort * (2 * uniform(rng) - 1));
    d[j] = d[parent] + (projected > 1e-6f * height ? v * (drawn * scale / projected) : glm::vec2(0.0f));
  }

  DrawnFigure out;
  const float s = kCanvasHeight / height;
  auto to_canvas = [&](const glm::vec2& x) {
    return glm::vec2((x.x - centre.x) * s + kCanvasHeight, -(x.y - centre.y) * s + 0.75f * kCanvasHeight);
  };
  for (int j = 0; j < kJoints; ++j) out.truth[j] = to_canvas(p[j]), out.drawn[j] = to_canvas(d[j]);
  out.height = kCanvasHeight;
  out.scale = s;

  struct PartJoints {
    Part part;
    int root, mid, end;  // limbs: the attachment, elbow or knee, hand or foot
  };
  const PartJoints limbs[] = {{Part::kLeftArm, core::kLeftShoulder, core::kLeftElbow, core::kLeftHand},
                              {Part::kRightArm, core::kRightShoulder, core::kRightElbow, core::kRightHand},
                              {Part::kLeftLeg, core::kLeftHip, core::kLeftKnee, core::kLeftFoot},
                              {Part::kRightLeg, core::kRightHip, core::kRightKnee, core::kRightFoot}};
  const float step = kStrokeStep * height, amplitude = static_cast<float>(o.wobble) * height;
  const float e = static_cast<float>(o.end_error);
  for (int part = 0; part < 6; ++part) {
    if (o.drop[static_cast<size_t>(part)] && part != static_cast<int>(Part::kSpine)) continue;
    std::mt19937_64 r = part_rng(seed, part);
    // The same draws in the same order whatever the options, so strokes of one seed
    // differ between option sets only where the options say.
    const bool reverse = uniform(r) < (part < 2 ? 0.5 : o.inward_share);
    const float e0 = e * static_cast<float>(2 * uniform(r) - 1), e1 = e * static_cast<float>(2 * uniform(r) - 1);
    const bool circle = uniform(r) < o.head_circle_share;
    const double start = uniform(r) * 2 * M_PI;
    std::vector<glm::vec2> ctrl;
    if (part == static_cast<int>(Part::kSpine)) {
      ctrl = {d[core::kPelvis], d[core::kLowerSpine], d[core::kUpperSpine], d[core::kCollar]};
    } else if (part == static_cast<int>(Part::kHead) && circle) {
      // From the chin to the crown; swept from a random start, either way round.
      const glm::vec2 c = 0.5f * (d[core::kUpperNeck] + d[core::kHead]);
      const float radius = std::max(0.5f * glm::distance(d[core::kUpperNeck], d[core::kHead]), 1e-3f * height);
      const double sweep = (reverse ? -2 : 2) * M_PI * (1 + e0);
      const int n = std::max(24, static_cast<int>(std::ceil(2 * M_PI * radius / step)));
      for (int k = 0; k <= n; ++k) {
        const double a = start + sweep * k / n;
        ctrl.push_back(c + radius * glm::vec2(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))));
      }
    } else if (part == static_cast<int>(Part::kHead)) {
      ctrl = {d[core::kCollar], d[core::kLowerNeck], d[core::kUpperNeck], d[core::kHead]};
    } else {
      const PartJoints& l = limbs[part - 2];
      if (o.limbs_from_trunk) ctrl.push_back(d[part < 4 ? core::kCollar : core::kPelvis]);
      ctrl.insert(ctrl.end(), {d[l.root], d[l.mid], d[l.end]});
    }
    const bool closed = part == static_cast<int>(Part::kHead) && circle;
    if (!closed) {
      move_ends(ctrl, e0, e1);
      if (reverse) std::reverse(ctrl.begin(), ctrl.end());
    }
    std::vector<glm::vec2> points = densify(ctrl, step);
    wobble(points, amplitude, kWobbleKnot * height, r);
    Stroke stroke;
    stroke.part = static_cast<Part>(part);
    for (const glm::vec2& x : points) stroke.canvas_points.push_back(to_canvas(x));
    out.strokes.push_back(std::move(stroke));
  }
  return out;
}

}  // namespace s2m::engine
