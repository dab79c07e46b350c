#include "indexer/builder.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtx/quaternion.hpp>

#include "core/error.h"
#include "core/pose.h"

namespace s2m::indexer {

namespace {

using core::kJoints;

// World position and carrying rotation of a standard joint from one frame of raw FK.
struct PointPose {
  glm::vec3 position;
  glm::mat3 carrier;
};

PointPose point_pose(const ResolvedPoint& p, const std::vector<glm::vec3>& pos,
                     const std::vector<glm::mat3>& carriers) {
  if (p.toward < 0) return {pos[p.from], carriers[p.from]};
  // A joint part way along a segment moves with the rotation that carries the segment's end.
  return {pos[p.from] + p.at * (pos[p.toward] - pos[p.from]), carriers[p.toward]};
}

}  // namespace

namespace {

// Metres per unit of each unit --units names, and its name in notes.
struct UnitChoice {
  BvhUnits units;
  double metres;
  const char* name;
};
constexpr UnitChoice kUnits[] = {{BvhUnits::kMetres, 1.0, "metres"},
                                 {BvhUnits::kDecimetres, 0.1, "decimetres (Softimage's unit)"},
                                 {BvhUnits::kCentimetres, 0.01, "centimetres"},
                                 {BvhUnits::kMillimetres, 0.001, "millimetres"},
                                 {BvhUnits::kInches, 0.0254, "inches"},
                                 {BvhUnits::kCmu, 0.0254 / 0.45, "CMU units (0.45 inch)"}};

// Standing heights (head top over the lower foot, metres) taken for a person's: outside
// them the unit is doubted.
constexpr double kShortest = 1.2, kTallest = 2.5;
constexpr double kAdultHeight = 1.7;  // what a rescaled figure is made closest to

double unit_metres(BvhUnits units) {
  for (const UnitChoice& u : kUnits)
    if (u.units == units) return u.metres;
  return 1.0;  // kAuto: no unit of its own
}

}  // namespace

double bvh_metres_per_unit(const RawClip& raw, const NameMap& map, BvhUnits units, double rest_height) {
  (void)raw;
  if (units != BvhUnits::kAuto) return unit_metres(units);
  if (map.cmu_units) return unit_metres(BvhUnits::kCmu);
  if (rest_height < 3.0) return 1.0;
  if (rest_height < 300.0) return 0.01;
  return 0.001;
}

std::array<glm::vec3, kJoints> StandardClip::pose(int frame) const {
  std::array<glm::vec3, kJoints> p;
  core::forward_kinematics(
      rest_offsets,
      std::span<const glm::quat, kJoints>(rotations.data() + static_cast<size_t>(frame) * kJoints, kJoints),
      root_positions[static_cast<size_t>(frame)], p);
  return p;
}

namespace {

std::string metres_text(double m) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f m", m);
  return b;
}

// The standing height of a figure in a pose: head top over the lower foot, along y.
float standing_height(const std::array<PointPose, kJoints>& p) {
  return p[core::kHead].position.y - std::min(p[core::kLeftFoot].position.y, p[core::kRightFoot].position.y);
}

// The figure's up in a pose: from between the feet to the head's base.
glm::vec3 figure_up(const std::array<PointPose, kJoints>& p) {
  return p[core::kUpperNeck].position - 0.5f * (p[core::kLeftFoot].position + p[core::kRightFoot].position);
}

// A standard bone of zero length in the rest pose (a source joint that coincides with
// its neighbour, such as cgspeed's Neck on Spine1 or LeftFingerBase on LeftHand) is
// placed where the standard skeleton needs it: an end joint (hand, head, foot) moves on
// to the first point beyond along its chain; an inner joint pulls its parent half way
// down the parent's own bone. Returns the standard joint it moved, or -1 when neither applies.
int repair_zero_bone(int j, ChosenMap& chosen, const RawSkeleton& sk, const std::vector<glm::vec3>& pos,
                     float tolerance) {
  auto point = [&](const ResolvedPoint& r) {
    return r.toward < 0 ? pos[static_cast<size_t>(r.from)]
                        : pos[static_cast<size_t>(r.from)] +
                              r.at * (pos[static_cast<size_t>(r.toward)] - pos[static_cast<size_t>(r.from)]);
  };
  ResolvedPoint& rj = chosen.resolved[static_cast<size_t>(j)];
  const int p = core::kParent[j];
  bool is_end = true;
  for (int k = 0; k < kJoints; ++k)
    if (core::kParent[k] == j) is_end = false;
  const int n = static_cast<int>(sk.joints.size());
  auto name = [&](int i) {
    return i < n ? sk.joints[static_cast<size_t>(i)].name : chosen.added[static_cast<size_t>(i - n)].name;
  };
  if (is_end && rj.toward < 0 && rj.from < n) {
    // Below the joint, in file order (parents come before children: one pass marks the
    // descendants), the first point away from it.
    std::vector<char> below(static_cast<size_t>(n), 0);
    below[static_cast<size_t>(rj.from)] = 1;
    for (int k = rj.from + 1; k < n; ++k) {
      const int up = sk.joints[static_cast<size_t>(k)].parent;
      if (up < 0 || !below[static_cast<size_t>(up)]) continue;
      below[static_cast<size_t>(k)] = 1;
      if (glm::distance(pos[static_cast<size_t>(k)], point(chosen.resolved[static_cast<size_t>(p)])) > tolerance) {
        chosen.why[static_cast<size_t>(j)] = name(rj.from) + " coincides with " +
                                             chosen.map.joints[static_cast<size_t>(p)].from + ": moved on to " +
                                             name(k);
        rj.from = k;
        chosen.map.joints[static_cast<size_t>(j)].from = name(k);
        return j;
      }
    }
    return -1;
  }
  if (p < 0 || core::kParent[p] < 0) return -1;
  ResolvedPoint& rp = chosen.resolved[static_cast<size_t>(p)];
  const ResolvedPoint& rpp = chosen.resolved[static_cast<size_t>(core::kParent[p])];
  if (rp.toward >= 0 || rpp.toward >= 0 || rpp.from == rp.from) return -1;
  for (int a = sk.joints[static_cast<size_t>(rp.from)].parent;; a = sk.joints[static_cast<size_t>(a)].parent) {
    if (a < 0) return -1;
    if (a == rpp.from) break;
  }
  chosen.why[static_cast<size_t>(p)] = "between: half way " + name(rpp.from) + " -> " + name(rp.from) + " (" +
                                       chosen.map.joints[static_cast<size_t>(j)].from + " coincides with " +
                                       name(rp.from) + ")";
  rp = {rpp.from, rp.from, 0.5f};
  MapPoint& mp = chosen.map.joints[static_cast<size_t>(p)];
  mp.toward = mp.from;
  mp.from = name(rpp.from);
  mp.at = 0.5f;
  return p;
}

// The head's top and the hands' ends when the map's point for them coincides with the
// point below (a zero end site, as in Blender's re-export of a cgspeed file) and nothing
// in the file lies beyond it: a point is added along the bone below, as map_by_names adds
// one for a head without an end.
void add_missing_ends(ChosenMap& chosen, const RawSkeleton& sk, const std::vector<float>& zero_values) {
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  RawPoser(sk).pose(zero_values.data(), pos, car);
  const int n = static_cast<int>(sk.joints.size());
  auto at = [&](int j) {
    const ResolvedPoint& r = chosen.resolved[static_cast<size_t>(j)];
    if (r.from >= n || r.toward >= n) return glm::vec3(NAN);
    const glm::vec3 a = pos[static_cast<size_t>(r.from)];
    return r.toward < 0 ? a : a + r.at * (pos[static_cast<size_t>(r.toward)] - a);
  };
  float lo = INFINITY, hi = -INFINITY;
  for (const glm::vec3& p : pos) lo = std::min({lo, p.x, p.y, p.z}), hi = std::max({hi, p.x, p.y, p.z});
  const float tolerance = 1e-4f * std::max(hi - lo, 1e-6f);
  for (int j : {core::kHead, core::kLeftHand, core::kRightHand}) {
    ResolvedPoint& r = chosen.resolved[static_cast<size_t>(j)];
    const int p = core::kParent[j];
    if (r.toward >= 0 || r.from < 0 || r.from >= n || !(glm::distance(at(j), at(p)) <= tolerance)) continue;
    // A descendant away from it (parents come before children: one pass marks them):
    // repair_zero_bone moves the joint there.
    bool beyond = false;
    std::vector<char> below(static_cast<size_t>(n), 0);
    below[static_cast<size_t>(r.from)] = 1;
    for (int k = r.from + 1; k < n && !beyond; ++k) {
      const int up = sk.joints[static_cast<size_t>(k)].parent;
      if (up < 0 || !below[static_cast<size_t>(up)]) continue;
      below[static_cast<size_t>(k)] = 1;
      beyond = glm::distance(pos[static_cast<size_t>(k)], pos[static_cast<size_t>(r.from)]) > tolerance;
    }
    if (beyond) continue;
    int along = sk.joints[static_cast<size_t>(r.from)].parent;
    while (along >= 0 && glm::distance(pos[static_cast<size_t>(along)], pos[static_cast<size_t>(r.from)]) <= tolerance)
      along = sk.joints[static_cast<size_t>(along)].parent;
    if (along < 0) continue;
    float length;
    std::string how;
    if (j == core::kHead) {
      float sum = glm::distance(at(core::kLeftHip), at(core::kLeftKnee)) +
                  glm::distance(at(core::kLeftKnee), at(core::kLeftFoot));
      for (int t = core::kUpperNeck; core::kParent[t] >= 0; t = core::kParent[t])
        sum += glm::distance(at(t), at(core::kParent[t]));
      length = 0.14f * sum;
      how = ", 0.14 of the leg and trunk's length";
    } else {
      const int elbow = j == core::kLeftHand ? core::kLeftElbow : core::kRightElbow;
      length = 0.3f * glm::distance(at(elbow), at(p));
      how = ", 0.3 of the forearm's length";
    }
    if (!(length > 0)) continue;
    const std::string& base = sk.joints[static_cast<size_t>(r.from)].name;
    const std::string name = base + " (end added)";
    chosen.added.push_back({name, r.from, along, length});
    const std::string was = chosen.map.joints[static_cast<size_t>(j)].from;
    chosen.why[static_cast<size_t>(j)] = "added along " + sk.joints[static_cast<size_t>(along)].name + " -> " + base +
                                         how + " (" + was + " lies on the joint below it and nothing lies beyond)";
    r = {n + static_cast<int>(chosen.added.size()) - 1, -1, 0.0f};
    chosen.map.joints[static_cast<size_t>(j)].from = name;
  }
}

}  // namespace

StandardClip build_standard_clip(const RawClip& raw, const BuildOptions& options) {
  ChosenMap chosen = choose_name_map(raw.skeleton, options.user_map, raw.source);
  if (raw.frame_count <= 0) throw core::InputError(raw.source, "the clip has no frames");
  if (static_cast<int64_t>(raw.values.size()) != static_cast<int64_t>(raw.frame_count) * raw.skeleton.channel_count)
    throw core::InputError(raw.source, "frame values do not match the skeleton's channel count");
  StandardClip out;
  out.info.name = raw.name;
  out.info.source = raw.source;
  out.info.fps = raw.fps;
  out.info.frame_count = raw.frame_count;
  out.notes = raw.notes;

  // The points the map adds (a head's top, a hand's end) become end joints of a copy of
  // the skeleton, set along their bone in the rest pose; they take no channels.
  RawSkeleton sk = raw.skeleton;
  const std::vector<float> zero_values = rest_values(raw);
  std::vector<glm::vec3> pos;
  std::vector<glm::mat3> car;
  add_missing_ends(chosen, sk, zero_values);
  if (!chosen.added.empty()) {
    for (const AddedPoint& a : chosen.added) {
      RawJoint j;
      j.name = a.name;
      j.parent = a.parent;
      j.first_channel = sk.channel_count;
      sk.joints.push_back(j);
    }
    RawPoser(sk).pose(zero_values.data(), pos, car);
    const float mpu = static_cast<float>(sk.metres_per_unit);
    for (size_t k = 0; k < chosen.added.size(); ++k) {
      const AddedPoint& a = chosen.added[k];
      const size_t i = raw.skeleton.joints.size() + k;
      glm::vec3 dir = pos[static_cast<size_t>(a.parent)] - pos[static_cast<size_t>(a.along)];
      if (glm::length(dir) <= 0) dir = glm::vec3(0, 1, 0);
      // `length` is in the posed skeleton's lengths (the file's units times metres_per_unit).
      sk.joints[i].offset = glm::transpose(car[i]) * (glm::normalize(dir) * a.length) / mpu;
      for (int j = 0; j < kJoints; ++j)
        if (chosen.resolved[j].from == static_cast<int>(i))
          out.notes.push_back(std::string(core::kJointName[j]) + ": " + chosen.why[j]);
    }
  }
  const bool is_bvh = !sk.joints.empty() && !sk.joints[0].carried_by_own_rotation && !sk.units_known;

  // The pose the standard skeleton's rest is taken from: every channel zero, unless that is
  // no standing figure (exports whose OFFSETs all lie along a bone axis, rest poses with the
  // arms up) and the first frame is one. A BVH whose figure stands along z or x is turned
  // to stand along y.
  std::vector<int> wanted;
  auto pose_points = [&](const std::vector<glm::vec3>& p, const std::vector<glm::mat3>& c, const glm::mat3& turn) {
    std::array<PointPose, kJoints> out_pose;
    for (int j = 0; j < kJoints; ++j) {
      const PointPose pp = point_pose(chosen.resolved[j], p, c);
      out_pose[j] = {turn * pp.position, turn * pp.carrier};
    }
    return out_pose;
  };
  const RawPoser full(sk);
  std::vector<glm::vec3> zero_pos, first_pos;
  std::vector<glm::mat3> zero_car, first_car;
  full.pose(zero_values.data(), zero_pos, zero_car);
  full.pose(raw.values.data(), first_pos, first_car);
  glm::mat3 turn(1.0f);
  bool from_first = false;
  {
    auto upright = [](glm::vec3 u) { return glm::length(u) > 0 && glm::normalize(u).y > 0.8f; };
    const glm::vec3 u0 = figure_up(pose_points(zero_pos, zero_car, turn));
    const glm::vec3 u1 = figure_up(pose_points(first_pos, first_car, turn));
    if (!upright(u0) && upright(u1)) {
      from_first = true;
      out.notes.push_back("the rest pose (every channel zero) is no standing figure; the first frame is the rest");
    } else if (!upright(u0) && is_bvh) {
      // The axis the figure stands along, in the rest pose if it is a figure there, else
      // at the first frame.
      for (int which = 0; which < 2 && turn == glm::mat3(1.0f); ++which) {
        const glm::vec3 u = which == 0 ? u0 : u1;
        if (!(glm::length(u) > 0)) continue;
        const glm::vec3 d = glm::normalize(u);
        for (int a = 0; a < 3; ++a) {
          if (a == 1 || std::abs(d[a]) < 0.8f) continue;
          glm::vec3 axis(0.0f);
          axis[a] = d[a] > 0 ? 1.0f : -1.0f;
          turn = glm::mat3_cast(glm::rotation(axis, glm::vec3(0, 1, 0)));
          from_first = which == 1;
          out.notes.push_back(std::string("the figure stands along ") + (d[a] > 0 ? "+" : "-") + "xyz"[a] +
                              (which == 1 ? " at the first frame" : " in the rest pose") +
                              "; turned to stand along +y");
        }
      }
    }
  }
  const bool turned = turn != glm::mat3(1.0f);  // the frame loop below skips the product otherwise
  const std::vector<glm::vec3>& ref_pos = from_first ? first_pos : zero_pos;
  const std::vector<glm::mat3>& ref_car = from_first ? first_car : zero_car;

  // Zero-length standard bones, repaired where the standard skeleton allows.
  {
    float lo = INFINITY, hi = -INFINITY;
    for (const glm::vec3& p : ref_pos) lo = std::min({lo, p.x, p.y, p.z}), hi = std::max({hi, p.x, p.y, p.z});
    const float tolerance = 1e-4f * std::max(hi - lo, 1e-6f);
    for (int j = 0; j < kJoints; ++j) {
      const int p = core::kParent[j];
      if (p < 0 || core::kMatchWeight[j] <= 0) continue;
      const auto rest = pose_points(ref_pos, ref_car, turn);
      if (glm::distance(rest[j].position, rest[p].position) > tolerance) continue;
      const std::string from = chosen.map.joints[j].from, parent_from = chosen.map.joints[p].from;
      const int moved = repair_zero_bone(j, chosen, sk, ref_pos, tolerance);
      if (moved < 0)
        throw core::InputError(raw.source, "standard bone " + std::string(core::kJointName[j]) +
                                               " has zero length in the rest pose (name map " + chosen.map.name + ": " +
                                               from + " coincides with " + parent_from + ")");
      // A shipped map's repairs are the release's known layout (its comment says so): no note.
      if (chosen.built || options.user_map)
        out.notes.push_back(std::string(core::kJointName[moved]) + ": " + chosen.why[static_cast<size_t>(moved)]);
    }
  }
  const std::array<PointPose, kJoints> rest_pose = pose_points(ref_pos, ref_car, turn);

  // Units: BVH files state none, so the unit is guessed from the rest pose's height (CMU
  // conversions: CMU's unit). Whatever a file states, a figure that does not come out
  // 1.2 to 2.5 m tall is rescaled to the unit (m, dm, cm, mm, inch; CMU's for CMU
  // skeletons) that makes it closest to 1.7 m. --units wins.
  double scale = 1.0;
  const double raw_height = standing_height(rest_pose);
  if (options.bvh_units != BvhUnits::kAuto) {
    scale = unit_metres(options.bvh_units) / (is_bvh ? 1.0 : sk.metres_per_unit);
  } else {
    if (is_bvh) {
      float lo = rest_pose[0].position.y, hi = lo;
      for (const PointPose& p : rest_pose) lo = std::min(lo, p.position.y), hi = std::max(hi, p.position.y);
      scale = bvh_metres_per_unit(raw, chosen.map, options.bvh_units, (hi - lo) / sk.metres_per_unit);
    }
    const double height = raw_height * scale;
    // Only a figure that stands in its rest: lying, its height along y says nothing.
    const glm::vec3 up = figure_up(rest_pose);
    const bool stands = glm::length(up) > 0 && glm::normalize(up).y > 0.8f;
    if (stands && raw_height > 0 && !(height >= kShortest && height <= kTallest)) {
      const double numbers = raw_height / sk.metres_per_unit;  // the height in the file's own numbers
      const UnitChoice* best = nullptr;
      for (const UnitChoice& u : kUnits) {
        if (u.units == BvhUnits::kCmu && !chosen.map.cmu_units) continue;  // CMU's unit only for CMU's files
        const double h = numbers * u.metres;
        if (h >= kShortest && h <= kTallest &&
            (best == nullptr ||
             std::abs(std::log(h / kAdultHeight)) < std::abs(std::log(numbers * best->metres / kAdultHeight))))
          best = &u;
      }
      if (best != nullptr) {
        out.notes.push_back("the figure would stand " + metres_text(height) + " tall; its lengths taken as " +
                            best->name + " (" + metres_text(numbers * best->metres) + "; --units overrides)");
        scale = best->metres / sk.metres_per_unit;
      } else {
        // No unit explains it (a Collada armature scaled twice, a cartoon's own size): an
        // adult's height, so that it stands and moves at a person's scale.
        out.notes.push_back("the figure would stand " + metres_text(height) +
                            " tall and no unit (m, dm, cm, mm, inch) makes it a person's height; scaled to stand " +
                            metres_text(kAdultHeight) + " (--units overrides)");
        scale *= kAdultHeight / height;
      }
    }
  }
  const float s = static_cast<float>(scale);

  out.map_name = chosen.map.name;
  out.map_how = chosen.how;
  for (int j = 0; j < kJoints; ++j) {
    const MapPoint& m = chosen.map.joints[j];
    std::string point =
        m.toward.empty() ? m.from : m.from + " -> " + m.toward + " at " + std::to_string(m.at).substr(0, 5);
    out.explain[j] = point + " (" + (chosen.why[j].empty() ? chosen.how : chosen.why[j]) + ")";
  }
  std::array<glm::mat3, kJoints> rest_inverse;
  for (int j = 0; j < kJoints; ++j) {
    rest_inverse[j] = glm::transpose(rest_pose[j].carrier);
    const int p = core::kParent[j];
    out.rest_offsets[j] = p < 0 ? glm::vec3(0.0f) : s * (rest_pose[j].position - rest_pose[p].position);
  }

  const size_t frames = static_cast<size_t>(raw.frame_count);
  out.rotations.resize(frames * kJoints);
  out.root_positions.resize(frames);
  std::array<glm::quat, kJoints> world;
  for (const ResolvedPoint& p : chosen.resolved)
    for (int j : {p.from, p.toward})
      if (j >= 0) wanted.push_back(j);
  const RawPoser poser(sk, wanted);
  for (size_t f = 0; f < frames; ++f) {
    poser.pose(raw.values.data() + f * static_cast<size_t>(sk.channel_count), pos, car);
    for (int j = 0; j < kJoints; ++j) {
      PointPose pp = point_pose(chosen.resolved[j], pos, car);
      if (turned) pp.position = turn * pp.position, pp.carrier = turn * pp.carrier;
      // The bone's rotation away from its rest direction, in world axes.
      world[j] = glm::normalize(glm::quat_cast(pp.carrier * rest_inverse[j]));
      const int p = core::kParent[j];
      glm::quat local = p < 0 ? world[j] : glm::inverse(world[p]) * world[j];
      local = glm::normalize(local);
      if (local.w < 0) local = -local;
      out.rotations[f * kJoints + j] = local;
      if (p < 0) out.root_positions[f] = s * pp.position;
    }
    const glm::vec3& root = out.root_positions[f];
    if (!std::isfinite(root.x) || !std::isfinite(root.y) || !std::isfinite(root.z))
      throw core::InputError(raw.source,
                             "frame " + std::to_string(f + 1) + " gives a root position that is not finite");
  }

  std::vector<glm::quat> samples(frames);
  for (int j = 0; j < kJoints; ++j) {
    for (size_t f = 0; f < frames; ++f) samples[f] = out.rotations[f * kJoints + j];
    out.mean_pose[j] = core::average_rotation(samples);
  }
  return out;
}

}  // namespace s2m::indexer
