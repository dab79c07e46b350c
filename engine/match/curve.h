#pragma once
// Curve matching (section 3.4.2 of the method): joint trajectories (3.4.2.1, Algorithm 4)
// and joint rotations (3.4.2.2) drawn beside a key pose, compared with the joints' real
// motion in the database.
//
// Trajectories. A curve, drawn or taken from the database, is encoded the same way:
//   1. resampled to kCurvePoints points evenly along its length (the drawing has no
//      timing, so neither may the candidate), which also makes the code blind to scale,
//      then smoothed by kSmoothPasses passes of (1 2 1) / 4 (the ends kept) against a
//      drawing's tremor;
//   2. aligned to its principal axes (PCA of those points): xi_x is the eigenvector of
//      the larger eigenvalue, xi_y = xi_x turned +90 degrees (a rotation, never a
//      mirror); xi_x's sign is the one that does not oppose a reference direction: for
//      the drawn curve its start-to-end direction, for a candidate the drawn curve's
//      xi_x (both live in the same screen frame, so a curve travelling the other way
//      keeps opposite codes: direction is preserved);
//   3. each of the kCurveSteps steps gets a 2-bit code, the signs of its first
//      derivative along xi_x (bit 0) and xi_y (bit 1), packed 16 steps to a 32-bit
//      word (step i in bits 2(i % 16) and 2(i % 16) + 1 of word i / 16). A step that
//      moves along an axis by less than kFlat of its length keeps the previous step's
//      sign on that axis (leading such steps take the first decided sign; a curve that
//      never decides takes 1), so noise on a flat stretch does not split sections;
//   4. sections are maximal runs of equal codes; within one, both coordinates are
//      monotonic. Each section's curvature is Equation 3.3, the mean second derivative
//      over its points, taken on the arc-length parametrisation so that a steep
//      section does not divide by dx ~ 0: the turns at the section's inner points
//      (leaving out the one next to either end) summed, divided by its steps and
//      multiplied by kCurveSteps (turn per unit of the curve's own length: 0 for a
//      line, pi along a half circle). The corners between sections are not counted:
//      the codes already say the direction changed there.
// Two codes compare (CompareBits, CompareCurvature of Algorithm 4) by XOR and popcount:
// when fewer than kMinAgreeSteps steps carry the same code the similarity is 0;
// otherwise it is the mean over all steps of 1 / (1 + ((S_a - S_b) / kCurvatureScale)^2)
// for steps whose codes agree and 0 for the others, S being the step's section curvature.
//
// Candidates (partial matching). A candidate window is a joint's track over a stretch
// of one clip, projected by a camera; every sub-window of the lengths
// sub_window_lengths() gives, starting at every sample (and, with an anchor, holding
// the anchor sample), is encoded and compared, and the window scores its best
// sub-window (ties to the longer, then the earlier). A sub-window whose projected path
// is shorter than kMinPath metres (a joint at rest, whose noise would otherwise match
// any shape once scale is ignored) scores 0.
//
// The constants were chosen on the `eval --with-curve` test of ../shared/mocap (seed 1,
// 100 queries); docs/accuracy.md has the measured effect.
//
// shaders/curve_match.comp mirrors encode_curve_points() and compare_curves() line for
// line; change both together.

#include <array>
#include <cmath>
#include <cstdint>
#include <glm/gtc/quaternion.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <span>
#include <vector>

#include "core/database.h"
#include "engine/match/pose_math.h"
#include "engine/sketch/drawn_rotation.h"

namespace s2m::engine {

inline constexpr int kCurveSteps = 32;
inline constexpr int kCurvePoints = kCurveSteps + 1;
inline constexpr int kCodeWords = kCurveSteps * 2 / 32;
inline constexpr int kSmoothPasses = 2;         // (1 2 1) / 4 passes over the resampled points
inline constexpr float kFlat = 0.15f;           // sin(8.6 degrees): a step this flat keeps its sign
inline constexpr int kMinAgreeSteps = 20;       // of kCurveSteps: CompareBits
inline constexpr float kCurvatureScale = 2.0f;  // curvature difference at which a step scores 1/2
inline constexpr float kMinPath = 0.05f;        // metres a candidate joint must travel on screen
inline constexpr int kMaxSubWindowLengths = 16;
inline constexpr int kMinSubWindowSamples = 5;

// The encoding of one curve.
struct CurveCode {
  std::array<uint32_t, kCodeWords> code{};     // 2 bits per step, see above
  std::array<float, kCurveSteps> curvature{};  // [step]: its section's curvature
  glm::vec2 axis{1.0f, 0.0f};                  // xi_x, unit, in the input's frame
  float length = 0;                            // of the input polyline, its units
  bool valid = false;                          // false: fewer than 2 points or no length
};

// The kernel's atan2 polynomial (Abramowitz and Stegun 4.4.49), signed: the shader uses
// the same one, since Vulkan promises its own atan only to 2^-11.
inline float curve_atan2(float y, float x) {
  const float ay = std::fabs(y), ax = std::fabs(x);
  const bool steep = ay > ax;
  const float lo = steep ? ax : ay, hi = steep ? ay : ax;
  const float a = lo / (hi < 1e-30f ? 1e-30f : hi);
  const float s = a * a;
  float r = 0.0028662257f;
  r = r * s - 0.0161657367f;
  r = r * s + 0.0429096138f;
  r = r * s - 0.0752896400f;
  r = r * s + 0.1065626393f;
  r = r * s - 0.1420889944f;
  r = r * s + 0.1999355085f;
  r = r * s - 0.3333314528f;
  r = a + a * s * r;
  r = steep ? 1.57079632679490f - r : r;
  r = x < 0.0f ? 3.14159265358979f - r : r;
  return y < 0.0f ? -r : r;
}

inline float curve_len(glm::vec2 d) { return std::sqrt(d.x * d.x + d.y * d.y); }

// Steps 1-4 above on n >= 2 points given by point(k), k in [0, n). `reference` fixes
// xi_x's sign; a zero reference uses the curve's own start-to-end direction.
template <class PointAt>
CurveCode encode_curve_points(const PointAt& point, int n, glm::vec2 reference) {
  CurveCode c;
  if (n < 2) return c;
  float total = 0;
  for (int k = 0; k + 1 < n; ++k) total += curve_len(point(k + 1) - point(k));
  c.length = total;
  if (!(total > 0)) return c;
  // 1. Even arc-length resampling.
  std::array<glm::vec2, kCurvePoints> q;
  int k = 0;
  glm::vec2 a = point(0), b = point(1);
  float seg = curve_len(b - a), acc = 0;
  q[0] = a;
  for (int i = 1; i < kCurveSteps; ++i) {
    const float want = total * static_cast<float>(i) / static_cast<float>(kCurveSteps);
    while (acc + seg < want && k + 2 < n) {
      acc += seg;
      ++k;
      a = b;
      b = point(k + 1);
      seg = curve_len(b - a);
    }
    float t = seg > 0 ? (want - acc) / seg : 0.0f;
    t = t < 0 ? 0.0f : (t > 1 ? 1.0f : t);
    q[i] = a + (b - a) * t;
  }
  q[kCurveSteps] = point(n - 1);
  // Smoothing: kSmoothPasses of (1 2 1) / 4 over the inner points, the ends fixed, so
  // a drawing's tremor (or a jittered trajectory) does not turn at every point.
  for (int pass = 0; pass < kSmoothPasses; ++pass) {
    glm::vec2 prev = q[0];
    for (int i = 1; i < kCurveSteps; ++i) {
      const glm::vec2 here = q[i];
      q[i] = 0.25f * prev + 0.5f * here + 0.25f * q[i + 1];
      prev = here;
    }
  }
  // 2. Principal axes: the eigenvector of the larger eigenvalue of the 2 x 2 covariance,
  // in closed form (no trigonometry, as in the shader).
  glm::vec2 m(0.0f);
  for (int i = 0; i < kCurvePoints; ++i) m += q[i];
  m /= static_cast<float>(kCurvePoints);
  float cxx = 0, cxy = 0, cyy = 0;
  for (int i = 0; i < kCurvePoints; ++i) {
    const glm::vec2 d = q[i] - m;
    cxx += d.x * d.x;
    cxy += d.x * d.y;
    cyy += d.y * d.y;
  }
  const float h = 0.5f * (cxx - cyy);
  const float lambda = 0.5f * (cxx + cyy) + std::sqrt(h * h + cxy * cxy);
  const glm::vec2 v1(cxy, lambda - cxx), v2(lambda - cyy, cxy);
  const float n1 = v1.x * v1.x + v1.y * v1.y, n2 = v2.x * v2.x + v2.y * v2.y;
  const glm::vec2 v = n1 >= n2 ? v1 : v2;
  const float nv = n1 >= n2 ? n1 : n2;
  glm::vec2 ax = nv > 1e-30f * (cxx + cyy) * (cxx + cyy) && nv > 0 ? v / std::sqrt(nv) : glm::vec2(1.0f, 0.0f);
  glm::vec2 ref = reference;
  if (ref.x == 0 && ref.y == 0) ref = q[kCurveSteps] - q[0];
  if (ax.x * ref.x + ax.y * ref.y < 0) ax = -ax;
  const glm::vec2 ay(-ax.y, ax.x);
  c.axis = ax;
  // 3. Two-bit direction codes, flat steps keeping the previous sign.
  std::array<int, kCurveSteps> bx, by;
  int last_x = -1, last_y = -1;
  for (int i = 0; i < kCurveSteps; ++i) {
    const glm::vec2 d = q[i + 1] - q[i];
    const float u = d.x * ax.x + d.y * ax.y, w = d.x * ay.x + d.y * ay.y;
    const float lim = kFlat * curve_len(d);
    int x = u > lim ? 1 : (u < -lim ? 0 : -1);
    int y = w > lim ? 1 : (w < -lim ? 0 : -1);
    if (x < 0)
      x = last_x;
    else
      last_x = x;
    if (y < 0)
      y = last_y;
    else
      last_y = y;
    bx[i] = x;
    by[i] = y;
  }
  int fx = 1, fy = 1;
  for (int i = kCurveSteps - 1; i >= 0; --i) {
    if (bx[i] >= 0) fx = bx[i];
    if (by[i] >= 0) fy = by[i];
  }
  for (int i = 0; i < kCurveSteps; ++i) {
    const uint32_t code = static_cast<uint32_t>(bx[i] < 0 ? fx : bx[i]) | static_cast<uint32_t>(by[i] < 0 ? fy : by[i])
                                                                              << 1;
    c.code[i / 16] |= code << (2 * (i % 16));
  }
  // 4. Equation 3.3 per section: the turns at the points inside it summed and divided
  // by its steps, in turn per unit of the curve's length. Inside a section every step
  // heads into one quadrant, so these turns are small and keep their sign; the corner
  // between two sections is in the codes already (at a cusp the turn is +-pi, its sign
  // noise), and the inner points next to either end are left out too: noise moves a
  // section's ends by a step, and the path is still turning through the corner there.
  std::array<float, kCurvePoints> turn{};
  for (int p = 1; p < kCurveSteps; ++p) {
    const glm::vec2 d0 = q[p] - q[p - 1], d1 = q[p + 1] - q[p];
    turn[p] = curve_atan2(d0.x * d1.y - d0.y * d1.x, d0.x * d1.x + d0.y * d1.y) * static_cast<float>(kCurveSteps);
  }
  int start = 0;
  float sum = 0;
  for (int i = 0; i < kCurveSteps; ++i) {
    if (i >= start + 3) sum += turn[i - 1];  // points start + 2 .. i - 1: the turns next to its ends left out
    const uint32_t ci = c.code[i / 16] >> (2 * (i % 16)) & 3u;
    const bool last = i == kCurveSteps - 1 || (c.code[(i + 1) / 16] >> (2 * ((i + 1) % 16)) & 3u) != ci;
    if (!last) continue;
    const float mean = sum / static_cast<float>(i - start + 1);
    for (int s = start; s <= i; ++s) c.curvature[s] = mean;
    start = i + 1;
    sum = 0;
  }
  c.valid = true;
  return c;
}

// Steps whose 2-bit codes agree (XOR, fold each pair of bits, popcount).
inline int agreeing_steps(const CurveCode& a, const CurveCode& b) {
  int differ = 0;
  for (int w = 0; w < kCodeWords; ++w) {
    const uint32_t x = a.code[w] ^ b.code[w];
    differ += __builtin_popcount((x | x >> 1) & 0x55555555u);
  }
  return kCurveSteps - differ;
}

// Algorithm 4's CompareBits and CompareCurvature: 0 when too few steps agree, else the
// mean over steps of the section-curvature similarity where the codes agree. In [0, 1].
inline float compare_curves(const CurveCode& drawn, const CurveCode& candidate) {
  if (!drawn.valid || !candidate.valid) return 0.0f;
  if (agreeing_steps(drawn, candidate) < kMinAgreeSteps) return 0.0f;
  float sum = 0;
  for (int i = 0; i < kCurveSteps; ++i) {
    const uint32_t x = drawn.code[i / 16] ^ candidate.code[i / 16];
    if ((x >> (2 * (i % 16)) & 3u) != 0) continue;
    const float d = (drawn.curvature[i] - candidate.curvature[i]) / kCurvatureScale;
    sum += 1.0f / (1.0f + d * d);
  }
  return sum / static_cast<float>(kCurveSteps);
}

// A drawn curve's code: points in screen units, y up.
CurveCode encode_drawn_curve(std::span<const glm::vec2> points);

// The sub-window lengths (samples, longest first) searched inside windows of at most
// `max_samples` samples: max_samples * 0.8^i for i = 0, 1, ... rounded, down to
// kMinSubWindowSamples, without repeats; at most kMaxSubWindowLengths.
std::vector<int32_t> sub_window_lengths(int32_t max_samples);

// The best sub-window of one candidate.
struct TrajectoryHit {
  float score = 0;     // [0, 1]
  int32_t start = 0;   // first sample of the best sub-window, from the window's start
  int32_t length = 0;  // its samples; 0 when no sub-window fits the window
};

// Candidates of a window of `samples` samples in the order both backends scan them:
// lengths in the order given, then starts in increasing order; candidate `index` is
// (length, start). With anchor >= 0 only sub-windows holding sample `anchor` count (the
// time the curve's key pose matched: the motion drawn beside a pose passes through it).
int32_t sub_window_starts(int32_t length, int32_t samples, int32_t anchor, int32_t& first);
int32_t sub_window_count(std::span<const int32_t> lengths, int32_t samples, int32_t anchor = -1);
bool sub_window_at(std::span<const int32_t> lengths, int32_t samples, int32_t anchor, int32_t index, int32_t& length,
                   int32_t& start);

// The reference scan of one window whose samples are point(k), k in [0, samples), in
// metres: every sub-window encoded against `drawn`, the best kept (strictly greater
// replaces, so ties keep the earlier candidate).
template <class PointAt>
TrajectoryHit best_sub_window(const CurveCode& drawn, const PointAt& point, int32_t samples, int32_t anchor,
                              std::span<const int32_t> lengths) {
  TrajectoryHit best;
  best.score = -1;
  const int32_t count = sub_window_count(lengths, samples, anchor);
  for (int32_t index = 0; index < count; ++index) {
    int32_t length = 0, start = 0;
    sub_window_at(lengths, samples, anchor, index, length, start);
    const auto sub = [&](int k) { return point(start + k); };
    float total = 0;
    for (int k = 0; k + 1 < length; ++k) total += curve_len(sub(k + 1) - sub(k));
    float score = 0;
    if (total >= kMinPath) score = compare_curves(drawn, encode_curve_points(sub, length, drawn.axis));
    if (score > best.score) best = {score, start, length};
  }
  if (best.score < 0) best = {};
  return best;
}

// A 2D polyline as a candidate (tests, Figure 5.5): its samples are the window.
TrajectoryHit match_polyline(const CurveCode& drawn, std::span<const glm::vec2> samples);

// ---- The joints' real motion ------------------------------------------------------

// Every joint of every clip resampled at 30 samples per second (section 4.2: "we
// collect the joint positions and rotations by 30 frames per second"), linearly
// between the stored frames (rotations by normalised lerp along the shorter way).
inline constexpr double kTrackRate = 30.0;
struct JointTracks {
  std::vector<int64_t> first;  // [clip]: the clip's first sample
  std::vector<int32_t> count;  // [clip]: its samples; sample k is at k / kTrackRate seconds
  int64_t total = 0;           // samples of every clip
  // [(joint * total + sample) * 3 + axis], metres, world, y up: joint positions (the
  // root's travel included), one joint's samples contiguous as the shader reads them.
  std::vector<float> positions;
  // [sample * kJoints + joint]: world rotation of the joint's bone (for the pelvis, the
  // body's), as core::forward_kinematics returns it.
  std::vector<glm::quat> rotations;

  glm::vec3 position(int joint, int64_t sample) const {
    const float* p = positions.data() + (static_cast<size_t>(joint) * static_cast<size_t>(total) + sample) * 3;
    return glm::vec3(p[0], p[1], p[2]);
  }
  // The sample nearest `seconds` into `clip`, clamped to the clip.
  int32_t sample_at(int32_t clip, double seconds) const;
};
JointTracks build_joint_tracks(const core::MotionDb& motion);

// ---- Rotation curves (section 3.4.2.2) ---------------------------------------------

// What a drawn arc says about a rotation: engine/sketch/drawn_rotation.h.

// Similarity of a drawn rotation and a real one given as a rotation vector (axis times
// angle, screen coordinates): for the better of the two drawn axes, max(0, cos of the
// angle between the axes) times the ratio of the smaller to the larger angle; 0 when
// the real joint turned by less than kMinTurn.
inline constexpr float kMinTurn = 0.17453292f;  // 10 degrees
float compare_rotation(const DrawnRotation& drawn, const glm::vec3& real);

// A rotation curve's window: the joint's bone's world rotations over samples
// [first, first + count) of its clip, seen by `camera`. Every sub-window (as for
// trajectories) is compared by the incremental rotation it accumulates (the sum of the
// sample-to-sample rotation vectors, so a swing past half a turn keeps its angle).
TrajectoryHit best_rotation_window(const DrawnRotation& drawn, const JointTracks& tracks, int joint, int64_t first,
                                   int32_t count, int32_t anchor, const Camera& camera,
                                   std::span<const int32_t> lengths);

}  // namespace s2m::engine
