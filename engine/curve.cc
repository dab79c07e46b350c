#include "engine/curve.h"

#include <algorithm>
#include <glm/geometric.hpp>

#include "core/pose.h"

namespace s2m::engine {

CurveCode encode_drawn_curve(std::span<const glm::vec2> points) {
  return encode_curve_points([&](int k) { return points[static_cast<size_t>(k)]; }, static_cast<int>(points.size()),
                             glm::vec2(0.0f));
}

std::vector<int32_t> sub_window_lengths(int32_t max_samples) {
  std::vector<int32_t> out;
  if (max_samples < 2) return out;
  out.push_back(max_samples);
  for (int i = 1; static_cast<int>(out.size()) < kMaxSubWindowLengths; ++i) {
    const auto l = static_cast<int32_t>(std::lround(max_samples * std::pow(0.8, i)));
    if (l < kMinSubWindowSamples) break;
    if (l != out.back()) out.push_back(l);
  }
  return out;
}

int32_t sub_window_starts(int32_t length, int32_t samples, int32_t anchor, int32_t& first) {
  first = anchor < 0 ? 0 : std::max(0, anchor - length + 1);
  const int32_t last = anchor < 0 ? samples - length : std::min(anchor, samples - length);
  return std::max(0, last - first + 1);
}

int32_t sub_window_count(std::span<const int32_t> lengths, int32_t samples, int32_t anchor) {
  int32_t n = 0, first = 0;
  for (int32_t l : lengths) n += sub_window_starts(l, samples, anchor, first);
  return n;
}

bool sub_window_at(std::span<const int32_t> lengths, int32_t samples, int32_t anchor, int32_t index, int32_t& length,
                   int32_t& start) {
  for (int32_t l : lengths) {
    int32_t first = 0;
    const int32_t n = sub_window_starts(l, samples, anchor, first);
    if (index < n) {
      length = l;
      start = first + index;
      return true;
    }
    index -= n;
  }
  return false;
}

TrajectoryHit match_polyline(const CurveCode& drawn, std::span<const glm::vec2> samples) {
  const auto n = static_cast<int32_t>(samples.size());
  const std::vector<int32_t> lengths = sub_window_lengths(n);
  return best_sub_window(
      drawn, [&](int k) { return samples[static_cast<size_t>(k)]; }, n, -1, lengths);
}

// ---- Tracks ------------------------------------------------------------------------

int32_t JointTracks::sample_at(int32_t clip, double seconds) const {
  const int32_t n = count[static_cast<size_t>(clip)];
  const auto k = static_cast<int64_t>(std::llround(seconds * kTrackRate));
  return static_cast<int32_t>(std::clamp<int64_t>(k, 0, std::max(n - 1, 0)));
}

JointTracks build_joint_tracks(const core::MotionDb& motion) {
  using core::kJoints;
  JointTracks t;
  for (const core::ClipInfo& c : motion.clips) {
    const double duration = c.duration();
    const int32_t n = c.frame_count > 0 ? static_cast<int32_t>(std::floor(duration * kTrackRate + 1e-9)) + 1 : 0;
    t.first.push_back(t.total);
    t.count.push_back(n);
    t.total += n;
  }
  t.positions.resize(static_cast<size_t>(t.total) * kJoints * 3);
  t.rotations.resize(static_cast<size_t>(t.total) * kJoints);
  std::array<glm::vec3, kJoints> p0, p1;
  std::array<glm::quat, kJoints> w0, w1;
  for (size_t ci = 0; ci < motion.clips.size(); ++ci) {
    const core::ClipInfo& c = motion.clips[ci];
    const std::span<const glm::vec3, kJoints> rest(motion.rest_offsets.data() + ci * kJoints, kJoints);
    const auto fk = [&](int64_t f, std::array<glm::vec3, kJoints>& p, std::array<glm::quat, kJoints>& w) {
      const size_t at = static_cast<size_t>(c.first_frame + f);
      core::forward_kinematics(rest,
                               std::span<const glm::quat, kJoints>(motion.rotations.data() + at * kJoints, kJoints),
                               motion.root_positions[at], p, w.data());
    };
    int64_t have0 = -1, have1 = -1;  // frames held in p0/w0 and p1/w1
    for (int32_t k = 0; k < t.count[ci]; ++k) {
      const double f = k / kTrackRate * c.fps;
      const auto f0 = std::min<int64_t>(static_cast<int64_t>(std::floor(f + 1e-9)), c.frame_count - 1);
      const int64_t f1 = std::min<int64_t>(f0 + 1, c.frame_count - 1);
      const float a = static_cast<float>(std::clamp(f - static_cast<double>(f0), 0.0, 1.0));
      if (have0 != f0) {
        if (have1 == f0)
          p0 = p1, w0 = w1;
        else
          fk(f0, p0, w0);
        have0 = f0;
      }
      if (have1 != f1) {
        fk(f1, p1, w1);
        have1 = f1;
      }
      const int64_t s = t.first[ci] + k;
      for (int j = 0; j < kJoints; ++j) {
        const glm::vec3 p = p0[j] + (p1[j] - p0[j]) * a;
        float* out = t.positions.data() + (static_cast<size_t>(j) * static_cast<size_t>(t.total) + s) * 3;
        out[0] = p.x, out[1] = p.y, out[2] = p.z;
        const glm::quat q1 = glm::dot(w0[j], w1[j]) < 0 ? -w1[j] : w1[j];
        t.rotations[static_cast<size_t>(s) * kJoints + j] = glm::normalize(w0[j] * (1 - a) + q1 * a);
      }
    }
  }
  return t;
}

// ---- Rotation curves ---------------------------------------------------------------

namespace {

// Axis times angle of a unit quaternion, the angle in [0, pi].
glm::vec3 rotation_vector(glm::quat q) {
  if (q.w < 0) q = -q;
  const glm::vec3 v(q.x, q.y, q.z);
  const float s = glm::length(v);
  if (s < 1e-12f) return 2.0f * v;  // small angles: sin(a/2) ~ a/2
  return v * (2.0f * std::atan2(s, q.w) / s);
}

// The ellipse through `p` by linear least squares on the conic A x^2 + B xy + C y^2 +
// D x + E y + F = 0 under A + C = 1 (a constraint blind to turning and moving the
// points; it excludes no ellipse), on points centred and scaled to unit spread. Gives
// the centre, the unit major axis and the radii rx >= ry; false when the points fit no
// ellipse (a line, a hyperbola-like zigzag).
template <size_t N>
bool fit_ellipse(const std::array<glm::vec2, N>& p, glm::vec2& centre, glm::vec2& major, float& rx, float& ry) {
  glm::dvec2 m(0.0);
  for (const glm::vec2& x : p) m += glm::dvec2(x);
  m /= static_cast<double>(N);
  double spread = 0;
  for (const glm::vec2& x : p) spread += glm::dot(glm::dvec2(x) - m, glm::dvec2(x) - m);
  spread = std::sqrt(spread / N);
  if (!(spread > 0)) return false;
  // Normal equations of the five unknowns (A, B, D, E, F); C = 1 - A.
  double n[5][6] = {};
  for (const glm::vec2& pt : p) {
    const glm::dvec2 x = (glm::dvec2(pt) - m) / spread;
    const double row[5] = {x.x * x.x - x.y * x.y, x.x * x.y, x.x, x.y, 1.0}, rhs = -x.y * x.y;
    for (int i = 0; i < 5; ++i) {
      for (int j = 0; j < 5; ++j) n[i][j] += row[i] * row[j];
      n[i][5] += row[i] * rhs;
    }
  }
  for (int col = 0; col < 5; ++col) {  // Gaussian elimination, partial pivoting
    int piv = col;
    for (int r = col + 1; r < 5; ++r)
      if (std::fabs(n[r][col]) > std::fabs(n[piv][col])) piv = r;
    if (std::fabs(n[piv][col]) < 1e-12) return false;
    for (int k = 0; k < 6; ++k) std::swap(n[col][k], n[piv][k]);
    for (int r = 0; r < 5; ++r) {
      if (r == col) continue;
      const double f = n[r][col] / n[col][col];
      for (int k = col; k < 6; ++k) n[r][k] -= f * n[col][k];
    }
  }
  const double A = n[0][5] / n[0][0], B = n[1][5] / n[1][1], D = n[2][5] / n[2][2], E = n[3][5] / n[3][3],
               F = n[4][5] / n[4][4], C = 1 - A;
  const double det = 4 * A * C - B * B;
  if (!(det > 1e-9)) return false;  // not an ellipse
  const glm::dvec2 c((B * E - 2 * C * D) / det, (B * D - 2 * A * E) / det);
  const double value = F + 0.5 * (D * c.x + E * c.y);  // the conic at its centre
  // Eigenvalues of [[A, B/2], [B/2, C]]: both of the sign opposite to `value`.
  const double h = 0.5 * (A - C), r = std::sqrt(h * h + 0.25 * B * B);
  const double l_small = 0.5 * (A + C) - r, l_large = 0.5 * (A + C) + r;
  if (!(l_small > 0) || !(value < 0)) return false;
  rx = static_cast<float>(std::sqrt(-value / l_small) * spread);
  ry = static_cast<float>(std::sqrt(-value / l_large) * spread);
  // The major axis: the eigenvector of the smaller eigenvalue.
  const glm::dvec2 e1(0.5 * B, l_small - A), e2(l_small - C, 0.5 * B);
  const glm::dvec2 e = glm::dot(e1, e1) >= glm::dot(e2, e2) ? e1 : e2;
  major = glm::dot(e, e) > 0 ? glm::vec2(glm::normalize(e)) : glm::vec2(1, 0);
  centre = glm::vec2(m + c * spread);
  return std::isfinite(rx) && std::isfinite(ry) && rx > 0;
}

}  // namespace

DrawnRotation analyse_rotation_curve(std::span<const glm::vec2> points) {
  DrawnRotation r;
  const auto n = static_cast<int>(points.size());
  if (n < 3) return r;
  // Even arc-length samples, so the PCA weighs the shape, not the drawing speed.
  float total = 0;
  for (int k = 0; k + 1 < n; ++k) total += curve_len(points[k + 1] - points[k]);
  if (!(total > 0)) return r;
  constexpr int kSamples = 65;
  std::array<glm::vec2, kSamples> q;
  {
    int k = 0;
    float acc = 0;
    for (int i = 0; i < kSamples; ++i) {
      const float want = total * static_cast<float>(i) / (kSamples - 1);
      while (k + 2 < n && acc + curve_len(points[k + 1] - points[k]) < want)
        acc += curve_len(points[k + 1] - points[k]), ++k;
      const float seg = curve_len(points[k + 1] - points[k]);
      const float t = seg > 0 ? std::clamp((want - acc) / seg, 0.0f, 1.0f) : 0.0f;
      q[i] = points[k] + (points[k + 1] - points[k]) * t;
    }
  }
  glm::vec2 ex, ey, c;
  float rx = 0, ry = 0;
  if (!fit_ellipse(q, c, ex, rx, ry)) {
    // The method as written: the principal axes and the arc's box in their frame.
    glm::vec2 m(0.0f);
    for (const glm::vec2& p : q) m += p;
    m /= static_cast<float>(kSamples);
    float cxx = 0, cxy = 0, cyy = 0;
    for (const glm::vec2& p : q) {
      const glm::vec2 d = p - m;
      cxx += d.x * d.x, cxy += d.x * d.y, cyy += d.y * d.y;
    }
    const float h = 0.5f * (cxx - cyy);
    const float lambda = 0.5f * (cxx + cyy) + std::sqrt(h * h + cxy * cxy);
    const glm::vec2 v1(cxy, lambda - cxx), v2(lambda - cyy, cxy);
    const glm::vec2 v = glm::dot(v1, v1) >= glm::dot(v2, v2) ? v1 : v2;
    ex = glm::dot(v, v) > 0 ? glm::normalize(v) : glm::vec2(1, 0);
    ey = glm::vec2(-ex.y, ex.x);
    glm::vec2 lo(INFINITY), hi(-INFINITY);
    for (const glm::vec2& p : q) {
      const glm::vec2 uv(glm::dot(p - m, ex), glm::dot(p - m, ey));
      lo = glm::min(lo, uv), hi = glm::max(hi, uv);
    }
    rx = 0.5f * (hi.x - lo.x), ry = 0.5f * (hi.y - lo.y);
    const glm::vec2 mid = 0.5f * (lo + hi);
    c = m + mid.x * ex + mid.y * ey;
    if (ry > rx) {  // keep Rx >= Ry, still a rotation of the frame
      std::swap(rx, ry);
      const glm::vec2 old = ex;
      ex = ey, ey = -old;
    }
  }
  ey = glm::vec2(-ex.y, ex.x);
  std::array<glm::vec2, kSamples> uv;
  for (int i = 0; i < kSamples; ++i) uv[i] = glm::vec2(glm::dot(q[i] - c, ex), glm::dot(q[i] - c, ey));
  if (!(rx > 0) || ry < 0.05f * rx) return r;                     // a line: no circle to read
  const float dz = std::sqrt(std::max(0.0f, rx * rx - ry * ry));  // Equation 3.4
  const glm::vec3 X(rx * ex, 0.0f);
  for (int s = 0; s < 2; ++s) {
    const glm::vec3 Y(ry * ey, s == 0 ? dz : -dz);
    const glm::vec3 axis = glm::normalize(glm::cross(X, Y));
    float sweep = 0;
    glm::vec3 prev(0.0f);
    for (int i = 0; i < kSamples; ++i) {
      const glm::vec2 d = uv[i];
      const glm::vec3 P = d.x * glm::vec3(ex, 0.0f) + (d.y / ry) * Y;
      if (i > 0) sweep += std::atan2(glm::dot(axis, glm::cross(prev, P)), glm::dot(prev, P));
      prev = P;
    }
    r.axis[s] = sweep < 0 ? -axis : axis;
    r.angle[s] = std::fabs(sweep);
  }
  r.valid = r.angle[0] > 0 || r.angle[1] > 0;
  return r;
}

float compare_rotation(const DrawnRotation& drawn, const glm::vec3& real) {
  const float angle = glm::length(real);
  if (!drawn.valid || angle < kMinTurn) return 0.0f;
  const glm::vec3 axis = real / angle;
  float best = 0;
  for (int s = 0; s < 2; ++s) {
    if (!(drawn.angle[s] > 0)) continue;
    const float a = std::max(0.0f, glm::dot(drawn.axis[s], axis));
    const float ratio = std::min(angle, drawn.angle[s]) / std::max(angle, drawn.angle[s]);
    best = std::max(best, a * ratio);
  }
  return best;
}

TrajectoryHit best_rotation_window(const DrawnRotation& drawn, const JointTracks& tracks, int joint, int64_t first,
                                   int32_t count, int32_t anchor, const Camera& camera,
                                   std::span<const int32_t> lengths) {
  // acc[k]: rotation vector accumulated from sample 0 to k of the window, screen axes.
  const glm::vec3 ez = glm::cross(camera.ex, camera.ey);
  std::vector<glm::vec3> acc(static_cast<size_t>(std::max(count, 1)), glm::vec3(0.0f));
  for (int32_t k = 1; k < count; ++k) {
    const glm::quat a = tracks.rotations[static_cast<size_t>(first + k - 1) * core::kJoints + joint];
    const glm::quat b = tracks.rotations[static_cast<size_t>(first + k) * core::kJoints + joint];
    const glm::vec3 w = rotation_vector(b * glm::inverse(a));  // world frame, from sample k-1 to k
    acc[k] = acc[k - 1] + glm::vec3(glm::dot(camera.ex, w), glm::dot(camera.ey, w), glm::dot(ez, w));
  }
  TrajectoryHit best;
  best.score = -1;
  const int32_t n = sub_window_count(lengths, count, anchor);
  for (int32_t index = 0; index < n; ++index) {
    int32_t length = 0, start = 0;
    sub_window_at(lengths, count, anchor, index, length, start);
    const float score = compare_rotation(drawn, acc[start + length - 1] - acc[start]);
    if (score > best.score) best = {score, start, length};
  }
  if (best.score < 0) best = {};
  return best;
}

}  // namespace s2m::engine
