#include "engine/sketch/query.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cfloat>
#include <cmath>
#include <fstream>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <tuple>

#include "core/error.h"
#include "core/json_text.h"
#include "engine/sketch/drawn_rotation.h"

namespace s2m::engine {

using core::InputError;
using core::kJoints;

namespace {

// Fraction of the way from the elbow (knee) to the hand (foot) where the hand dummy sits,
// and where an unbent limb stroke puts its elbow (knee): the standard skeleton's upper
// and lower limb segments are close to equal.
constexpr float kElbowAt = 0.5f;
constexpr float kDummyAt = 0.67f;

float length(const std::vector<glm::vec2>& p) {
  float l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += glm::distance(p[i - 1], p[i]);
  return l;
}

// The point `t` (0..1) of the way along the polyline by arc length.
glm::vec2 at_fraction(const std::vector<glm::vec2>& p, float t) {
  const float total = length(p);
  if (total <= 0) return p.front();
  float want = std::clamp(t, 0.0f, 1.0f) * total;
  for (size_t i = 1; i < p.size(); ++i) {
    const float seg = glm::distance(p[i - 1], p[i]);
    if (want <= seg && seg > 0) return p[i - 1] + (p[i] - p[i - 1]) * (want / seg);
    want -= seg;
  }
  return p.back();
}

std::vector<glm::vec2> resample(const std::vector<glm::vec2>& p, int n) {
  std::vector<glm::vec2> out(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) out[static_cast<size_t>(i)] = at_fraction(p, static_cast<float>(i) / (n - 1));
  return out;
}

// ---- Elbows and knees (fit_limb) ----

// 65 points evenly by arc length, 1/64 of the stroke apart; the break is one of those 10%
// to 90% of the way along (samples 6 to 58).
constexpr int kFitSamples = 65;
constexpr size_t kBreakFirst = 6, kBreakLast = 58;

float distance2_to_segment(const glm::vec2& p, const glm::vec2& a, const glm::vec2& b) {
  const glm::vec2 ab = b - a;
  const float l2 = glm::dot(ab, ab);
  const float t = l2 > 0 ? std::clamp(glm::dot(p - a, ab) / l2, 0.0f, 1.0f) : 0.0f;
  const glm::vec2 d = p - (a + t * ab);
  return glm::dot(d, d);
}

// Sum of squared distances of r[first, last) to the segment a-b.
float segment_cost(const std::vector<glm::vec2>& r, size_t first, size_t last, const glm::vec2& a, const glm::vec2& b) {
  float c = 0;
  for (size_t i = first; i < last; ++i) c += distance2_to_segment(r[i], a, b);
  return c;
}

// The polyline r's first point, r[k], its last point as two segments: r[0..k] measured
// against the first, the rest against the second.
float two_segment_cost(const std::vector<glm::vec2>& r, size_t k) {
  return segment_cost(r, 0, k + 1, r.front(), r[k]) + segment_cost(r, k + 1, r.size(), r[k], r.back());
}

// ---- Strokes and parts ----

float min_distance(const glm::vec2& q, const std::vector<glm::vec2>& p) {
  float d = INFINITY;
  for (const glm::vec2& x : p) d = std::min(d, glm::distance(q, x));
  return d;
}

// A closed stroke: its ends within a quarter of its length of each other.
bool is_closed(const std::vector<glm::vec2>& p) {
  const float len = length(p);
  return len > 0 && glm::distance(p.front(), p.back()) < 0.25f * len && p.size() >= 4;
}

// A head outline: closed, and about as wide as it is long (its points' principal axes
// within 2:1; a limb folded back on itself is closed but long and thin, 3:1 typically).
// Measured on 1,000 circles drawn with 1%-of-canvas wobble: at most 1.9:1.
constexpr float kMaxLoopAspect = 2.0f;
bool is_loop(const std::vector<glm::vec2>& p) {
  if (!is_closed(p)) return false;
  const std::vector<glm::vec2> r = resample(p, 32);
  glm::vec2 c(0.0f);
  for (const glm::vec2& x : r) c += x;
  c /= static_cast<float>(r.size());
  float xx = 0, xy = 0, yy = 0;  // covariance of the points
  for (const glm::vec2& x : r) {
    const glm::vec2 d = x - c;
    xx += d.x * d.x, xy += d.x * d.y, yy += d.y * d.y;
  }
  // Its eigenvalues are mean +- spread, the squares of the principal axes (up to a factor).
  const float mean = 0.5f * (xx + yy), spread = std::sqrt(std::max(0.0f, mean * mean - (xx * yy - xy * xy)));
  return mean + spread <= kMaxLoopAspect * kMaxLoopAspect * (mean - spread);
}

// How far `s` is from the point `end` it would attach to: its nearer end, or any of its
// points when it is a loop (a head outline touches the collar anywhere along its rim).
float attach_distance(const std::vector<glm::vec2>& s, const glm::vec2& end) {
  if (is_loop(s)) return min_distance(end, s);
  return std::min(glm::distance(s.front(), end), glm::distance(s.back(), end));
}

// Orients a leg stroke to start at its hip: the end nearer the pelvis (a foot is never
// nearer it than its hip; arms: orient_arms).
std::vector<glm::vec2> from_attachment(const std::vector<glm::vec2>& p, const glm::vec2& attach, float near) {
  const float d0 = glm::distance(p.front(), attach), d1 = glm::distance(p.back(), attach);
  // Both ends near the pelvis (a foot tucked under it): the stroke was drawn outward from the hip.
  if (d0 < near && d1 < near) return p;
  if (d1 < d0) return std::vector<glm::vec2>(p.rbegin(), p.rend());
  return p;
}

// The arm strokes, each oriented to start at its shoulder. A hand folded onto the chest
// can lie nearer the collar than its own shoulder, so the nearer end alone (how legs are
// read, from_attachment) took 6.4% of the arms of eval's stroke model backwards, shoulder
// for hand. Two arms are oriented together instead: of their four orientations, the one
// with the least
//     kShoulderSymmetry |sL + sR - 2 collar| + |sL - collar| + |sR - collar|
//       + kDrawnOutward * spine length * (strokes reversed)
// is kept, s the shoulder ends: the shoulders lie either side of the collar (their
// midpoint on it), each near it, and people draw a limb outward from the body more often
// than not. One arm: the same without the symmetry term. Chosen on 4,000 arms of eval's
// stroke model (seed 3, random and characteristic poses, wobble 1%, proportions 20% off,
// a fifth drawn inward): oriented right 93.6% before, 97.2% now (symmetry alone 96.3%;
// weights 1-4 and 0.2-0.7 all give 96.7-97.7%).
constexpr float kShoulderSymmetry = 2.0f;
constexpr float kDrawnOutward = 0.3f;

std::array<std::vector<glm::vec2>, 2> orient_arms(const Stroke* left, const Stroke* right, const glm::vec2& collar,
                                                  float spine_len) {
  const Stroke* arms[2] = {left, right};
  float best = FLT_MAX;
  int best_flip[2] = {0, 0};
  for (int fl = 0; fl < 2; ++fl)
    for (int fr = 0; fr < 2; ++fr) {
      if ((fl && !left) || (fr && !right)) continue;
      const int flip[2] = {fl, fr};
      float cost = 0;
      glm::vec2 sum(0.0f);
      for (int a = 0; a < 2; ++a) {
        if (!arms[a]) continue;
        const glm::vec2 shoulder = flip[a] ? arms[a]->canvas_points.back() : arms[a]->canvas_points.front();
        cost += glm::distance(shoulder, collar) + kDrawnOutward * spine_len * static_cast<float>(flip[a]);
        sum += shoulder - collar;
      }
      if (left && right) cost += kShoulderSymmetry * glm::length(sum);
      if (cost < best) {
        best = cost;
        best_flip[0] = fl;
        best_flip[1] = fr;
      }
    }
  std::array<std::vector<glm::vec2>, 2> out;
  for (int a = 0; a < 2; ++a) {
    if (!arms[a]) continue;
    out[a] = arms[a]->canvas_points;
    if (best_flip[a]) std::reverse(out[a].begin(), out[a].end());
  }
  return out;
}

void put(Sketch2D& s, int joint, const glm::vec2& canvas) {
  s.joints[joint] = glm::vec2(canvas.x, -canvas.y);  // y up
  s.present[joint] = true;
}

std::string part_name(Part p) { return to_string(p); }

}  // namespace

glm::vec2 point_along(const std::vector<glm::vec2>& p, float t) { return at_fraction(p, t); }

const char* to_string(Part p) {
  switch (p) {
    case Part::kSpine: return "spine";
    case Part::kHead: return "head";
    case Part::kLeftArm: return "left_arm";
    case Part::kRightArm: return "right_arm";
    case Part::kLeftLeg: return "left_leg";
    case Part::kRightLeg: return "right_leg";
  }
  return "?";
}

const char* to_string(CurveKind k) { return k == CurveKind::kRotation ? "rotation" : "trajectory"; }

int nearest_joint(const Sketch2D& sketch, const glm::vec2& point) {
  int best = -1;
  float best_d = INFINITY;
  for (int j = 0; j < kJoints; ++j) {
    if (!sketch.present[j] || j == core::kLeftHandDummy || j == core::kRightHandDummy) continue;
    const float d = glm::distance(sketch.joints[j], point);
    if (d < best_d) best_d = d, best = j;
  }
  return best;
}

std::optional<Part> parse_part(const std::string& name) {
  if (name == "spine") return Part::kSpine;
  if (name == "head") return Part::kHead;
  if (name == "left_arm") return Part::kLeftArm;
  if (name == "right_arm") return Part::kRightArm;
  if (name == "left_leg") return Part::kLeftLeg;
  if (name == "right_leg") return Part::kRightLeg;
  return std::nullopt;
}

LimbFit fit_limb(const std::vector<glm::vec2>& limb) {
  const float len = length(limb);
  if (len <= 0) return {limb.front(), kElbowAt, false};
  const std::vector<glm::vec2> r = resample(limb, kFitSamples);
  size_t k = kBreakFirst;
  float two = INFINITY;
  for (size_t i = kBreakFirst; i <= kBreakLast; ++i) {
    const float c = two_segment_cost(r, i);
    if (c < two) two = c, k = i;
  }
  const float n = static_cast<float>(r.size());
  const float gain = std::sqrt(segment_cost(r, 0, r.size(), r.front(), r.back()) / n) - std::sqrt(two / n);
  if (gain < kMinBendGain * len) return {at_fraction(limb, kElbowAt), kElbowAt, false};
  return {r[k], static_cast<float>(k) / (kFitSamples - 1), true};
}

bool collar_is_front(const std::vector<glm::vec2>& spine, const Stroke* head, const std::vector<const Stroke*>& arms,
                     const std::vector<const Stroke*>& legs) {
  if (head)
    return attach_distance(head->canvas_points, spine.front()) < attach_distance(head->canvas_points, spine.back());
  // Sums of attachment distances with the collar at the first point, and at the last.
  float front = 0, back = 0;
  for (const Stroke* a : arms)
    front += attach_distance(a->canvas_points, spine.front()), back += attach_distance(a->canvas_points, spine.back());
  for (const Stroke* l : legs)
    front += attach_distance(l->canvas_points, spine.back()), back += attach_distance(l->canvas_points, spine.front());
  if (front != back) return front < back;
  return spine.front().y < spine.back().y;  // canvas y grows down
}

Sketch2D extract_skeleton(const std::vector<Stroke>& strokes, const std::string& where) {
  const Stroke* part[6] = {};
  for (const Stroke& s : strokes) {
    const int i = static_cast<int>(s.part);
    if (part[i]) throw InputError(where, "two " + part_name(s.part) + " strokes");
    part[i] = &s;
  }
  if (!part[0])
    throw InputError(where, "needs a spine stroke (the stroke the others attach to, or \"part\": \"spine\")");
  std::vector<glm::vec2> spine = part[0]->canvas_points;
  const float spine_len = length(spine);
  if (spine_len <= 0) throw InputError(where, "the spine stroke has zero length");
  std::vector<const Stroke*> arms, legs;
  for (const Stroke* a : {part[2], part[3]})
    if (a) arms.push_back(a);
  for (const Stroke* l : {part[4], part[5]})
    if (l) legs.push_back(l);
  if (collar_is_front(spine, part[1], arms, legs)) std::reverse(spine.begin(), spine.end());
  Sketch2D s;
  put(s, core::kPelvis, at_fraction(spine, 0.0f));
  put(s, core::kLowerSpine, at_fraction(spine, 1.0f / 3));
  put(s, core::kUpperSpine, at_fraction(spine, 2.0f / 3));
  put(s, core::kCollar, at_fraction(spine, 1.0f));
  const glm::vec2 collar = spine.back(), pelvis = spine.front();
  const float near = 0.25f * spine_len;

  if (part[1]) {
    const std::vector<glm::vec2>& h = part[1]->canvas_points;
    if (is_closed(h)) {
      // A closed stroke is the head's outline: its centre is the head.
      glm::vec2 c(0.0f);
      const std::vector<glm::vec2> r = resample(h, 32);
      for (const glm::vec2& x : r) c += x;
      c /= static_cast<float>(r.size());
      float radius = 0;
      for (const glm::vec2& x : r) radius += glm::distance(x, c);
      radius /= static_cast<float>(r.size());
      const glm::vec2 dir = glm::distance(collar, c) > 0 ? glm::normalize(collar - c) : glm::vec2(0, 1);
      const glm::vec2 chin = c + dir * radius;
      put(s, core::kLowerNeck, 0.5f * (collar + chin));
      put(s, core::kUpperNeck, chin);
      put(s, core::kHead, c);
    } else {
      std::vector<glm::vec2> line = h;
      if (glm::distance(line.back(), collar) < glm::distance(line.front(), collar))
        std::reverse(line.begin(), line.end());
      // Neck and head share the line from the collar to the end of the stroke.
      std::vector<glm::vec2> neck = {collar};
      neck.insert(neck.end(), line.begin(), line.end());
      put(s, core::kLowerNeck, at_fraction(neck, 1.0f / 3));
      put(s, core::kUpperNeck, at_fraction(neck, 2.0f / 3));
      put(s, core::kHead, line.back());
    }
  }

  struct Limb {
    int index;
    int root, mid, dummy, end;
  };
  const Limb limbs[] = {
      {2, core::kLeftShoulder, core::kLeftElbow, core::kLeftHandDummy, core::kLeftHand},
      {3, core::kRightShoulder, core::kRightElbow, core::kRightHandDummy, core::kRightHand},
      {4, core::kLeftHip, core::kLeftKnee, -1, core::kLeftFoot},
      {5, core::kRightHip, core::kRightKnee, -1, core::kRightFoot},
  };
  const std::array<std::vector<glm::vec2>, 2> arm_points = orient_arms(part[2], part[3], collar, spine_len);
  for (const Limb& l : limbs) {
    if (!part[l.index]) continue;
    const std::vector<glm::vec2> p = l.index < 4 ? arm_points[static_cast<size_t>(l.index - 2)]
                                                 : from_attachment(part[l.index]->canvas_points, pelvis, near);
    if (length(p) <= 0) throw InputError(where, "the " + part_name(part[l.index]->part) + " stroke has zero length");
    const LimbFit fit = fit_limb(p);
    put(s, l.root, p.front());
    put(s, l.mid, fit.joint);
    if (l.dummy >= 0) put(s, l.dummy, at_fraction(p, fit.at + kDummyAt * (1 - fit.at)));
    put(s, l.end, p.back());
  }
  return s;
}

namespace {

// A part before left and right are told apart.
enum class Kind { kSpine, kHead, kArm, kLeg };

Kind kind_of(Part p) {
  switch (p) {
    case Part::kSpine: return Kind::kSpine;
    case Part::kHead: return Kind::kHead;
    case Part::kLeftArm:
    case Part::kRightArm: return Kind::kArm;
    case Part::kLeftLeg:
    case Part::kRightLeg: return Kind::kLeg;
  }
  return Kind::kSpine;
}

std::string stroke_name(size_t i) { return "strokes[" + std::to_string(i) + "]"; }

// "strokes[2], strokes[3] and strokes[5]"
std::string stroke_list(const std::vector<size_t>& ix) {
  std::string out;
  for (size_t n = 0; n < ix.size(); ++n)
    out += (n == 0 ? "" : n + 1 == ix.size() ? " and " : ", ") + stroke_name(ix[n]);
  return out;
}

std::string canvas_units(float d) { return std::to_string(static_cast<int>(std::lround(d))); }

// A stroke's end "on" the spine: within this share of the spine's length of it, and more
// than kInside of its length from either of its ends.
constexpr float kOnSpine = 0.05f;
constexpr float kInside = 0.15f;

// The readings of a figure (read_parts steps 2 to 5) are ranked by a cost in canvas
// units: the sum of every part's attachment distance (attach: from where the stroke
// starts to the collar or the pelvis), plus three terms that tell apart readings that
// attach alike. Of 3,000 figures of eval's stroke model on ../shared/mocap/cmu (random
// poses and cameras, random drawing order, unnamed; proportions 20% off), every stroke's
// kind read right: attachment alone 90.0%; with the head's shape 96.9%; with both terms
// 97.6% (the symmetry term alone: 91.2%; kUpsideDown 0.05 and no kInside in these).
// - kHeadShape spine lengths per unit of an open head's unlikeness (unlike_a_head): the
//   short line that carries the spine on is the head, and a figure is not read upside
//   down with a leg for its head and the head for a leg.
// - kSymmetry times the distance from the collar (pelvis) to the midpoint of where the two
//   arms (legs) start: shoulders and hips lie either side of the spine's end, which tells
//   the spine from an arm that hangs beside it.
// - kUpsideDown spine lengths for the collar below the pelvis on the canvas: a headless
//   figure turned over otherwise attaches alike. A whole spine length: of eval's stroke
//   figures on paper, whose small heads the image may lose, 27.5% were under 20 degrees
//   with it against 25.5% with 0.05 (200 drawings); the strokes above read the same
//   within 2 of 3,000. Legs longer than arms as a further term was tried and not kept
//   (within that noise).
constexpr float kHeadShape = 1.0f;
constexpr float kSymmetry = 1.0f;
constexpr float kUpsideDown = 1.0f;

// A stroke placed away from the end it starts at, which had no room for it, cannot be
// placed (a third leg at the pelvis is not an arm): when it starts within kAtEnd spine
// lengths of the full end, more than kCrowded times as far from the end it was given,
// and the same end of it is nearest both (it points away from the spine, as a leg from
// the pelvis; an arm whose hand reaches the pelvis spans the two). Of the 3,000 figures
// above, none more is refused so (2 are, by the reach; 98.1% read right since the rule
// of kInside, 97.5% before it).
constexpr float kAtEnd = 0.1f;
constexpr float kCrowded = 8.0f;

// The point of the polyline sp nearest q: its distance from q, and how far along sp.
struct SpinePoint {
  float distance = INFINITY, along = 0;
};
SpinePoint nearest_on(const std::vector<glm::vec2>& sp, const glm::vec2& q) {
  SpinePoint best;
  float walked = 0;
  for (size_t k = 1; k < sp.size(); ++k) {
    const glm::vec2 e = sp[k] - sp[k - 1];
    const float len2 = glm::dot(e, e), len = std::sqrt(len2);
    const float t = len2 > 0 ? std::clamp(glm::dot(q - sp[k - 1], e) / len2, 0.0f, 1.0f) : 0.0f;
    const float d = glm::distance(q, sp[k - 1] + t * e);
    if (d < best.distance) best = {d, walked + t * len};
    walked += len;
  }
  return best;
}

// Reads the parts of one figure's strokes: read_parts (query.h), one step per method.
class PartReader {
 public:
  PartReader(std::vector<Stroke>& strokes, const std::vector<StrokeName>& names, const std::string& where, float attach)
      : strokes_(strokes), names_(names), where_(where), attach_(attach), kind_(strokes.size()) {}

  void read() {
    take_named();
    find_head_loop();
    choose_reading();
    assign_sides();
  }

 private:
  // A candidate reading: which stroke is the spine, which of its ends the collar, and for
  // every other stroke not yet known the end it attaches to.
  struct Reading {
    size_t spine = 0;
    bool front = true;           // the collar is the spine's first point
    std::vector<int8_t> at;      // [stroke]: 0 collar, 1 pelvis, -1 known or the spine
    std::optional<size_t> head;  // an open head among the strokes at the collar
    float cost = INFINITY;
  };

  [[noreturn]] void fail(size_t i, const std::string& why) const {
    throw InputError(where_ + "." + stroke_name(i), why);
  }
  bool known(size_t i) const { return kind_[i].has_value(); }
  int count(Kind k) const { return static_cast<int>(std::count(kind_.begin(), kind_.end(), k)); }
  std::optional<size_t> first_of(Kind k) const {
    for (size_t i = 0; i < kind_.size(); ++i)
      if (kind_[i] == k) return i;
    return std::nullopt;
  }

  // The parts the query named, each used once, and at most six strokes.
  void take_named() {
    for (size_t i = 0; i < strokes_.size(); ++i) {
      const StrokeName& n = names_[i];
      if (n.named == Named::kNothing) continue;
      const Kind k = n.named == Named::kArm ? Kind::kArm : n.named == Named::kLeg ? Kind::kLeg : kind_of(n.part);
      if ((k == Kind::kArm || k == Kind::kLeg) && count(k) >= 2)
        fail(i, std::string("a third ") + (k == Kind::kArm ? "arm" : "leg") + " stroke");
      for (size_t j = 0; j < i && n.named == Named::kPart; ++j) {
        if (names_[j].named != Named::kPart || names_[j].part != n.part) continue;
        const std::string p = part_name(n.part);
        fail(i, "a second " + p + " stroke (" + stroke_name(j) + " is the " + p + ")");
      }
      kind_[i] = k;
    }
    if (strokes_.size() > 6) fail(6, "a seventh stroke: a figure has six (spine, head, two arms, two legs)");
  }

  // Step 1: the one loop is the head.
  void find_head_loop() {
    for (size_t i = 0; i < strokes_.size(); ++i) {
      loop_.push_back(is_loop(strokes_[i].canvas_points));
      if (known(i) || !loop_[i]) continue;
      if (auto h = first_of(Kind::kHead)) {
        const bool named = names_[*h].named != Named::kNothing;
        fail(i, std::string(named ? "a closed loop, but " : "a second closed loop, and ") + stroke_name(*h) +
                    " is the head: only the head is drawn closed");
      }
      kind_[i] = Kind::kHead;
    }
  }

  // Where stroke x attaches to the end of the spine `sp` (its first point when `back` is
  // false): its end nearer that point, a loop's nearest point; a stroke with one end on
  // the spine, away from its ends (kInside), and the other well off it leaves the spine
  // at that end, which alone counts (an arm drawn from high on the spine whose hand hangs
  // near the pelvis; not hands that meet at the pelvis).
  glm::vec2 root(size_t x, const std::vector<glm::vec2>& sp, bool back) const {
    const std::vector<glm::vec2>& p = strokes_[x].canvas_points;
    const glm::vec2& end = back ? sp.back() : sp.front();
    if (loop_[x])
      return *std::min_element(p.begin(), p.end(), [&](const glm::vec2& a, const glm::vec2& b) {
        return glm::distance(a, end) < glm::distance(b, end);
      });
    const float len = length(sp), on = kOnSpine * len;
    const SpinePoint a = nearest_on(sp, p.front()), b = nearest_on(sp, p.back());
    const auto inside = [&](const SpinePoint& q) { return q.along > kInside * len && q.along < (1 - kInside) * len; };
    if (a.distance <= on && b.distance > 2 * on && inside(a)) return p.front();
    if (b.distance <= on && a.distance > 2 * on && inside(b)) return p.back();
    return glm::distance(p.front(), end) <= glm::distance(p.back(), end) ? p.front() : p.back();
  }
  // How far that is from the end.
  float attach(size_t x, const std::vector<glm::vec2>& sp, bool back) const {
    return glm::distance(root(x, sp, back), back ? sp.back() : sp.front());
  }

  // How unlike an open head stroke i is, at the collar end of the spine `sp` (the first
  // point when `front`): its length in spine lengths plus twice one less the cosine of
  // its turn away from the spine's direction (a head is short and carries the spine on).
  float unlike_a_head(size_t i, const std::vector<glm::vec2>& sp, bool front) const {
    const std::vector<glm::vec2>& p = strokes_[i].canvas_points;
    const glm::vec2 collar = front ? sp.front() : sp.back();
    const glm::vec2 along = collar - at_fraction(sp, front ? 1.0f / 3 : 2.0f / 3);  // upper spine to collar
    const bool starts_here = glm::distance(p.front(), collar) <= glm::distance(p.back(), collar);
    const glm::vec2 out = starts_here ? p.back() - p.front() : p.front() - p.back();
    const float turn_cos =
        glm::length(along) > 0 && glm::length(out) > 0 ? glm::dot(glm::normalize(along), glm::normalize(out)) : 0;
    return length(p) / length(sp) + 2 * (1 - turn_cos);
  }

  // Steps 2 to 5: every reading of the strokes not yet known (each candidate spine, either
  // end its collar, every other stroke at the collar or the pelvis within the free parts)
  // is ranked by how closely its parts attach (kHeadShape above); the best is kept unless
  // refuse_far_parts refuses it. At most 6 spines x 2 ends x 32 placements.
  void choose_reading() {
    std::optional<size_t> named_spine = first_of(Kind::kSpine);
    std::vector<size_t> candidates;
    for (size_t c = 0; c < strokes_.size(); ++c)
      if (named_spine ? c == *named_spine : !known(c)) candidates.push_back(c);
    if (candidates.empty())
      throw InputError(where_, "needs a spine stroke (the stroke the others attach to, or \"part\": \"spine\")");
    const int free_arms = 2 - count(Kind::kArm), free_legs = 2 - count(Kind::kLeg);
    const std::optional<size_t> head = first_of(Kind::kHead);  // named, or the loop
    const bool head_free = !head;
    Reading best;
    for (size_t c : candidates) {
      const std::vector<glm::vec2>& sp = strokes_[c].canvas_points;
      if (!(length(sp) > 0)) {
        if (named_spine || candidates.size() == 1) fail(c, "the spine stroke has zero length: every point is the same");
        continue;
      }
      std::vector<size_t> open;  // the strokes this reading places
      for (size_t x = 0; x < strokes_.size(); ++x)
        if (x != c && !known(x)) open.push_back(x);
      for (const bool front : {true, false}) {
        // A known head (named, or the loop) is at the collar: the spine's end nearer it.
        if (head && (attach(*head, sp, !front) > attach(*head, sp, front))) continue;
        // The known parts' distances, the same for every placement of the open strokes.
        float fixed = 0;
        for (size_t x = 0; x < strokes_.size(); ++x) {
          if (!known(x) || x == c) continue;
          const bool at_pelvis = *kind_[x] == Kind::kLeg;
          if (*kind_[x] != Kind::kSpine) fixed += attach(x, sp, at_pelvis == front);
        }
        // Nothing else to tell the ends apart: the collar above the pelvis on the canvas.
        const glm::vec2 collar = front ? sp.front() : sp.back(), pelvis = front ? sp.back() : sp.front();
        if (collar.y > pelvis.y) fixed += kUpsideDown * length(sp);
        for (unsigned mask = 0; mask < (1u << open.size()); ++mask) {
          Reading r{c, front, std::vector<int8_t>(strokes_.size(), -1), std::nullopt, fixed};
          std::vector<size_t> at_collar;
          for (size_t k = 0; k < open.size(); ++k) {
            const bool at_pelvis = mask >> k & 1;
            r.at[open[k]] = at_pelvis ? 1 : 0;
            if (!at_pelvis) at_collar.push_back(open[k]);
            r.cost += attach(open[k], sp, at_pelvis == front);
          }
          const int at_pelvis = static_cast<int>(open.size() - at_collar.size());
          const int collar_room = free_arms + (head_free ? 1 : 0);
          if (at_pelvis > free_legs || static_cast<int>(at_collar.size()) > collar_room) continue;
          if (head_free && static_cast<int>(at_collar.size()) == free_arms + 1) {
            // One stroke more than the arms: the most head-like is the head.
            r.head = *std::min_element(at_collar.begin(), at_collar.end(), [&](size_t a, size_t b) {
              return unlike_a_head(a, sp, front) < unlike_a_head(b, sp, front);
            });
            r.cost += kHeadShape * unlike_a_head(*r.head, sp, front) * length(sp);
          }
          // Two arms start either side of the collar, two legs either side of the pelvis.
          std::vector<glm::vec2> roots[2];
          for (size_t x = 0; x < strokes_.size(); ++x) {
            if (x == c || r.head == x) continue;
            const Kind k = known(x) ? *kind_[x] : r.at[x] == 0 ? Kind::kArm : Kind::kLeg;
            if (k == Kind::kArm || k == Kind::kLeg)
              roots[k == Kind::kLeg].push_back(root(x, sp, (k == Kind::kLeg) == front));
          }
          for (int e = 0; e < 2; ++e)
            if (roots[e].size() == 2)
              r.cost += kSymmetry * glm::distance(e ? pelvis : collar, 0.5f * (roots[e][0] + roots[e][1]));
          if (best.at.empty() || r.cost < best.cost) best = std::move(r);  // ties keep the earlier
        }
      }
    }
    if (best.at.empty()) fail(candidates.front(), "the spine stroke has zero length: every point is the same");
    refuse_far_parts(best);
    kind_[best.spine] = Kind::kSpine;
    for (size_t x = 0; x < strokes_.size(); ++x) {
      if (best.at[x] < 0) continue;
      kind_[x] = best.head == x ? Kind::kHead : best.at[x] == 0 ? Kind::kArm : Kind::kLeg;
    }
  }

  // A part of the best reading farther than attach_ times the figure's reach (the spine's
  // length, or half the longest open stroke when more) from where it attaches cannot be
  // placed; when it starts at the other end (kAtEnd), that end had no room for it.
  void refuse_far_parts(const Reading& r) const {
    const std::vector<glm::vec2>& sp = strokes_[r.spine].canvas_points;
    float longest = 0;
    for (size_t x = 0; x < strokes_.size(); ++x)
      if (!loop_[x]) longest = std::max(longest, length(strokes_[x].canvas_points));
    const float tol = attach_ * std::max(length(sp), 0.5f * longest);
    for (size_t x = 0; x < strokes_.size(); ++x) {
      const bool open = r.at[x] >= 0,
                 loop_head = !open && kind_[x] == Kind::kHead && loop_[x] && names_[x].named == Named::kNothing;
      if (!open && !loop_head) continue;
      const bool at_pelvis = open && r.at[x] == 1;
      const float here = attach(x, sp, at_pelvis == r.front), there = attach(x, sp, at_pelvis != r.front);
      // Placed away from the end it starts at, because that end is full.
      const int placed_there = static_cast<int>(std::count(r.at.begin(), r.at.end(), at_pelvis ? 0 : 1));
      const int room_there =
          at_pelvis ? 2 - count(Kind::kArm) + (first_of(Kind::kHead) ? 0 : 1) : 2 - count(Kind::kLeg);
      // Only a stroke whose one end is nearest both ends of the spine, pointing away from
      // both (a leg from the pelvis), not one that spans the two (hands at the pelvis).
      const bool one_end = root(x, sp, at_pelvis == r.front) == root(x, sp, at_pelvis != r.front);
      const bool crowded =
          open && one_end && placed_there >= room_there && there <= kAtEnd * length(sp) && here > kCrowded * there;
      if (open && (crowded || (here > tol && there <= tol))) {
        std::vector<size_t> near_there;  // the open strokes nearer that end
        for (size_t y = 0; y < strokes_.size(); ++y)
          if (r.at[y] >= 0 && attach(y, sp, at_pelvis != r.front) < attach(y, sp, at_pelvis == r.front))
            near_there.push_back(y);
        const bool collar = at_pelvis;  // the end it is near
        const int free = collar ? 2 - count(Kind::kArm) : 2 - count(Kind::kLeg);
        too_many(near_there, r.spine, collar ? "collar" : "pelvis",
                 room(static_cast<size_t>(free), collar ? "arm" : "leg") +
                     (collar && !first_of(Kind::kHead) ? " and the head" : ""));
      }
      if (here <= tol) continue;
      fail(x, "cannot be placed: it comes no nearer than " + canvas_units(std::min(here, there)) +
                  " canvas units to the ends of the spine (" + stroke_name(r.spine) + "), and a part attaches within " +
                  canvas_units(tol) + " of the collar or the pelvis");
    }
  }

  static std::string room(size_t n, const std::string& part) {
    return n == 0 ? "no more " + part + "s" : std::to_string(n) + " more " + part + (n == 1 ? "" : "s");
  }

  // The last drawn of `here` is refused: more strokes start at that end than it has room for.
  [[noreturn]] void too_many(const std::vector<size_t>& here, size_t spine, const std::string& end,
                             const std::string& room) const {
    const std::string who = here.size() == 1 ? "it starts" : stroke_list(here) + " start";
    fail(here.back(), "cannot be placed: " + who + " at the " + end + " end of the spine (" + stroke_name(spine) +
                          "), which has room for " + room);
  }

  // Step 6: named parts stay; other arms and legs take the free sides in drawing order, left first.
  void assign_sides() {
    bool taken[6] = {};
    for (size_t i = 0; i < strokes_.size(); ++i)
      if (names_[i].named == Named::kPart) taken[static_cast<int>(names_[i].part)] = true;
    for (size_t i = 0; i < strokes_.size(); ++i) {
      Stroke& s = strokes_[i];
      s.part_given = names_[i].named != Named::kNothing;
      if (names_[i].named == Named::kPart) {
        s.part = names_[i].part;
        continue;
      }
      switch (*kind_[i]) {
        case Kind::kSpine: s.part = Part::kSpine; break;
        case Kind::kHead: s.part = Part::kHead; break;
        case Kind::kArm: s.part = taken[static_cast<int>(Part::kLeftArm)] ? Part::kRightArm : Part::kLeftArm; break;
        case Kind::kLeg: s.part = taken[static_cast<int>(Part::kLeftLeg)] ? Part::kRightLeg : Part::kLeftLeg; break;
      }
      taken[static_cast<int>(s.part)] = true;
    }
  }

  std::vector<Stroke>& strokes_;
  const std::vector<StrokeName>& names_;
  const std::string& where_;
  const float attach_;
  std::vector<std::optional<Kind>> kind_;  // per stroke, once known
  std::vector<bool> loop_;                 // per stroke: drawn as a loop (is_loop)
};

}  // namespace

void read_parts(std::vector<Stroke>& strokes, const std::vector<StrokeName>& names, const std::string& where,
                float attach) {
  assert(names.size() == strokes.size());
  PartReader(strokes, names, where, attach).read();
}

namespace {

glm::vec2 parse_point(const nlohmann::json& v, const std::string& where) {
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
    throw InputError(where, "must be a point [x, y] of two numbers, found " + v.dump());
  // Read as doubles: a number beyond a float's range would not convert.
  const double x = v[0].get<double>(), y = v[1].get<double>();
  if (!std::isfinite(x) || !std::isfinite(y)) throw InputError(where, "is not a finite point: " + v.dump());
  if (!(std::abs(x) <= FLT_MAX && std::abs(y) <= FLT_MAX))
    throw InputError(where, "a coordinate does not fit a float (at most about 3.4e38): " + v.dump());
  // A drawing's canvas is some thousands of units across; far beyond it, squared distances
  // overflow a float and the geometry below turns to NaN.
  if (!(std::abs(x) <= 1e6 && std::abs(y) <= 1e6))
    throw InputError(where, "a coordinate lies more than 1e6 units from the canvas's origin: " + v.dump());
  return glm::vec2(static_cast<float>(x), static_cast<float>(y));
}

StrokeName parse_stroke_name(const nlohmann::json& v, const std::string& where) {
  if (!v.is_string()) throw InputError(where, "\"part\" must be a string");
  const std::string name = v.get<std::string>();
  if (name == "arm") return {Named::kArm};
  if (name == "leg") return {Named::kLeg};
  if (auto p = parse_part(name)) return {Named::kPart, *p};
  throw InputError(where, "unknown part \"" + name +
                              "\" (expected spine, head, arm, left_arm, right_arm, leg, left_leg or right_leg)");
}

// A ground line: [[x, y], [x, y]], canvas units, y down; stored y up, as the sketch.
GroundLine parse_ground(const nlohmann::json& v, const std::string& where) {
  if (!v.is_array() || v.size() != 2)
    throw InputError(where, "must be a line of two points [[x, y], [x, y]], found " + v.dump());
  const glm::vec2 a = parse_point(v[0], where + "[0]"), b = parse_point(v[1], where + "[1]");
  const glm::vec2 d = b - a;
  if (!(std::abs(d.x) > std::abs(d.y)))
    throw InputError(
        where, "must run closer to horizontal than to vertical (it is drawn where the feet stand), found " + v.dump());
  return {glm::vec2(a.x, -a.y), glm::vec2(b.x, -b.y)};
}

std::vector<Curve> parse_curves(const nlohmann::json& cj, const Query& q, const std::string& file) {
  if (!cj.is_array()) throw InputError(file, "\"curves\" must be an array of curves");
  std::vector<Curve> curves;
  for (size_t i = 0; i < cj.size(); ++i) {
    const std::string where = file + ": curves[" + std::to_string(i) + "]";
    const auto& c = cj[i];
    if (!c.is_object() || !c.contains("points")) throw InputError(where, "must be an object with \"points\"");
    Curve curve;
    if (c.contains("kind")) {
      const std::string kind = c["kind"].is_string() ? c["kind"].get<std::string>() : c["kind"].dump();
      if (kind == "trajectory")
        curve.kind = CurveKind::kTrajectory;
      else if (kind == "rotation")
        curve.kind = CurveKind::kRotation;
      else
        throw InputError(where, "unknown \"kind\" " + kind + " (expected trajectory or rotation)");
    }
    if (c.contains("pose")) {
      const auto& p = c["pose"];
      if (!p.is_number_integer() || p.get<int64_t>() < 0 || p.get<int64_t>() >= static_cast<int64_t>(q.poses.size()))
        throw InputError(where, "\"pose\" must be the index of a key pose, 0 to " + std::to_string(q.poses.size() - 1) +
                                    ", found " + p.dump());
      curve.pose = p.get<int>();
    }
    const auto& pts = c["points"];
    if (!pts.is_array()) throw InputError(where, "\"points\" must be an array of [x, y]");
    for (size_t m = 0; m < pts.size(); ++m) {
      const glm::vec2 p = parse_point(pts[m], where + ".points[" + std::to_string(m) + "]");
      curve.points.push_back(glm::vec2(p.x, -p.y));  // y up, as the sketch
    }
    const size_t need = curve.kind == CurveKind::kRotation ? 3 : 2;
    if (curve.points.size() < need)
      throw InputError(where, std::string("a ") + to_string(curve.kind) + " curve needs at least " +
                                  std::to_string(need) + " points, has " + std::to_string(curve.points.size()));
    float len = 0;
    for (size_t m = 1; m < curve.points.size(); ++m) len += glm::distance(curve.points[m - 1], curve.points[m]);
    if (!(len > 0)) throw InputError(where, "has zero length: every point is the same");
    if (curve.kind == CurveKind::kRotation && !analyse_rotation_curve(curve.points).valid)
      throw InputError(where, "a rotation curve must be an arc, and these points lie on a line");
    if (c.contains("joint") && !c["joint"].is_null()) {
      const std::string name = c["joint"].is_string() ? c["joint"].get<std::string>() : c["joint"].dump();
      curve.joint = core::joint_from_name(name);
      if (curve.joint < 0 || curve.joint == core::kLeftHandDummy || curve.joint == core::kRightHandDummy)
        throw InputError(where, "unknown joint \"" + name + "\" (a standard joint such as right_hand or left_foot)");
    } else {
      curve.joint = nearest_joint(q.poses[static_cast<size_t>(curve.pose)].skeleton, curve.points.back());
      curve.joint_inferred = true;
      assert(curve.joint >= 0);  // every pose has at least a pelvis and a collar
    }
    curves.push_back(std::move(curve));
  }
  return curves;
}

}  // namespace

Query parse_query(const nlohmann::json& j, const std::string& file, float attach) {
  if (!j.is_object()) throw InputError(file, "a query must be a JSON object with \"poses\"");
  Query q;
  for (const char* key : {"width", "height"}) {
    if (!j.contains(key)) continue;
    if (!j[key].is_number() || !(j[key].get<double>() > 0))
      throw InputError(file, std::string("\"") + key + "\" must be a positive number");
    (key[0] == 'w' ? q.width : q.height) = j[key].get<double>();
  }
  if (!j.contains("poses") || !j["poses"].is_array() || j["poses"].empty())
    throw InputError(file, "needs \"poses\": a non-empty array of key poses");
  const auto& poses = j["poses"];
  for (size_t i = 0; i < poses.size(); ++i) {
    const std::string where = file + ": poses[" + std::to_string(i) + "]";
    const auto& pj = poses[i];
    if (!pj.is_object()) throw InputError(where, "must be an object with \"strokes\" or \"joints\"");
    KeyPose pose;
    if (pj.contains("time") && !pj["time"].is_null()) {
      if (!pj["time"].is_number() || !std::isfinite(pj["time"].get<double>()))
        throw InputError(where, "\"time\" must be a number of seconds");
      pose.time = pj["time"].get<double>();
    }
    const bool has_strokes = pj.contains("strokes"), has_joints = pj.contains("joints");
    if (has_strokes == has_joints)
      throw InputError(where, "needs either \"strokes\" or \"joints\", not both or neither");
    if (has_strokes) {
      const auto& sj = pj["strokes"];
      if (!sj.is_array() || sj.empty()) throw InputError(where, "\"strokes\" must be a non-empty array");
      std::vector<StrokeName> names;
      for (size_t k = 0; k < sj.size(); ++k) {
        const std::string sw = where + ".strokes[" + std::to_string(k) + "]";
        const auto& st = sj[k];
        if (!st.is_object() || !st.contains("points")) throw InputError(sw, "must be an object with \"points\"");
        names.push_back(st.contains("part") ? parse_stroke_name(st["part"], sw) : StrokeName{});
        Stroke stroke;
        const auto& pts = st["points"];
        if (!pts.is_array()) throw InputError(sw, "\"points\" must be an array of [x, y]");
        for (size_t m = 0; m < pts.size(); ++m)
          stroke.canvas_points.push_back(parse_point(pts[m], sw + ".points[" + std::to_string(m) + "]"));
        if (stroke.canvas_points.size() < 2)
          throw InputError(sw, "needs at least two points, has " + std::to_string(stroke.canvas_points.size()));
        pose.strokes.push_back(std::move(stroke));
      }
      read_parts(pose.strokes, names, where, attach);
      pose.skeleton = extract_skeleton(pose.strokes, where);
    } else {
      const auto& jj = pj["joints"];
      if (!jj.is_object()) throw InputError(where, "\"joints\" must be an object of name: [x, y]");
      for (auto it = jj.begin(); it != jj.end(); ++it) {
        const int joint = core::joint_from_name(it.key());
        if (joint < 0) throw InputError(where, "unknown joint \"" + it.key() + "\" in \"joints\"");
        put(pose.skeleton, joint, parse_point(it.value(), where + ".joints." + it.key()));
      }
      if (!pose.skeleton.present[core::kPelvis] || !pose.skeleton.present[core::kCollar])
        throw InputError(where, "\"joints\" needs at least \"pelvis\" and \"collar\"");
    }
    if (pj.contains("ground") && !pj["ground"].is_null()) pose.ground = parse_ground(pj["ground"], where + ".ground");
    if (pose.time) {
      for (size_t e = 0; e < q.poses.size(); ++e)
        if (q.poses[e].time && *q.poses[e].time > *pose.time)
          throw InputError(where, "\"time\" " + nlohmann::json(*pose.time).dump() + " is before poses[" +
                                      std::to_string(e) + "]'s " + nlohmann::json(*q.poses[e].time).dump() +
                                      ": key poses come in time order");
    }
    q.poses.push_back(std::move(pose));
  }
  if (j.contains("curves")) q.curves = parse_curves(j["curves"], q, file);
  return q;
}

Query read_query(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open the query file");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_query(core::parse_json(text, path), path);
}

}  // namespace s2m::engine
