// A name map built from what a skeleton's joint names say (name_map.h, map_by_names):
// names first, the rest pose only for what names leave open.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "indexer/name_map.h"
#include "indexer/text.h"

namespace s2m::indexer {

namespace {

using core::kJoints;

// The parts a joint's name may say it is, after name_side() took the side off and the
// digits are dropped ("mixamorig:LeftForeArm" -> "forearm", "upperarm_twist_01_l" ->
// "upperarmtwist", which is no part). Each set lists the joint at whose *origin* the
// part begins: a BVH "LeftForeArm" or "LeftElbow", a CMU-named "lradius" all start at
// the elbow.
const std::set<std::string> kHandNames = {"hand", "wrist"};
const std::set<std::string> kForearmNames = {"forearm",  "lowerarm", "loarm",  "elbow", "radius",
                                             "armlower", "ulna",     "lowarm", "farm"};
const std::set<std::string> kUpperArmNames = {"arm",      "upperarm", "uparm",    "humerus",
                                              "shoulder", "shldr",    "armupper", "uarm"};
const std::set<std::string> kFootNames = {"foot", "ankle"};
const std::set<std::string> kShinNames = {"leg",  "lowerleg", "loleg",    "calf", "shin",
                                          "knee", "tibia",    "leglower", "lleg", "lowleg"};
const std::set<std::string> kThighNames = {"upleg", "upperleg", "thigh", "femur", "hip", "legupper", "uleg"};
// Children of the head that are not its top, and children of the chest that are not the
// neck, by words in their names.
const char* const kNotHeadTop[] = {"eye",  "jaw", "hair",  "ribbon", "tongue", "teeth", "tooth", "brow",  "ear",
                                   "nose", "lip", "cheek", "mouth",  "lid",    "chin",  "hat",   "braid", "tail"};

void classify(const std::string& name, int& side, std::string& part) {
  std::string raw_part;
  side = name_side(name, &raw_part);
  part.clear();
  for (char c : raw_part)
    if (!std::isdigit(static_cast<unsigned char>(c))) part += c;
  // "FootBone1", "Thigh_bone": the word "bone" says nothing of the part.
  if (part.size() > 4 && part.compare(part.size() - 4, 4, "bone") == 0) part.resize(part.size() - 4);
}

bool is_known_part(const std::string& p) {
  static const std::set<std::string> kTrunk = {"head", "neck", "spine", "chest", "hips", "pelvis", "hip", "abdomen"};
  for (const auto* set :
       {&kHandNames, &kForearmNames, &kUpperArmNames, &kFootNames, &kShinNames, &kThighNames, &kTrunk})
    if (set->count(p)) return true;
  return false;
}

struct Skeleton {
  const RawSkeleton& sk;
  std::vector<glm::vec3> pos;  // the rest pose (every channel zero), skeleton units as read
  std::vector<std::vector<int>> children;
  std::vector<int> depth;
  std::vector<int> side;          // name_side
  std::vector<std::string> part;  // name_side's part, digits dropped
  float size = 0;                 // the rest pose's largest extent, for "coincident"

  explicit Skeleton(const RawSkeleton& s) : sk(s) {
    pos = rest_positions(sk);
    const size_t n = sk.joints.size();
    children.resize(n);
    depth.assign(n, 0);
    side.resize(n);
    part.resize(n);
    glm::vec3 lo = pos.empty() ? glm::vec3(0.0f) : pos[0], hi = lo;
    for (size_t i = 0; i < n; ++i) {
      const int p = sk.joints[i].parent;
      if (p >= 0)
        children[static_cast<size_t>(p)].push_back(static_cast<int>(i)), depth[i] = depth[static_cast<size_t>(p)] + 1;
      classify(sk.joints[i].name, side[i], part[i]);
      // A rig's own prefix ("Character1_LeftUpLeg", HumanIK's): the name after it, when
      // that names a part and the whole does not.
      const std::string& nm = sk.joints[i].name;
      if (!is_known_part(part[i]) && nm.find('_') != std::string::npos && nm.find('_') + 1 < nm.size()) {
        int s2;
        std::string p2;
        classify(nm.substr(nm.find('_') + 1), s2, p2);
        if (is_known_part(p2)) side[i] = s2, part[i] = p2;
      }
      lo = glm::min(lo, pos[i]);
      hi = glm::max(hi, pos[i]);
    }
    const glm::vec3 e = hi - lo;
    size = std::max({e.x, e.y, e.z});
  }

  const std::string& name(int j) const { return sk.joints[static_cast<size_t>(j)].name; }
  std::string quoted(int j) const { return "\"" + name(j) + "\""; }
  glm::vec3 P(int j) const { return pos[static_cast<size_t>(j)]; }
  int parent(int j) const { return sk.joints[static_cast<size_t>(j)].parent; }
  bool same_place(int a, int b) const { return glm::distance(P(a), P(b)) <= 1e-3f * size; }
  bool is_end_site(int j) const {
    const std::string n = lower(name(j));
    return children[static_cast<size_t>(j)].empty() && n.size() > 4 && n.compare(n.size() - 4, 4, "_end") == 0;
  }

  bool is_ancestor(int a, int j) const {
    for (int k = parent(j); k >= 0; k = parent(k))
      if (k == a) return true;
    return false;
  }
  int common_ancestor(int a, int b) const {
    while (depth[static_cast<size_t>(a)] > depth[static_cast<size_t>(b)]) a = parent(a);
    while (depth[static_cast<size_t>(b)] > depth[static_cast<size_t>(a)]) b = parent(b);
    while (a != b) a = parent(a), b = parent(b);
    return a;
  }
  // The nearest ancestor of `j` whose part is in `names`, or -1.
  int ancestor_named(int j, const std::set<std::string>& names) const {
    for (int k = parent(j); k >= 0; k = parent(k))
      if (names.count(part[static_cast<size_t>(k)])) return k;
    return -1;
  }
  // Joints of one side whose part is in `names`, nearest the root first.
  std::vector<int> named(const std::set<std::string>& names, int want_side) const {
    std::vector<int> out;
    for (size_t i = 0; i < part.size(); ++i)
      if (side[i] == want_side && names.count(part[i])) out.push_back(static_cast<int>(i));
    std::stable_sort(out.begin(), out.end(),
                     [&](int a, int b) { return depth[static_cast<size_t>(a)] < depth[static_cast<size_t>(b)]; });
    return out;
  }
  // Path from `a` down to its descendant `b`, both included.
  std::vector<int> path(int a, int b) const {
    std::vector<int> p;
    for (int k = b; k != a; k = parent(k)) p.push_back(k);
    p.push_back(a);
    std::reverse(p.begin(), p.end());
    return p;
  }
  // The largest distance from `j` to a point of its subtree.
  float reach(int j) const {
    float best = 0;
    std::vector<int> todo = {j};
    while (!todo.empty()) {
      const int k = todo.back();
      todo.pop_back();
      best = std::max(best, glm::distance(P(j), P(k)));
      for (int c : children[static_cast<size_t>(k)]) todo.push_back(c);
    }
    return best;
  }
  bool name_has_any(int j, const char* const* words, size_t n) const {
    const std::string s = lower(name(j));
    for (size_t i = 0; i < n; ++i)
      if (s.find(words[i]) != std::string::npos) return true;
    return false;
  }
};

// A limb's three joints by name: upper (hip, shoulder), middle (knee, elbow), lower
// (ankle, wrist), the lower one the side's shallowest joint so named whose nearest named
// ancestors are a middle and then an upper joint, all at distinct places.
// When no joint below a named middle one is named as the lower one (a robot whose feet
// are IK bones off the legs, hands whose palms carry no "hand"), the lower joint is the
// middle one's child reaching farthest, thumbs aside. `lower_by_name` says which.
bool limb_by_names(const Skeleton& s, int side, const std::set<std::string>& upper, const std::set<std::string>& middle,
                   const std::set<std::string>& lower, int out[3], bool& lower_by_name) {
  for (int l : s.named(lower, side)) {
    const int m = s.ancestor_named(l, middle);
    if (m < 0) continue;
    const int u = s.ancestor_named(m, upper);
    if (u < 0 || s.same_place(u, m) || s.same_place(m, l)) continue;
    out[0] = u, out[1] = m, out[2] = l;
    lower_by_name = true;
    return true;
  }
  static const char* const kThumb[] = {"thumb"};
  for (int m : s.named(middle, side)) {
    const int u = s.ancestor_named(m, upper);
    if (u < 0 || s.same_place(u, m)) continue;
    int l = -1;
    for (int c : s.children[static_cast<size_t>(m)])
      if (!s.same_place(c, m) && !s.name_has_any(c, kThumb, 1) && s.side[static_cast<size_t>(c)] != 1 - side &&
          (l < 0 || s.reach(c) > s.reach(l)))
        l = c;
    if (l < 0) continue;
    out[0] = u, out[1] = m, out[2] = l;
    lower_by_name = false;
    return true;
  }
  return false;
}

}  // namespace

std::optional<ChosenMap> map_by_names(const RawSkeleton& sk, std::string* why_not) {
  auto fail = [&](const std::string& why) -> std::optional<ChosenMap> {
    if (why_not) *why_not = why;
    return std::nullopt;
  };
  if (sk.joints.empty() || sk.joints[0].carried_by_own_rotation)
    return fail("its points are bone ends (ASF), which names of joint origins do not place");
  // Humanoid rigs have tens to a few hundred joints (MocapNET's with face and fingers: 165);
  // some of what follows walks chains within chains.
  if (sk.joints.size() > 5000)
    return fail("it has " + std::to_string(sk.joints.size()) + " joints, more than a humanoid rig's 5000");
  const Skeleton s(sk);
  if (!(s.size > 0)) return fail("its rest pose has no extent");

  ChosenMap out;
  out.built = true;
  out.map.name = "names";
  // A CMU skeleton (its hip joints kept as CMU's ASF has them), such as Blender's FBX of a
  // cgspeed BVH without leaf bones: its lengths may be in CMU's unit.
  out.map.cmu_units = sk.find("LHipJoint") >= 0 || sk.find("lhipjoint") >= 0;
  const int n = static_cast<int>(sk.joints.size());
  auto add_point = [&](const std::string& name, int parent, int along, float length) {
    out.added.push_back({name, parent, along, length});
    return n + static_cast<int>(out.added.size()) - 1;
  };
  auto point_name = [&](int j) { return j < n ? s.name(j) : out.added[static_cast<size_t>(j - n)].name; };
  auto set = [&](int joint, int from, const std::string& why, int toward = -1, float at = 0.0f) {
    out.resolved[static_cast<size_t>(joint)] = {from, toward, at};
    MapPoint& m = out.map.joints[static_cast<size_t>(joint)];
    m.from = point_name(from);
    m.toward = toward >= 0 ? point_name(toward) : "";
    m.at = at;
    out.why[static_cast<size_t>(joint)] = why;
  };

  // Limbs.
  int leg[2][3], arm[2][3];
  bool foot_by_name[2], hand_by_name[2];
  for (int side = 0; side < 2; ++side) {
    const char* side_name = side ? "right" : "left";
    if (!limb_by_names(s, side, kThighNames, kShinNames, kFootNames, leg[side], foot_by_name[side]))
      return fail(std::string("no ") + side_name + " shin (leg, shin, calf, knee) below a thigh (upleg, thigh, hip) " +
                  "by name");
    if (!limb_by_names(s, side, kUpperArmNames, kForearmNames, kHandNames, arm[side], hand_by_name[side]))
      return fail(std::string("no ") + side_name + " forearm (forearm, lowerarm, elbow) below an upper arm (arm, " +
                  "upperarm, shoulder) by name");
  }
  const int pelvis = s.common_ancestor(leg[0][0], leg[1][0]);
  const int chest = s.common_ancestor(arm[0][0], arm[1][0]);
  if (pelvis == leg[0][0] || pelvis == leg[1][0] || chest == arm[0][0] || chest == arm[1][0])
    return fail("one side's limb lies below the other's");
  if (!s.is_ancestor(pelvis, chest))
    return fail("the arms meet at " + s.quoted(chest) + ", which is not above the hips " + s.quoted(pelvis));

  // The neck: the chest's chain that holds neither arm, to the joint named "head", else
  // to the last joint of that chain (a CMU-named "Neck" with an end site above it).
  int head = -1;
  for (int j = 0; j < n && head < 0; ++j)
    if (s.part[static_cast<size_t>(j)] == "head" && s.side[static_cast<size_t>(j)] < 0 && s.is_ancestor(chest, j) &&
        !s.is_ancestor(arm[0][0], j) && !s.is_ancestor(arm[1][0], j))
      head = j;
  std::string head_by = "name";
  if (head < 0) {
    int best = -1;
    for (int c : s.children[static_cast<size_t>(chest)]) {
      if (c == arm[0][0] || c == arm[1][0] || s.is_ancestor(c, arm[0][0]) || s.is_ancestor(c, arm[1][0])) continue;
      if (best < 0 || s.reach(c) > s.reach(best)) best = c;
    }
    for (int j = best; j >= 0;) {
      head = j;
      int next = -1;
      for (int c : s.children[static_cast<size_t>(j)])
        if (!s.is_end_site(c) && (next < 0 || s.reach(c) > s.reach(next))) next = c;
      j = next;
    }
    head_by = "the neck chain's last joint (no joint is named head)";
    if (head < 0) return fail("the chest " + s.quoted(chest) + " has no chain besides the arms (neck and head)");
  }
  const std::vector<int> neck_path = s.path(chest, head);  // chest ... head base

  // The head's top: an end site or a joint named *top*/*end* above the head, else the
  // head's only child that is no eye, jaw or hair, else a point added along the neck.
  int top = -1;
  std::string top_by;
  for (int c : s.children[static_cast<size_t>(head)]) {
    if (s.name_has_any(c, kNotHeadTop, std::size(kNotHeadTop)) || s.same_place(c, head)) continue;
    const std::string ln = lower(s.name(c));
    if (s.is_end_site(c) || ln.find("top") != std::string::npos || ln.find("end") != std::string::npos) {
      top = c, top_by = "the head's end";
      break;
    }
  }
  int neck_below = neck_path.size() >= 2 ? neck_path[neck_path.size() - 2] : chest;
  for (size_t i = neck_path.size() - 1; i-- > 0;)
    if (!s.same_place(neck_path[i], head)) {
      neck_below = neck_path[i];
      break;
    }
  if (top < 0) {
    // Leg and trunk lengths give the figure's height; a head's top lies about 0.14 of it
    // above the skull's base.
    const float leg_len = glm::distance(s.P(leg[0][0]), s.P(leg[0][1])) + glm::distance(s.P(leg[0][1]), s.P(leg[0][2]));
    float trunk = 0;
    const std::vector<int> trunk_path = s.path(pelvis, head);
    for (size_t i = 1; i < trunk_path.size(); ++i) trunk += glm::distance(s.P(trunk_path[i - 1]), s.P(trunk_path[i]));
    top = add_point(s.name(head) + " (top added)", head, neck_below, 0.14f * (leg_len + trunk));
    top_by = "added along " + s.name(neck_below) + " -> " + s.name(head) +
             ", 0.14 of the leg and trunk's length (no end site or top joint above the head)";
  }

  // Collar: the neck's base, the first joint up from the chest (of coincident ones, the
  // first, whose carrier is the bone that ends there); the chest itself when the head
  // hangs straight off it.
  int collar = neck_path.size() >= 3 ? neck_path[1] : chest;
  while (collar != chest && s.same_place(collar, s.parent(collar))) collar = s.parent(collar);
  std::vector<int> neck_joints;  // strictly between the collar and the head, distinct
  for (size_t i = 1; i + 1 < neck_path.size(); ++i) {
    const int j = neck_path[i];
    if (s.is_ancestor(collar, j) && !s.same_place(j, collar) && !s.same_place(j, head) &&
        (neck_joints.empty() || !s.same_place(j, neck_joints.back())))
      neck_joints.push_back(j);
  }
  set(core::kHead, top, top_by);
  if (!neck_joints.empty()) {
    set(core::kLowerNeck, neck_joints.front(), "name (the neck's joints)");
    set(core::kUpperNeck, head, "name (the head's base)");
  } else {
    set(core::kLowerNeck, collar, "between: one neck bone, a third up it", head, 0.333f);
    set(core::kUpperNeck, collar, "between: one neck bone, two thirds up it", head, 0.667f);
  }
  set(core::kCollar, collar, neck_path.size() >= 3 ? "the neck's base" : "the chest (the head hangs off it)");

  // Spine: the distinct points from the hips up to the collar, collar excluded.
  std::vector<int> interior;
  for (int j : s.path(pelvis, chest)) {
    if (j == pelvis || s.same_place(j, pelvis) || s.same_place(j, collar)) continue;
    if (!interior.empty() && s.same_place(j, interior.back())) continue;
    interior.push_back(j);
  }
  set(core::kPelvis, pelvis, "where the legs meet");
  if (interior.size() >= 2) {
    set(core::kLowerSpine, interior.front(), "the spine's first joint");
    set(core::kUpperSpine, interior.back(), "the spine's last joint below the neck");
  } else if (interior.size() == 1) {
    // One spine joint: the longer of its two segments gets the other standard joint.
    const int i0 = interior[0];
    if (glm::distance(s.P(pelvis), s.P(i0)) >= glm::distance(s.P(i0), s.P(collar)) || !s.is_ancestor(i0, collar)) {
      set(core::kLowerSpine, pelvis, "between: one spine joint, half way up to it", i0, 0.5f);
      set(core::kUpperSpine, i0, "the spine's only joint");
    } else {
      set(core::kLowerSpine, i0, "the spine's only joint");
      set(core::kUpperSpine, i0, "between: one spine joint, half way from it to the collar", collar, 0.5f);
    }
  } else {
    set(core::kLowerSpine, pelvis, "between: no spine joint, a third up to the collar", collar, 0.333f);
    set(core::kUpperSpine, pelvis, "between: no spine joint, two thirds up to the collar", collar, 0.667f);
  }

  // Legs and arms; the hand's end is a child beyond the wrist (the middle finger's base,
  // else the child reaching farthest), else a point added along the forearm.
  for (int side = 0; side < 2; ++side) {
    const int* l = leg[side];
    const int* a = arm[side];
    set(side ? core::kRightHip : core::kLeftHip, l[0], "name");
    set(side ? core::kRightKnee : core::kLeftKnee, l[1], "name");
    set(side ? core::kRightFoot : core::kLeftFoot, l[2],
        foot_by_name[side] ? "name" : "the shin's child reaching farthest (no foot by name below the shin)");
    set(side ? core::kRightShoulder : core::kLeftShoulder, a[0], "name");
    set(side ? core::kRightElbow : core::kLeftElbow, a[1], "name");
    set(side ? core::kRightHandDummy : core::kLeftHandDummy, a[2],
        hand_by_name[side] ? "name (the wrist)" : "the forearm's child reaching farthest (no hand by name below it)");
    int end = -1;
    std::string end_by;
    // Children of the wrist, and below a child at the wrist's own place (cgspeed's
    // LeftFingerBase), that lie beyond it.
    std::vector<int> beyond;
    for (int c : s.children[static_cast<size_t>(a[2])]) {
      if (!s.same_place(c, a[2])) {
        beyond.push_back(c);
        continue;
      }
      for (int g : s.children[static_cast<size_t>(c)])
        if (!s.same_place(g, a[2])) beyond.push_back(g);
    }
    for (int c : beyond)
      if (lower(s.name(c)).find("middle") != std::string::npos || lower(s.name(c)).find("mid") != std::string::npos)
        end = c, end_by = "the middle finger's base";
    if (end < 0) {
      static const char* const kThumb[] = {"thumb"};
      for (int c : beyond)
        if (!s.name_has_any(c, kThumb, 1) && (end < 0 || s.reach(c) > s.reach(end))) end = c;
      if (end >= 0) end_by = "the wrist's child reaching farthest";
    }
    if (end < 0) {
      end = add_point(s.name(a[2]) + " (end added)", a[2], a[1], 0.3f * glm::distance(s.P(a[1]), s.P(a[2])));
      end_by = "added along the forearm (nothing beyond the wrist)";
    }
    set(side ? core::kRightHand : core::kLeftHand, end, end_by);
  }

  out.how = "built from the names (hips " + s.quoted(pelvis) + ", chest " + s.quoted(chest) + ", neck " +
            s.quoted(collar) + ", head " + s.quoted(head) + " by " + head_by + ", head top " + point_name(top) +
            "); sides by name";
  return out;
}

}  // namespace s2m::indexer
