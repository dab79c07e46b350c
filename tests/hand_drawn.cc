#include "tests/hand_drawn.h"

#include <cmath>
#include <glm/geometric.hpp>

namespace s2m::testing {

namespace {

constexpr float kPi = 3.14159265f;

// One axis of the wobble: w(s) for arc length s along the stroke.
struct Wave {
  float amplitude[3], wavelength[3], phase[3];
  float at(float s) const {
    float w = 0;
    for (int j = 0; j < 3; ++j) w += amplitude[j] * std::sin(2 * kPi * s / wavelength[j] + phase[j]);
    return w;
  }
};

Wave random_wave(float amplitude, std::mt19937& rng) {
  std::uniform_real_distribution<float> wavelength(20, 120), phase(0, 2 * kPi), share(0.2f, 1.0f);
  Wave w;
  float total = 0;
  for (int j = 0; j < 3; ++j) total += w.amplitude[j] = share(rng);
  for (int j = 0; j < 3; ++j) {
    w.amplitude[j] *= amplitude / total;
    w.wavelength[j] = wavelength(rng);
    w.phase[j] = phase(rng);
  }
  return w;
}

// Points 2 to 5 units apart along the polyline, its ends included, with their arc lengths.
void sample(const std::vector<glm::vec2>& p, std::mt19937& rng, std::vector<glm::vec2>& out, std::vector<float>& s) {
  std::uniform_real_distribution<float> step(2, 5);
  float along = 0;  // arc length at the start of segment i
  float next = 0;   // arc length of the next point to emit
  for (size_t i = 1; i < p.size(); ++i) {
    const float seg = glm::distance(p[i - 1], p[i]);
    for (; next < along + seg; next += step(rng)) {
      out.push_back(p[i - 1] + (p[i] - p[i - 1]) * ((next - along) / seg));
      s.push_back(next);
    }
    along += seg;
  }
  out.push_back(p.back());
  s.push_back(along);
}

}  // namespace

std::vector<glm::vec2> draw_through(const std::vector<glm::vec2>& through, float amplitude, std::mt19937& rng) {
  std::vector<glm::vec2> out;
  std::vector<float> s;
  sample(through, rng, out, s);
  const Wave wx = random_wave(amplitude, rng), wy = random_wave(amplitude, rng);
  const float len = s.back();
  const glm::vec2 w0(wx.at(0), wy.at(0)), w1(wx.at(len), wy.at(len));
  for (size_t i = 0; i < out.size(); ++i) {
    const float t = s[i] / len;
    out[i] += glm::vec2(wx.at(s[i]), wy.at(s[i])) - ((1 - t) * w0 + t * w1);
  }
  out.front() = through.front();  // exact, not within rounding
  out.back() = through.back();
  return out;
}

std::vector<glm::vec2> draw_circle(const glm::vec2& centre, float radius, float amplitude, std::mt19937& rng) {
  const float start = std::uniform_real_distribution<float>(0, 2 * kPi)(rng);
  std::vector<glm::vec2> polygon;
  for (int i = 0; i <= 48; ++i) {
    const float a = start + 2 * kPi * static_cast<float>(i) / 48;
    polygon.push_back(centre + radius * glm::vec2(std::cos(a), std::sin(a)));
  }
  return draw_through(polygon, amplitude, rng);
}

TrueLimb make_limb(const glm::vec2& root, float upper, float lower, float angle, float bend) {
  const glm::vec2 mid = root + upper * glm::vec2(std::cos(angle), std::sin(angle));
  return {root, mid, mid + lower * glm::vec2(std::cos(angle + bend), std::sin(angle + bend))};
}

TrueFigure random_figure(std::mt19937& rng, float min_bend_deg, float max_bend_deg) {
  std::uniform_real_distribution<float> unit(0, 1), sign(-1, 1);
  // A segment seen from the side at a random tilt out of the picture plane: its length
  // times sqrt(1 - z^2), z uniform (the sine of the tilt), up to 0.9 (64 degrees).
  const auto shorten = [&] {
    const float z = 0.9f * sign(rng);
    return std::sqrt(1 - z * z);
  };
  const auto bend = [&] {
    const float b = (min_bend_deg + (max_bend_deg - min_bend_deg) * unit(rng)) * kPi / 180;
    return sign(rng) < 0 ? -b : b;
  };
  TrueFigure f;
  const float h = f.height;
  const float lean = 0.3f * sign(rng);  // radians from upright
  const glm::vec2 up(std::sin(lean), -std::cos(lean));
  f.pelvis = glm::vec2(0.5f * kCanvasWidth + 20 * sign(rng), 0.55f * kCanvasHeight);
  f.collar = f.pelvis + 0.37f * h * up;
  f.head_radius = 0.065f * h;
  f.head_centre = f.collar + (0.04f * h + f.head_radius) * up;
  f.head_top = f.collar + 0.17f * h * up;
  const float up_angle = std::atan2(up.y, up.x);
  // Limbs start near the spine's end, rarely on it: up to 12 units off.
  const auto near = [&](const glm::vec2& p) {
    const float a = 2 * kPi * unit(rng), r = 12 * std::sqrt(unit(rng));
    return p + r * glm::vec2(std::cos(a), std::sin(a));
  };
  // One limb; the random draws in a fixed order (arguments are evaluated in any order).
  const auto limb = [&](const glm::vec2& attach, float upper, float lower, float angle) {
    const glm::vec2 root = near(attach);
    const float u = upper * shorten(), l = lower * shorten();
    return make_limb(root, u, l, angle, bend());
  };
  for (int side = 0; side < 2; ++side) {
    // An arm points anywhere but within 30 degrees of down along the trunk.
    const float arm = up_angle + kPi + (30 + 300 * unit(rng)) * kPi / 180;
    f.limbs[side] = limb(f.collar, 0.16f * h, 0.15f * h, arm);
    const float leg = up_angle + kPi + 70 * kPi / 180 * sign(rng);
    f.limbs[2 + side] = limb(f.pelvis, 0.24f * h, 0.23f * h, leg);
  }
  return f;
}

}  // namespace s2m::testing
