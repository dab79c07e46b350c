// make_sample: writes the small sample collection in data/sample.
//
//   make_sample [--check] OUT_DIR
//
// OUT_DIR/sample.asf is a CMU-style Acclaim skeleton (the CMU bone names and
// hierarchy, but our own bone lengths for a ~1.75 m adult), and OUT_DIR/<motion>.amc
// are eight short procedural clips at 120 fps: walk, run, jump, kick, punch, squat,
// wave, sit. Nothing here is captured or derived from recorded data: every joint
// angle comes from the sinusoids and key poses below. The output is deterministic.
//
// The files copy some of CMU's untidy habits on purpose, so the sample exercises
// the reader: some files use CRLF line endings and some LF, numbers are printed
// with %g (so rounding residue shows up as e.g. 6.12323e-17), lines in the ASF
// carry trailing blanks, and AMC bone lines are not in ASF order.
//
// --check reads the written AMC files back and runs a plain ASF forward-kinematics
// pass over them, printing foot heights, root travel and other sanity figures.

#include <glm/glm.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace {

using glm::dmat3;
using glm::dvec3;

constexpr double kUnit = 0.0254 / 0.45;  // metres per ASF length unit (`length 0.45`)
constexpr double kFps = 120.0;
constexpr double kPi = std::numbers::pi;

dmat3 rotX(double deg) {
  const double r = glm::radians(deg), c = std::cos(r), s = std::sin(r);
  return dmat3(1, 0, 0, 0, c, s, 0, -s, c);  // glm is column-major
}
dmat3 rotY(double deg) {
  const double r = glm::radians(deg), c = std::cos(r), s = std::sin(r);
  return dmat3(c, 0, -s, 0, 1, 0, s, 0, c);
}
dmat3 rotZ(double deg) {
  const double r = glm::radians(deg), c = std::cos(r), s = std::sin(r);
  return dmat3(c, s, 0, -s, c, 0, 0, 0, 1);
}
// Euler angles in XYZ order: X is applied first.
dmat3 eulerXYZ(dvec3 deg) { return rotZ(deg.z) * rotY(deg.y) * rotX(deg.x); }

// ---------------------------------------------------------------------------
// Skeleton. Lengths in metres here, converted to ASF units on output.

struct Bone {
  std::string name;
  int parent;                                 // index into kBones, -1 for root
  dvec3 dir;                                  // rest direction in world coordinates (unit)
  double length;                              // metres
  dvec3 axis;                                 // local frame, degrees, XYZ order
  std::string dof;                            // subset of "xyz": which of rx ry rz the bone has
  std::vector<std::array<double, 2>> limits;  // one per dof, degrees
};

std::vector<Bone> makeSkeleton() {
  std::vector<Bone> b;
  auto add = [&](std::string name, std::string_view parent, dvec3 dir, double len, dvec3 axis, std::string dof,
                 std::vector<std::array<double, 2>> lim) {
    int p = -1;
    for (int i = 0; i < int(b.size()); ++i)
      if (b[i].name == parent) p = i;
    b.push_back({std::move(name), p, glm::normalize(dir), len, axis, std::move(dof), std::move(lim)});
  };
  // A bone given by its rest offset (metres) rather than direction and length.
  auto addOffset = [&](std::string name, std::string_view parent, dvec3 v, dvec3 axis, std::string dof,
                       std::vector<std::array<double, 2>> lim) {
    add(std::move(name), parent, v, glm::length(v), axis, std::move(dof), std::move(lim));
  };
  // Bone running along its local -y (legs) or +y (spine, arms) axis, so rx/rz bend
  // it and ry twists it. Computing the direction this way leaves the rounding
  // residue (e.g. 6.12323e-17) that real ASF files are full of.
  auto down = [](dvec3 axis) { return eulerXYZ(axis) * dvec3(0, -1, 0); };
  auto up = [](dvec3 axis) { return eulerXYZ(axis) * dvec3(0, 1, 0); };
  const std::vector<std::array<double, 2>> spine = {{-30, 60}, {-40, 40}, {-30, 30}};

  // Legs, then spine and arms, left before right. Right = left mirrored in x:
  // direction x, axis y and axis z change sign.
  for (double s : {1.0, -1.0}) {
    const std::string l = s > 0 ? "l" : "r";
    const dvec3 leg(0, 0, 6 * s);     // thigh and shank splay out 6 degrees
    const dvec3 foot(-90, 0, 6 * s);  // local -y points forward along the foot
    addOffset(l + "hipjoint", "root", {0.09 * s, -0.08, 0.02}, {0, 0, 0}, "", {});
    add(l + "femur", l + "hipjoint", down(leg), 0.43, leg, "xyz", {{-150, 30}, {-60, 60}, {-60, 60}});
    add(l + "tibia", l + "femur", down(leg), 0.42, leg, "x", {{-5, 160}});
    // Ankle to the ball of the foot, which rests on the floor in the rest pose.
    addOffset(l + "foot", l + "tibia", {0.02 * s, -0.08, 0.13}, foot, "xz", {{-50, 60}, {-30, 30}});
    add(l + "toes", l + "foot", {0.004 * s, 0, 1}, 0.05, foot, "x", {{-60, 30}});
  }
  add("lowerback", "root", {0, 1, -0.04}, 0.13, {0, 0, 0}, "xyz", spine);
  add("upperback", "lowerback", {0, 1, 0.01}, 0.13, {0, 0, 0}, "xyz", spine);
  add("thorax", "upperback", {0, 1, 0.05}, 0.15, {0, 0, 0}, "xyz", spine);
  add("lowerneck", "thorax", {0, 1, 0.15}, 0.07, {0, 0, 0}, "xyz", spine);
  add("upperneck", "lowerneck", {0, 1, 0}, 0.07, {0, 0, 0}, "xyz", spine);
  add("head", "upperneck", {0, 1, -0.05}, 0.19, {0, 0, 0}, "xyz", spine);
  for (double s : {1.0, -1.0}) {
    const std::string l = s > 0 ? "l" : "r";
    const dvec3 arm(0, 0, -90 * s);  // local +y points out along the arm, +x down (left)
    add(l + "clavicle", "thorax", {1 * s, 0.15, -0.05}, 0.17, {0, 0, 0}, "yz", {{-20, 20}, {-20, 20}});
    add(l + "humerus", l + "clavicle", up(arm), 0.29, arm, "xyz", {{-90, 170}, {-120, 120}, {-120, 120}});
    add(l + "radius", l + "humerus", up(arm), 0.17, arm, "x", {{-10, 160}});
    add(l + "wrist", l + "radius", up(arm), 0.09, arm, "y", {{-90, 90}});
    add(l + "hand", l + "wrist", up(arm), 0.07, arm, "xz", {{-80, 80}, {-40, 40}});
    add(l + "fingers", l + "hand", up(arm), 0.05, arm, "x", {{0, 90}});
    add(l + "thumb", l + "wrist", {1 * s, 0, 1}, 0.045, arm, "xz", {{-40, 40}, {-40, 40}});
  }
  return b;
}

const std::vector<Bone> kBones = makeSkeleton();
const int kNumBones = int(kBones.size());

int boneIndex(std::string_view name) {
  for (int i = 0; i < kNumBones; ++i)
    if (kBones[i].name == name) return i;
  std::fprintf(stderr, "make_sample: no bone %.*s\n", int(name.size()), name.data());
  std::exit(2);
}

// The order CMU's AMC files list bones in (deliberately not the ASF order).
const char* const kAmcOrder[] = {"lowerback", "upperback", "thorax", "lowerneck", "upperneck", "head",   "rclavicle",
                                 "rhumerus",  "rradius",   "rwrist", "rhand",     "rfingers",  "rthumb", "lclavicle",
                                 "lhumerus",  "lradius",   "lwrist", "lhand",     "lfingers",  "lthumb", "rfemur",
                                 "rtibia",    "rfoot",     "rtoes",  "lfemur",    "ltibia",    "lfoot",  "ltoes"};

// ---------------------------------------------------------------------------
// Poses and forward kinematics.

// Arm posture, for the left arm (the right arm uses the mirrored values): forward
// flexion from hanging, sideways raise from hanging, twist about the upper arm, and
// elbow bend, all in degrees. Keys interpolate these rather than Euler angles.
struct Arm {
  double flex = 0, raise = 6, twist = 0, elbow = 10;
};

struct Pose {
  dvec3 pos{0};              // root translation, metres
  dvec3 rot{0};              // root rotation, degrees (X, Y, Z)
  std::array<Arm, 2> arm{};  // left, right; turned into dofs by applyArms
  // Per bone (rx, ry, rz) in degrees; only the bone's own dofs are written.
  std::vector<dvec3> ang = std::vector<dvec3>(kNumBones, dvec3(0));
  dvec3& operator[](std::string_view bone) { return ang[boneIndex(bone)]; }
};

// Sets the left bone "l"+part and mirrors it onto "r"+part (ry and rz flip sign).
void sym(Pose& p, const std::string& part, dvec3 left) {
  p["l" + part] = left;
  p["r" + part] = {left.x, -left.y, -left.z};
}
void arms(Pose& p, Arm a) { p.arm = {a, a}; }

Pose mix(const Pose& a, const Pose& b, double s) {
  Pose r;
  r.pos = glm::mix(a.pos, b.pos, s);
  r.rot = glm::mix(a.rot, b.rot, s);
  for (int i = 0; i < kNumBones; ++i) r.ang[i] = glm::mix(a.ang[i], b.ang[i], s);
  for (int k = 0; k < 2; ++k) {
    const Arm &x = a.arm[k], &y = b.arm[k];
    r.arm[k] = {glm::mix(x.flex, y.flex, s), glm::mix(x.raise, y.raise, s), glm::mix(x.twist, y.twist, s),
                glm::mix(x.elbow, y.elbow, s)};
  }
  return r;
}

// Inverse of eulerXYZ: m = Rz(c) Ry(b) Rx(a) -> (a, b, c) in degrees.
dvec3 eulerXYZOf(const dmat3& m) {
  return glm::degrees(
      dvec3(std::atan2(m[1][2], m[2][2]), std::asin(std::clamp(-m[0][2], -1.0, 1.0)), std::atan2(m[0][1], m[0][0])));
}

// Writes the humerus and radius dofs from the arm postures. The wanted rotation
// (hang, raise, flex, applied after the twist) is expressed in the bone's local
// frame, M = C^-1 R C, and split into the ASF's rx ry rz.
Pose applyArms(Pose p) {
  const dmat3 c = eulerXYZ(kBones[boneIndex("lhumerus")].axis);
  for (int k = 0; k < 2; ++k) {
    const Arm& a = p.arm[k];
    const dmat3 r = rotX(-a.flex) * rotZ(a.raise - 90) * rotX(a.twist);
    const dvec3 e = eulerXYZOf(glm::transpose(c) * r * c);
    p[k == 0 ? "lhumerus" : "rhumerus"] = k == 0 ? e : dvec3(e.x, -e.y, -e.z);
    p[k == 0 ? "lradius" : "rradius"].x = a.elbow;
  }
  return p;
}

struct World {
  std::vector<dvec3> end;  // bone end points
  std::vector<dmat3> rot;  // bone world rotations
};

// Standard ASF FK: R_i = R_parent * C_i * M_i * C_i^-1, end = start + R_i * dir_i * len_i.
World fk(const Pose& p) {
  World w{std::vector<dvec3>(kNumBones), std::vector<dmat3>(kNumBones)};
  const dmat3 rootRot = eulerXYZ(p.rot);
  for (int i = 0; i < kNumBones; ++i) {
    const Bone& b = kBones[i];
    const dmat3 c = eulerXYZ(b.axis);
    const dmat3 parentRot = b.parent < 0 ? rootRot : w.rot[b.parent];
    const dvec3 start = b.parent < 0 ? p.pos : w.end[b.parent];
    w.rot[i] = parentRot * c * eulerXYZ(p.ang[i]) * glm::transpose(c);
    w.end[i] = start + w.rot[i] * b.dir * b.length;
  }
  return w;
}

// Ground contact points of one foot: ankle, heel, ball, toe tip. The heel is not a
// bone; it sits 8 cm below and 5 cm behind the ankle in the rest pose.
std::array<dvec3, 4> footPoints(const World& w, char side) {
  const std::string s(1, side);
  const dvec3 ankle = w.end[boneIndex(s + "tibia")];
  return {ankle, ankle + w.rot[boneIndex(s + "foot")] * dvec3(0, -0.08, -0.05), w.end[boneIndex(s + "foot")],
          w.end[boneIndex(s + "toes")]};
}
double lowest(const World& w, char side) {
  double y = 1e9;
  for (const dvec3& q : footPoints(w, side)) y = std::min(y, q.y);
  return y;
}

// Root height that puts the lowest point of either foot on the floor (y = 0).
double groundY(Pose p) {
  p.pos.y = 0;
  const World w = fk(p);
  return -std::min(lowest(w, 'l'), lowest(w, 'r'));
}

// Places a pose: arms applied, the balls of the chosen feet ("l", "r" or "lr",
// averaged) at their standing rest positions over the floor, the lowest foot point
// on the floor.
Pose planted(Pose p, std::string_view anchor) {
  p = applyArms(p);
  p.pos = dvec3(0);
  const World w0 = fk(Pose{});
  // Bending about the splayed leg axes draws the feet in; turn each planted thigh
  // out (femur ry and rz, least-norm Gauss-Newton steps on numeric slopes) until the
  // ball of the foot is back at its rest x. A one-target IK, nothing more.
  for (char s : anchor) {
    const std::string side(1, s);
    dvec3& femur = p[side + "femur"];
    const int ball = boneIndex(side + "foot");
    const auto err = [&] { return fk(p).end[ball].x - w0.end[ball].x; };
    for (int it = 0; it < 5; ++it) {
      const double x = err();
      femur.y += 1;
      const double gy = err() - x;
      femur.y -= 1;
      femur.z += 1;
      const double gz = err() - x;
      femur.z -= 1;
      femur.y -= x * gy / (gy * gy + gz * gz);
      femur.z -= x * gz / (gy * gy + gz * gz);
    }
  }
  const World w = fk(p);
  dvec3 d(0);
  for (char s : anchor) {
    const int a = boneIndex(std::string(1, s) + "foot");
    d += (w0.end[a] - w.end[a]) / double(anchor.size());
  }
  p.pos = {d.x, groundY(p), d.z};
  return p;
}

// ---------------------------------------------------------------------------
// Motion building blocks.

double ease(double s) { return 0.5 - 0.5 * std::cos(kPi * std::clamp(s, 0.0, 1.0)); }

// Periodic bump of width w centred on phase c (phases in [0, 1)).
double bump(double p, double c, double w) {
  double d = p - c;
  d -= std::floor(d + 0.5);
  return std::exp(-0.5 * d * d / (w * w));
}

struct Key {
  double t;
  Pose pose;
};
// Eased interpolation between key poses (zero velocity at each key).
Pose sample(const std::vector<Key>& keys, double t) {
  if (t <= keys.front().t) return keys.front().pose;
  for (size_t i = 1; i < keys.size(); ++i)
    if (t <= keys[i].t)
      return mix(keys[i - 1].pose, keys[i].pose, ease((t - keys[i - 1].t) / (keys[i].t - keys[i - 1].t)));
  return keys.back().pose;
}

// A keyed motion, placed by planted().
std::vector<Pose> keyed(int frames, const std::vector<Key>& keys, std::string_view anchor) {
  std::vector<Pose> out;
  for (int f = 0; f < frames; ++f) out.push_back(planted(sample(keys, f / kFps), anchor));
  return out;
}

// Upright, arms hanging close to the body, fingers slightly curled.
Pose standing() {
  Pose p;
  sym(p, "fingers", {12, 0, 0});
  return p;
}

// Leg angles relative to the pelvis. hip: femur rx (negative flexes the hip),
// knee: tibia rx (positive bends), ankle: foot rx (positive points the toes).
// With the pelvis pitched by root rx, the foot is flat when root rx + hip + knee +
// ankle = 0.
void leg(Pose& p, char side, double hip, double knee, double ankle, double toes = 0) {
  const std::string s(1, side);
  p[s + "femur"].x = hip;
  p[s + "tibia"].x = knee;
  p[s + "foot"].x = ankle;
  p[s + "toes"].x = toes;
}
void legs(Pose& p, double hip, double knee, double ankle, double toes = 0) {
  leg(p, 'l', hip, knee, ankle, toes);
  leg(p, 'r', hip, knee, ankle, toes);
}

// Walk and run: a gait cycle driven by the phase q of each leg (0 = foot strike).
struct Gait {
  double period;                                          // seconds per stride (two steps)
  double hipMid, hipAmp, hipPeak, hipFall;                // hip flexion: mean, amplitude, phase of the
                                                          // peak, share of the cycle spent extending
  double knee, kneeLoad, kneeSwing, swingAt, swingWidth;  // knee bend in stance and swing
  double heelStrike, heelRise, pushAt, pushWidth;         // foot pitch: toes up at strike, heel up at push-off
  double lean;                                            // forward trunk lean, degrees
  double armSwing, elbow, raise;                          // arm swing amplitude, mean elbow bend, arms out
  double lift, flightFrom;                                // flight: root lift (m), from this phase of each step
};

std::vector<Pose> gait(const Gait& g, int frames) {
  std::vector<Pose> out;
  World prev;
  dvec3 xz(0);
  for (int f = 0; f < frames; ++f) {
    const double t = f / kFps, p = std::fmod(t / g.period, 1.0), w = 2 * kPi * p;
    Pose pose = standing();
    pose.rot = {g.lean + 2, -5 * std::cos(w), 3 * std::sin(2 * w)};  // pitch, pelvis yaw, list
    for (int k = 0; k < 2; ++k) {
      // The hip extends slowly through stance and flexes quickly in swing: a cosine with
      // its falling half stretched over hipFall of the cycle.
      const double q = std::fmod(p + 0.5 * k, 1.0), d = std::fmod(q - g.hipPeak + 1, 1.0);
      const double c = std::cos(kPi * (d < g.hipFall ? d / g.hipFall : 1 + (d - g.hipFall) / (1 - g.hipFall)));
      const double hip = -(g.hipMid + g.hipAmp * c) - g.lean;
      const double knee = g.knee + g.kneeLoad * bump(q, 0.13, 0.07) + g.kneeSwing * bump(q, g.swingAt, g.swingWidth);
      // The ankle follows from the pitch the foot should have over the floor: toes up at
      // the strike, flat in stance, heel up at push-off (the toes stay flat), then level.
      const double rise = g.heelRise * bump(q, g.pushAt, g.pushWidth);
      const double pitch = -g.heelStrike * bump(q, 0, 0.05) + rise;
      leg(pose, "lr"[k], hip, knee, std::clamp(pitch - (pose.rot.x + hip + knee), -45.0, 55.0), -0.8 * rise);
      pose["lr"[k] + std::string("femur")].y = -pose.rot.y;  // legs do not follow the pelvis' yaw
      pose["lr"[k] + std::string("femur")].z = -pose.rot.z;  // and list
      // Each arm swings with the opposite leg, the elbow bending more as it comes forward.
      pose.arm[k] = {2 - g.armSwing * c, g.raise, 0, g.elbow + 0.4 * g.armSwing * (1 + c)};
    }
    pose["thorax"].y = 8 * std::cos(w);  // shoulders counter-rotate
    pose["lowerback"].x = -0.4 * g.lean;
    pose["head"].x = -0.4 * g.lean;
    pose = applyArms(pose);
    // Flight: lift the root while both feet are off the floor.
    const double h = std::fmod(p, 0.5);
    const double lift = h > g.flightFrom ? g.lift * std::sin(kPi * (h - g.flightFrom) / (0.5 - g.flightFrom)) : 0;
    pose.pos.y = groundY(pose) + lift;
    // Travel comes from the supporting foot: the root moves so that the lowest point
    // of the lower foot stays put. In flight it keeps its mean velocity.
    const World now = fk(pose);
    if (f > 0) {
      if (lift > 0) {
        xz += xz / double(f);
      } else {
        const char s = lowest(now, 'l') < lowest(now, 'r') ? 'l' : 'r';
        const auto a = footPoints(prev, s), b = footPoints(now, s);
        int i = 0;
        for (int j = 1; j < 4; ++j)
          if (b[j].y < b[i].y) i = j;
        xz += dvec3(a[i].x - b[i].x, 0, a[i].z - b[i].z);
      }
    }
    prev = now;
    pose.pos.x = xz.x;
    pose.pos.z = xz.z;
    out.push_back(pose);
  }
  return out;
}

std::vector<Pose> walk(int frames) {
  return gait({.period = 1.05,
               .hipMid = 8,
               .hipAmp = 20,
               .hipPeak = 0.88,
               .hipFall = 0.64,
               .knee = 4,
               .kneeLoad = 14,
               .kneeSwing = 58,
               .swingAt = 0.70,
               .swingWidth = 0.12,
               .heelStrike = 15,
               .heelRise = 35,
               .pushAt = 0.56,
               .pushWidth = 0.09,
               .lean = 0,
               .armSwing = 16,
               .elbow = 12,
               .raise = 6,
               .lift = 0,
               .flightFrom = 1},
              frames);
}
std::vector<Pose> run(int frames) {
  return gait({.period = 0.70,
               .hipMid = 15,
               .hipAmp = 30,
               .hipPeak = 0.85,
               .hipFall = 0.55,
               .knee = 15,
               .kneeLoad = 25,
               .kneeSwing = 90,
               .swingAt = 0.62,
               .swingWidth = 0.13,
               .heelStrike = 5,
               .heelRise = 40,
               .pushAt = 0.30,
               .pushWidth = 0.07,
               .lean = 8,
               .armSwing = 30,
               .elbow = 75,
               .raise = 12,
               .lift = 0.06,
               .flightFrom = 0.32},
              frames);
}

std::vector<Pose> jump(int frames) {  // counter-movement jump on the spot
  Pose stand = standing(), crouch = standing(), push = standing(), tuck = standing(), touch = standing(),
       absorb = standing();
  crouch.rot.x = 30;  // pelvis pitched forward
  crouch["lowerback"].x = 10;
  legs(crouch, -90, 95, -35);
  arms(crouch, {-50, 10, 0, 20});  // arms swung back
  push.rot.x = 5;
  legs(push, -5, 5, 30, -30);    // up on the balls of the feet
  arms(push, {140, 15, 0, 10});  // arms thrown up
  legs(tuck, -40, 60, 15);
  arms(tuck, {120, 15, 0, 20});
  legs(touch, -12, 12, 25, -20);
  arms(touch, {60, 15, 0, 20});
  absorb.rot.x = 22;
  absorb["lowerback"].x = 6;
  legs(absorb, -75, 80, -27);
  arms(absorb, {40, 12, 0, 25});
  const std::vector<Key> keys = {{0.0, stand},  {0.35, stand},  {0.85, crouch}, {1.10, push}, {1.32, tuck},
                                 {1.55, touch}, {1.80, absorb}, {2.25, stand},  {2.5, stand}};
  constexpr double up = 1.10, down = 1.55, T = down - up;  // take-off and landing
  const Pose a = planted(sample(keys, up), "lr"), b = planted(sample(keys, down), "lr");
  std::vector<Pose> out;
  for (int f = 0; f < frames; ++f) {
    const double t = f / kFps;
    Pose p = planted(sample(keys, t), "lr");
    // In the air the root follows a ballistic arc between its take-off and landing
    // positions, whatever the legs do.
    if (t > up && t < down)
      p.pos = glm::mix(a.pos, b.pos, (t - up) / T) + dvec3(0, 0.5 * 9.81 * (t - up) * (down - t), 0);
    out.push_back(p);
  }
  return out;
}

std::vector<Pose> kick(int frames) {  // right-leg front kick, standing on the left
  Pose stand = standing(), chamber = standing(), hit = standing();
  chamber.rot.x = -4;
  leg(chamber, 'r', -70, 100, -26);  // knee drawn up first, foot kept level
  leg(chamber, 'l', 4, 8, -8);
  chamber.arm = {Arm{25, 20, 0, 40}, Arm{-10, 20, 0, 30}};
  hit.rot.x = -12;  // pelvis tips back as the leg snaps out
  hit["lowerback"].x = -4;
  leg(hit, 'r', -88, 4, 30);
  leg(hit, 'l', 12, 4, -4);                             // keeps the stance leg upright under the tilted pelvis
  hit.arm = {Arm{40, 30, 0, 35}, Arm{-30, 25, 0, 20}};  // opposite arm forward
  return keyed(frames,
               {{0.0, stand}, {0.35, stand}, {0.8, chamber}, {1.05, hit}, {1.35, chamber}, {1.95, stand}, {2.5, stand}},
               "l");
}

std::vector<Pose> punch(int frames) {  // boxing guard, left jab, right cross, twice
  Pose stand = standing(), guard = standing();
  guard.rot.x = 8;
  legs(guard, -28, 30, -10);
  arms(guard, {25, 15, 25, 135});
  sym(guard, "fingers", {80, 0, 0});  // fists
  guard["head"].x = 6;
  Pose jab = guard, cross = guard;
  jab.arm[0] = {88, 5, 0, 4};
  jab["upperback"].y = -10;
  jab["thorax"].y = -8;
  cross.arm[1] = {88, 5, 0, 4};
  cross["upperback"].y = 12;
  cross["thorax"].y = 10;
  cross["lowerback"].y = 6;
  std::vector<Key> keys{{0.0, stand}, {0.4, guard}};
  for (double t0 : {0.5, 1.85}) {
    keys.push_back({t0 + 0.2, jab});
    keys.push_back({t0 + 0.45, guard});
    keys.push_back({t0 + 0.65, cross});
    keys.push_back({t0 + 0.95, guard});
  }
  keys.push_back({3.0, guard});
  return keyed(frames, keys, "lr");
}

std::vector<Pose> squat(int frames) {
  Pose stand = standing(), low = standing();
  low.rot.x = 40;
  low["lowerback"].x = -10;
  legs(low, -135, 130, -35);  // 40 - 135 + 130 - 35 = 0: feet stay flat
  arms(low, {120, 5, 0, 0});  // level in the world with the trunk pitched 30
  return keyed(frames, {{0.0, stand}, {0.4, stand}, {1.5, low}, {1.9, low}, {3.0, stand}, {3.5, stand}}, "lr");
}

std::vector<Pose> wave(int frames) {  // right hand raised, forearm swinging side to side
  Pose stand = standing(), raised = standing();
  raised.arm[1] = {0, 100, -80, 90};  // out to the side, twisted so the elbow bends upward
  raised.arm[0] = {0, 10, 0, 10};
  raised["rfingers"].x = 0;
  raised["head"].z = 4;
  const std::vector<Key> keys = {{0.0, stand}, {0.6, raised}, {2.9, raised}, {3.5, stand}};
  std::vector<Pose> out;
  for (int f = 0; f < frames; ++f) {
    const double t = f / kFps, on = ease((t - 0.5) / 0.3) * (1 - ease((t - 2.7) / 0.3));
    const double swing = on * std::sin(2 * kPi * 2.2 * (t - 0.6));
    Pose p = sample(keys, t);
    p.arm[1].elbow += 28 * swing;
    p["rhand"].z = 12 * swing;
    out.push_back(planted(p, "lr"));
  }
  return out;
}

std::vector<Pose> sit(int frames) {  // lowers onto an (invisible) chair and stays seated
  Pose stand = standing(), lower = standing(), seated = standing();
  lower.rot.x = 30;
  legs(lower, -75, 75, -30);
  arms(lower, {35, 8, 0, 30});
  seated.rot.x = -5;
  seated["lowerback"].x = 8;
  seated["upperback"].x = 3;
  legs(seated, -85, 90, 0);      // thighs level, shins upright
  arms(seated, {30, 6, 0, 55});  // hands resting on the thighs
  const std::vector<Key> keys = {{0.0, stand}, {0.5, stand}, {1.3, lower}, {2.1, seated}, {4.0, seated}};
  std::vector<Pose> out;
  for (int f = 0; f < frames; ++f) {
    const double t = f / kFps, settled = ease((t - 2.1) / 0.5);
    Pose p = sample(keys, t);
    p["thorax"].x += settled * 1.5 * std::sin(2 * kPi * 0.3 * (t - 2.1));  // breathing
    p["head"].y = settled * 12 * std::sin(2 * kPi * 0.4 * (t - 2.1));      // looks around
    out.push_back(planted(p, "lr"));
  }
  return out;
}

struct Motion {
  const char* name;
  double seconds;
  bool crlf;
  std::vector<Pose> (*make)(int frames);
};
const Motion kMotions[] = {{"walk", 3.0, false, walk}, {"run", 2.0, true, run},      {"jump", 2.5, false, jump},
                           {"kick", 2.5, true, kick},  {"punch", 3.0, false, punch}, {"squat", 3.5, true, squat},
                           {"wave", 3.5, false, wave}, {"sit", 4.0, true, sit}};

// ---------------------------------------------------------------------------
// Writers.

// printf-style line writer with a chosen line ending.
struct Out {
  std::FILE* f;
  const char* eol;
  template <class... A>
  void line(const char* fmt, A... a) {
    std::fprintf(f, fmt, a...);
    std::fputs(eol, f);
  }
};

std::FILE* openOut(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "wb");  // binary: we choose the line endings
  if (!f) {
    std::perror(path.c_str());
    std::exit(1);
  }
  return f;
}

double clean(double v) { return v + 0.0; }  // turns -0 into 0

void writeAsf(const std::string& path) {
  Out o{openOut(path), "\r\n"};
  o.line("# ASF skeleton written by data/make_sample.cc (sketch2mocap sample, procedural)");
  o.line(":version 1.10");
  o.line(":name sketch2mocap-sample");
  o.line(":units");
  o.line("  mass 1.0");
  o.line("  length 0.45");
  o.line("  angle deg");
  o.line(":documentation");
  o.line("   Generated skeleton for a 1.75 m adult; not captured data.");
  o.line("   Lengths are in units of 0.0254/0.45 m; +y up, facing +z, left on +x.");
  o.line(":root");
  o.line("   order TX TY TZ RX RY RZ");
  o.line("   axis XYZ");
  o.line("   position 0 0 0  ");
  o.line("   orientation 0 0 0 ");
  o.line(":bonedata");
  for (int i = 0; i < kNumBones; ++i) {
    const Bone& b = kBones[i];
    o.line("  begin");
    o.line("     id %d ", i + 1);
    o.line("     name %s", b.name.c_str());
    o.line("     direction %g %g %g ", clean(b.dir.x), clean(b.dir.y), clean(b.dir.z));
    o.line("     length %g ", b.length / kUnit);
    o.line("     axis %g %g %g  XYZ", clean(b.axis.x), clean(b.axis.y), clean(b.axis.z));
    if (!b.dof.empty()) {
      std::string dof = "    dof";
      for (char c : b.dof) dof += std::string(" r") + c;
      o.line("%s", dof.c_str());
      for (size_t k = 0; k < b.limits.size(); ++k)
        o.line("%s(%.1f %.1f)", k == 0 ? "    limits " : "           ", b.limits[k][0], b.limits[k][1]);
    }
    o.line("  end");
  }
  o.line(":hierarchy");
  o.line("  begin");
  for (int p = -1; p < kNumBones; ++p) {
    std::string children;
    for (int i = 0; i < kNumBones; ++i)
      if (kBones[i].parent == p) children += " " + kBones[i].name;
    if (!children.empty()) o.line("    %s%s", p < 0 ? "root" : kBones[p].name.c_str(), children.c_str());
  }
  o.line("  end");
  std::fclose(o.f);
}

void writeAmc(const std::string& path, const Motion& m) {
  Out o{openOut(path), m.crlf ? "\r\n" : "\n"};
  o.line("#!OML:ASF sample.asf");
  o.line(":FULLY-SPECIFIED");
  o.line(":DEGREES");
  const std::vector<Pose> frames = m.make(int(std::lround(m.seconds * kFps)));
  for (size_t f = 0; f < frames.size(); ++f) {
    const Pose& p = frames[f];
    o.line("%zu", f + 1);
    const dvec3 t = p.pos / kUnit;
    o.line("root %g %g %g %g %g %g", clean(t.x), clean(t.y), clean(t.z), clean(p.rot.x), clean(p.rot.y),
           clean(p.rot.z));
    for (const char* name : kAmcOrder) {
      const int i = boneIndex(name);
      std::string s = name;
      char buf[32];
      for (char c : kBones[i].dof) {
        std::snprintf(buf, sizeof buf, " %g", clean(p.ang[i][c - 'x']));
        s += buf;
      }
      o.line("%s", s.c_str());
    }
  }
  std::fclose(o.f);
}

// ---------------------------------------------------------------------------
// --check: read an AMC back (tolerating CRLF) and report FK figures.

std::vector<Pose> readAmc(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<Pose> frames;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#' || line[0] == ':') continue;
    std::istringstream ls(line);
    std::string name;
    ls >> name;
    if (std::isdigit(static_cast<unsigned char>(name[0]))) {
      frames.emplace_back();
      continue;
    }
    Pose& p = frames.back();
    if (name == "root") {
      ls >> p.pos.x >> p.pos.y >> p.pos.z >> p.rot.x >> p.rot.y >> p.rot.z;
      p.pos *= kUnit;
    } else {
      const int i = boneIndex(name);
      for (char c : kBones[i].dof) ls >> p.ang[i][c - 'x'];
    }
  }
  return frames;
}

void check(const std::string& dir) {
  std::printf("%-6s %6s %7s %7s %7s %8s %8s %7s %6s %5s %6s %5s\n", "motion", "frames", "footMin", "liftMax", "footTop",
              "rootYmin", "rootYmax", "travel", "slip", "step", "limits", "L>R");
  for (const Motion& m : kMotions) {
    const std::vector<Pose> frames = readAmc(dir + "/" + m.name + ".amc");
    double footMin = 1e9, liftMax = -1e9, footTop = -1e9, yMin = 1e9, yMax = -1e9, slip = 0, step = 0;
    int slipN = 0, outside = 0;
    bool leftOnPlusX = true;
    std::array<std::array<dvec3, 4>, 2> prevFeet{};
    for (size_t f = 0; f < frames.size(); ++f) {
      const World w = fk(frames[f]);
      const double lo = std::min(lowest(w, 'l'), lowest(w, 'r'));
      footMin = std::min(footMin, lo);
      liftMax = std::max(liftMax, lo);
      yMin = std::min(yMin, frames[f].pos.y);
      yMax = std::max(yMax, frames[f].pos.y);
      for (int s = 0; s < 2; ++s) {
        const auto pts = footPoints(w, "lr"[s]);
        int i = 0;
        for (int j = 0; j < 4; ++j) {
          footTop = std::max(footTop, pts[j].y);
          if (pts[j].y < pts[i].y) i = j;
        }
        // Speed over the floor of the lowest point of a foot that is down: ~0 unless it skates.
        if (f > 0 && pts[i].y < 0.003) {
          slip += std::hypot(pts[i].x - prevFeet[s][i].x, pts[i].z - prevFeet[s][i].z) * kFps;
          ++slipN;
        }
        prevFeet[s] = pts;
      }
      // Left limbs on +x in the pelvis frame (the root may have turned a little).
      const dmat3 toRoot = glm::transpose(eulerXYZ(frames[f].rot));
      const auto side = [&](const char* bone) { return (toRoot * (w.end[boneIndex(bone)] - frames[f].pos)).x; };
      leftOnPlusX = leftOnPlusX && side("lfemur") > side("rfemur") && side("lhumerus") > side("rhumerus");
      for (int i = 0; i < kNumBones; ++i)
        for (size_t k = 0; k < kBones[i].dof.size(); ++k) {
          const double v = frames[f].ang[i][kBones[i].dof[k] - 'x'];
          if (v < kBones[i].limits[k][0] - 1e-9 || v > kBones[i].limits[k][1] + 1e-9) {
            if (outside++ == 0)
              std::printf("  %s frame %zu: %s r%c = %g\n", m.name, f + 1, kBones[i].name.c_str(), kBones[i].dof[k], v);
          }
          if (f > 0) step = std::max(step, std::abs(v - frames[f - 1].ang[i][kBones[i].dof[k] - 'x']));
        }
    }
    const dvec3 d = frames.back().pos - frames.front().pos;
    std::printf("%-6s %6zu %7.3f %7.3f %7.3f %8.3f %8.3f %7.3f %6.3f %5.1f %6d %5s\n", m.name, frames.size(), footMin,
                liftMax, footTop, yMin, yMax, std::hypot(d.x, d.z), slipN ? slip / slipN : 0.0, step, outside,
                leftOnPlusX ? "yes" : "NO");
  }
  std::printf(
      "(metres; footMin/liftMax: min/max over frames of the lowest foot point, footTop: highest\n"
      " foot point, travel: root start-to-end distance over the floor, slip: mean speed (m/s)\n"
      " of the lowest point of a foot within 3 mm of the floor, step: largest change of a\n"
      " bone angle between frames (deg), limits: dof values outside the ASF limits)\n");
}

}  // namespace

int main(int argc, char** argv) {
  bool doCheck = false;
  std::string dir;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--check") == 0)
      doCheck = true;
    else
      dir = argv[i];
  }
  if (dir.empty()) {
    std::fprintf(stderr, "usage: make_sample [--check] OUT_DIR\n");
    return 2;
  }
  std::filesystem::create_directories(dir);
  writeAsf(dir + "/sample.asf");
  for (const Motion& m : kMotions) writeAmc(dir + "/" + m.name + ".amc", m);
  if (doCheck) check(dir);
  return 0;
}
