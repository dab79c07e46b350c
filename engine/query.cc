#include "engine/query.h"

#include <algorithm>
#include <cassert>
#include <cfloat>
#include <cmath>
#include <fstream>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_text.h"
#include "engine/curve.h"

namespace s2m::engine {

using core::InputError;
using core::kJoints;

namespace {

// Fraction of the way from the elbow (knee) to the hand (foot) where the hand dummy sits,
// and where an unbent limb stroke puts its elbow (knee): the standard skeleton's upper
// and lower limb segments are close to equal.
constexpr float kElbowAt = 0.5f;
constexpr float kDummyAt = 0.67f;
// A limb stroke bends at an elbow (knee) when it turns by more than this.
constexpr float kMinBendRadians = 0.35f;  // 20 degrees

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

// Arc-length fraction of the sharpest bend, or -1 when the stroke is straight.
float sharpest_bend(const std::vector<glm::vec2>& p) {
  constexpr int kSamples = 33, kWindow = 4;
  const std::vector<glm::vec2> r = resample(p, kSamples);
  float best = kMinBendRadians;
  int best_i = -1;
  for (int i = kWindow; i + kWindow < kSamples; ++i) {
    const glm::vec2 a = r[static_cast<size_t>(i)] - r[static_cast<size_t>(i - kWindow)];
    const glm::vec2 b = r[static_cast<size_t>(i + kWindow)] - r[static_cast<size_t>(i)];
    if (glm::length(a) <= 0 || glm::length(b) <= 0) continue;
    const float turn = std::atan2(std::abs(a.x * b.y - a.y * b.x), glm::dot(a, b));
    if (turn > best) {
      best = turn;
      best_i = i;
    }
  }
  return best_i < 0 ? -1.0f : static_cast<float>(best_i) / (kSamples - 1);
}

float min_distance(const glm::vec2& q, const std::vector<glm::vec2>& p) {
  float d = INFINITY;
  for (const glm::vec2& x : p) d = std::min(d, glm::distance(q, x));
  return d;
}

// Orients a limb stroke to start at its attachment (collar or pelvis).
std::vector<glm::vec2> from_attachment(const std::vector<glm::vec2>& p, const glm::vec2& attach, float near) {
  const float d0 = glm::distance(p.front(), attach), d1 = glm::distance(p.back(), attach);
  // Both ends near the body (a hand on the chest): the stroke was drawn outward from the shoulder.
  if (d0 < near && d1 < near) return p;
  if (d1 < d0) return std::vector<glm::vec2>(p.rbegin(), p.rend());
  return p;
}

void put(Sketch2D& s, int joint, const glm::vec2& canvas) {
  s.joints[joint] = glm::vec2(canvas.x, -canvas.y);  // y up
  s.present[joint] = true;
}

std::string part_name(Part p) {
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

}  // namespace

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

Sketch2D extract_skeleton(const std::vector<Stroke>& strokes, const std::string& where) {
  const Stroke* part[6] = {};
  for (const Stroke& s : strokes) {
    const int i = static_cast<int>(s.part);
    if (part[i]) throw InputError(where, "two " + part_name(s.part) + " strokes");
    part[i] = &s;
  }
  if (!part[0]) throw InputError(where, "needs a spine stroke (the first stroke, or \"part\": \"spine\")");
  std::vector<glm::vec2> spine = part[0]->points;
  const float spine_len = length(spine);
  if (spine_len <= 0) throw InputError(where, "the spine stroke has zero length");
  // The collar is the spine's end nearer the head, else its upper end (canvas y grows down).
  bool flip;
  if (part[1]) {
    flip = min_distance(spine.front(), part[1]->points) < min_distance(spine.back(), part[1]->points);
  } else {
    flip = spine.front().y < spine.back().y;
  }
  if (flip) std::reverse(spine.begin(), spine.end());
  Sketch2D s;
  put(s, core::kPelvis, at_fraction(spine, 0.0f));
  put(s, core::kLowerSpine, at_fraction(spine, 1.0f / 3));
  put(s, core::kUpperSpine, at_fraction(spine, 2.0f / 3));
  put(s, core::kCollar, at_fraction(spine, 1.0f));
  const glm::vec2 collar = spine.back(), pelvis = spine.front();
  const float near = 0.25f * spine_len;

  if (part[1]) {
    const std::vector<glm::vec2>& h = part[1]->points;
    const float len = length(h);
    if (len > 0 && glm::distance(h.front(), h.back()) < 0.25f * len && h.size() >= 4) {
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
  for (const Limb& l : limbs) {
    if (!part[l.index]) continue;
    const glm::vec2 attach = l.index < 4 ? collar : pelvis;
    const std::vector<glm::vec2> p = from_attachment(part[l.index]->points, attach, near);
    if (length(p) <= 0) throw InputError(where, "the " + part_name(part[l.index]->part) + " stroke has zero length");
    const float bend = sharpest_bend(p);
    const float mid_at = bend >= 0 ? bend : kElbowAt;
    put(s, l.root, p.front());
    put(s, l.mid, at_fraction(p, mid_at));
    if (l.dummy >= 0) put(s, l.dummy, at_fraction(p, mid_at + kDummyAt * (1 - mid_at)));
    put(s, l.end, p.back());
  }
  return s;
}

namespace {

glm::vec2 parse_point(const nlohmann::json& v, const std::string& where) {
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
    throw InputError(where, "must be a point [x, y] of two numbers, found " + v.dump());
  // Read as doubles: a number beyond a float's range would not convert.
  const double x = v[0].get<double>(), y = v[1].get<double>();
  if (!std::isfinite(x) || !std::isfinite(y)) throw InputError(where, "is not a finite point: " + v.dump());
  if (std::abs(x) > FLT_MAX || std::abs(y) > FLT_MAX)
    throw InputError(where, "a coordinate does not fit a float (at most about 3.4e38): " + v.dump());
  return glm::vec2(static_cast<float>(x), static_cast<float>(y));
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
      if (kind == "trajectory") curve.kind = CurveKind::kTrajectory;
      else if (kind == "rotation") curve.kind = CurveKind::kRotation;
      else throw InputError(where, "unknown \"kind\" " + kind + " (expected trajectory or rotation)");
    }
    if (c.contains("pose")) {
      const auto& p = c["pose"];
      if (!p.is_number_integer() || p.get<int64_t>() < 0 || p.get<int64_t>() >= static_cast<int64_t>(q.poses.size()))
        throw InputError(where, "\"pose\" must be the index of a key pose, 0 to " +
                                    std::to_string(q.poses.size() - 1) + ", found " + p.dump());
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

Query parse_query(const nlohmann::json& j, const std::string& file) {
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
    if (has_strokes == has_joints) throw InputError(where, "needs either \"strokes\" or \"joints\", not both or neither");
    if (has_strokes) {
      const auto& sj = pj["strokes"];
      if (!sj.is_array() || sj.empty()) throw InputError(where, "\"strokes\" must be a non-empty array");
      // Drawing order for strokes without a part: spine, head, arms, legs.
      const Part order[] = {Part::kSpine, Part::kHead, Part::kLeftArm, Part::kRightArm, Part::kLeftLeg, Part::kRightLeg};
      size_t next = 0;
      bool used[6] = {};
      for (size_t k = 0; k < sj.size(); ++k) {
        const std::string sw = where + ".strokes[" + std::to_string(k) + "]";
        const auto& st = sj[k];
        if (!st.is_object() || !st.contains("points")) throw InputError(sw, "must be an object with \"points\"");
        Stroke stroke;
        if (st.contains("part")) {
          if (!st["part"].is_string()) throw InputError(sw, "\"part\" must be a string");
          const std::string name = st["part"].get<std::string>();
          if (name == "arm" || name == "leg") {
            const int a = name == "arm" ? 2 : 4;
            if (used[a] && used[a + 1]) throw InputError(sw, "a third " + name + " stroke");
            stroke.part = used[a] ? order[a + 1] : order[a];
          } else if (auto p = parse_part(name)) {
            stroke.part = *p;
          } else {
            throw InputError(sw, "unknown part \"" + name +
                                     "\" (expected spine, head, arm, left_arm, right_arm, leg, left_leg or right_leg)");
          }
        } else {
          while (next < 6 && used[next]) ++next;
          if (next >= 6) throw InputError(sw, "more strokes than parts (spine, head, two arms, two legs)");
          stroke.part = order[next];
        }
        used[static_cast<int>(stroke.part)] = true;
        const auto& pts = st["points"];
        if (!pts.is_array()) throw InputError(sw, "\"points\" must be an array of [x, y]");
        for (size_t m = 0; m < pts.size(); ++m)
          stroke.points.push_back(parse_point(pts[m], sw + ".points[" + std::to_string(m) + "]"));
        if (stroke.points.size() < 2)
          throw InputError(sw, "needs at least two points, has " + std::to_string(stroke.points.size()));
        pose.strokes.push_back(std::move(stroke));
      }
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
    if (pose.time) {
      for (size_t e = 0; e < q.poses.size(); ++e)
        if (q.poses[e].time && *q.poses[e].time > *pose.time)
          throw InputError(where, "\"time\" " + nlohmann::json(*pose.time).dump() + " is before poses[" + std::to_string(e) +
                                      "]'s " + nlohmann::json(*q.poses[e].time).dump() + ": key poses come in time order");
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
