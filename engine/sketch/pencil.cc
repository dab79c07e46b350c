#include "engine/sketch/pencil.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

namespace s2m::engine {

PencilStyle pencil_style(uint32_t seed) {
  std::mt19937 rng(seed);
  auto u = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  PencilStyle s;
  s.seed = seed;
  s.scale = u(0.8, 1.6);
  s.width = u(1.5, 5.0);
  s.width_swing = u(0.0, 0.4);
  s.ink = u(40, 130);
  s.paper = u(200, 240);
  s.grain = u(2, 9);
  s.gaps = std::uniform_int_distribution<int>(0, 2)(rng);
  s.gap = s.width * u(1.0, 1.2) + 2;
  s.blur = u(0.3, 1.3);
  s.light = u(0.0, 0.45);
  s.light_angle = u(0, 2 * 3.14159265358979);
  return s;
}

cv::Mat draw_pencil(const std::vector<std::vector<glm::vec2>>& strokes, double canvas_w, double canvas_h,
                    const PencilStyle& style) {
  std::mt19937 rng(style.seed * 7919u + 17u);
  auto u = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  const int w = static_cast<int>(std::lround(canvas_w * style.scale));
  const int h = static_cast<int>(std::lround(canvas_h * style.scale));

  // Ink coverage 0..1, drawn one short segment at a time so the width can swing.
  cv::Mat cover(h, w, CV_32F, cv::Scalar(0));
  for (const auto& stroke : strokes) {
    std::vector<glm::vec2> p;
    for (const glm::vec2& q : stroke) p.push_back(q * static_cast<float>(style.scale));
    float total = 0;
    for (size_t k = 1; k < p.size(); ++k) total += glm::distance(p[k - 1], p[k]);
    std::vector<std::pair<float, float>> breaks;  // arc-length intervals the pencil lifted
    for (int g = 0; g < style.gaps; ++g) {
      const float at = static_cast<float>(u(0.2, 0.8)) * total;
      breaks.push_back({at, at + static_cast<float>(style.gap)});
    }
    const double phase = u(0, 6.28), wavelength = u(40, 120) * style.scale;
    const double pressure = u(0.85, 1.0);
    float walked = 0;
    for (size_t k = 1; k < p.size(); ++k) {
      const float seg = glm::distance(p[k - 1], p[k]);
      const int steps = std::max(1, static_cast<int>(std::ceil(seg)));
      for (int s = 0; s < steps; ++s) {
        const float t0 = static_cast<float>(s) / steps, t1 = static_cast<float>(s + 1) / steps;
        const float at = walked + seg * t0;
        bool lifted = false;
        for (const auto& b : breaks) lifted |= at >= b.first && at < b.second;
        if (lifted) continue;
        const glm::vec2 a = p[k - 1] + (p[k] - p[k - 1]) * t0, b = p[k - 1] + (p[k] - p[k - 1]) * t1;
        const double swing = 1 + style.width_swing * std::sin(phase + 6.28318 * at / wavelength);
        const double width = std::max(1.0, style.width * swing);
        // A line of a fractional width: drawn at the whole width below, weighted by the rest.
        const int thick = std::max(1, static_cast<int>(std::floor(width)));
        const double value = pressure * std::min(1.0, width / thick);
        const cv::Point pa(static_cast<int>(std::lround(a.x * 16)), static_cast<int>(std::lround(a.y * 16)));
        const cv::Point pb(static_cast<int>(std::lround(b.x * 16)), static_cast<int>(std::lround(b.y * 16)));
        // Draw into the coverage keeping the strongest value where segments overlap.
        const cv::Rect roi =
            cv::Rect(std::min(pa.x, pb.x) / 16 - thick - 2, std::min(pa.y, pb.y) / 16 - thick - 2,
                     std::abs(pa.x - pb.x) / 16 + 2 * thick + 5, std::abs(pa.y - pb.y) / 16 + 2 * thick + 5) &
            cv::Rect(0, 0, w, h);
        if (roi.empty()) continue;
        cv::Mat patch(roi.size(), CV_32F, cv::Scalar(0));
        const cv::Point off(roi.x * 16, roi.y * 16);
        cv::line(patch, pa - off, pb - off, cv::Scalar(value), thick, cv::LINE_AA, 4);
        cv::Mat dst = cover(roi);
        cv::max(dst, patch, dst);
      }
      walked += seg;
    }
  }

  // Paper: grey with fine grain and a coarser mottle, the ink over it, then focus and light.
  // From the style's seed (OpenCV's cv::randn alone draws from its global generator, so
  // the same seed gave another page each time a process drew it).
  cv::RNG paper_rng(style.seed * 2654435761u + 1u);
  cv::Mat grain(h, w, CV_32F), mottle(h, w, CV_32F);
  paper_rng.fill(grain, cv::RNG::NORMAL, 0, style.grain);
  paper_rng.fill(mottle, cv::RNG::NORMAL, 0, style.grain * 4);
  cv::GaussianBlur(mottle, mottle, cv::Size(0, 0), 6 * style.scale);
  cv::Mat page = cv::Mat(h, w, CV_32F, cv::Scalar(style.paper)) + grain + mottle;
  // Pencil graphite is grainy too: the ink's darkness varies pixel to pixel.
  cv::Mat speckle(h, w, CV_32F);
  paper_rng.fill(speckle, cv::RNG::UNIFORM, 0.75, 1.0);
  cv::Mat ink_cover = cover.mul(speckle);
  page = page.mul(1 - ink_cover) + ink_cover * style.ink;
  cv::GaussianBlur(page, page, cv::Size(0, 0), style.blur);
  const double cx = std::cos(style.light_angle), cy = std::sin(style.light_angle);
  for (int y = 0; y < h; ++y) {
    float* row = page.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      // 0 at the lit corner, 1 at the far one, along the light's direction.
      const double along = 0.5 + ((x - 0.5 * w) * cx + (y - 0.5 * h) * cy) / std::hypot(w, h);
      row[x] = static_cast<float>(row[x] * (1 - style.light * along));
    }
  }
  cv::Mat out;
  page.convertTo(out, CV_8U);
  return out;
}

}  // namespace s2m::engine
