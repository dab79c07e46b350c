#include "engine/sketch/drawn_rotation.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>

namespace s2m::engine {

namespace {

float curve_len(glm::vec2 d) { return std::sqrt(d.x * d.x + d.y * d.y); }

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

}  // namespace s2m::engine
