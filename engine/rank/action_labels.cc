#include "engine/rank/action_labels.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <glm/geometric.hpp>

namespace s2m::engine {

namespace {

struct Rule {
  const char* label;
  std::vector<std::string_view> keywords;
};

// The table of action_labels.h, in the same order.
const std::vector<Rule>& rules() {
  static const std::vector<Rule> r = {
      {"dance", {"danc", "salsa", "lambada", "charleston", "macarena", "ballet", "pirouette"}},
      {"kick", {"kick", "mawashigeri", "yokogeri", "maegeri"}},
      {"punch", {"punch", "box", "jab", "oiduki", "oizuki"}},
      {"jump", {"jump", "hop", "leap"}},
      {"run", {"run", "jog", "sprint"}},
      {"walk", {"walk"}},
      {"sit", {"sit", "squat"}},
      {"golf", {"golf", "swing"}},
      {"throw", {"throw", "pitch", "toss"}},
  };
  return r;
}

bool starts_a_word(const std::string& text, std::string_view word) {
  for (size_t at = text.find(word); at != std::string::npos; at = text.find(word, at + 1))
    if (at == 0 || !std::isalpha(static_cast<unsigned char>(text[at - 1]))) return true;
  return false;
}

float horizontal(const glm::vec3& a, const glm::vec3& b) { return glm::length(glm::vec2(a.x - b.x, a.z - b.z)); }

// The per-frame measure of label `name`, larger = more characteristic.
float measure(const std::string& name, const core::JointPositions& p) {
  using namespace core;
  const float lower_foot = std::min(p[kLeftFoot].y, p[kRightFoot].y);
  if (name == "kick") return std::max(p[kLeftFoot].y, p[kRightFoot].y) - lower_foot;
  if (name == "jump") return p[kPelvis].y;
  if (name == "punch" || name == "throw")
    return std::max(horizontal(p[kLeftHand], p[kCollar]), horizontal(p[kRightHand], p[kCollar]));
  if (name == "walk" || name == "run") return horizontal(p[kLeftFoot], p[kRightFoot]);
  if (name == "sit") return -(p[kPelvis].y - lower_foot);
  if (name == "golf") return std::max(p[kLeftHand].y, p[kRightHand].y) - p[kCollar].y;
  return 0;
}

}  // namespace

const std::vector<std::string>& action_labels() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const Rule& r : rules()) n.push_back(r.label);
    return n;
  }();
  return names;
}

int action_label(std::string_view description) {
  std::string text(description);
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return std::tolower(c); });
  for (size_t i = 0; i < rules().size(); ++i)
    for (std::string_view k : rules()[i].keywords)
      if (starts_a_word(text, k)) return static_cast<int>(i);
  return -1;
}

std::vector<int> clip_action_labels(const core::MotionDb& motion) {
  std::vector<int> out;
  out.reserve(motion.clips.size());
  for (const core::ClipInfo& c : motion.clips) out.push_back(action_label(c.description));
  return out;
}

std::vector<int32_t> characteristic_frames(const core::MotionDb& motion, int32_t clip, int label) {
  const std::string& name = action_labels().at(static_cast<size_t>(label));
  if (name == "dance") return {};
  const core::ClipInfo& info = motion.clips[static_cast<size_t>(clip)];
  std::vector<float> m(static_cast<size_t>(info.frame_count));
  for (int32_t f = 0; f < info.frame_count; ++f)
    m[static_cast<size_t>(f)] = measure(name, motion.frame_joints(clip, f));
  const auto [lo_it, hi_it] = std::minmax_element(m.begin(), m.end());
  const float lo = *lo_it, hi = *hi_it, threshold = lo + static_cast<float>(kPeakShare) * (hi - lo);
  const int32_t w = std::max(1, static_cast<int32_t>(std::lround(kPeakWindow * info.fps)));
  std::vector<int32_t> out;
  for (int32_t f = 0; f < info.frame_count; ++f) {
    const float v = m[static_cast<size_t>(f)];
    if (v < threshold) continue;
    bool peak = true;
    // The first of equal neighbours is the peak, so a plateau counts once.
    for (int32_t g = std::max(0, f - w); g <= std::min(info.frame_count - 1, f + w) && peak; ++g)
      peak = m[static_cast<size_t>(g)] < v || (m[static_cast<size_t>(g)] == v && g >= f);
    if (peak) out.push_back(f);
  }
  return out;
}

}  // namespace s2m::engine
