// A name map built for a humanoid skeleton that no shipped map fits (name_map.h,
// build_name_map): the hierarchy and rest pose find the hips, chest, legs, arms and
// neck; names, where they tell, place the joints on each limb and give the sides.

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

// Parts a leading "l"/"r" may be glued to ("lfemur", "RHipJoint", "rhand").
bool is_part_word(const std::string& w) {
  static const std::set<std::string> kParts = {
      "hip",      "hipjoint", "femur",    "tibia",   "foot",   "toes",    "toe",        "clavicle", "humerus",
      "radius",   "wrist",    "hand",     "fingers", "thumb",  "upleg",   "leg",        "arm",      "forearm",
      "shoulder", "knee",     "ankle",    "elbow",   "collar", "thigh",   "calf",       "shin",     "upperarm",
      "lowerarm", "upperleg", "lowerleg", "uparm",   "loarm",  "toebase", "fingerbase", "handthumb"};
  return kParts.count(w) > 0;
}

int token_side(const std::string& t) {
  if (t == "left" || t == "l" || t == "lt") return 0;
  if (t == "right" || t == "r" || t == "rt") return 1;
  return -1;
}

std::string without_digits(const std::string& s) {
  std::string out;
  for (char c : s)
    if (!std::isdigit(static_cast<unsigned char>(c))) out += c;
  return out;
}

// Names of the joints a limb is placed by (ChosenMap::how says when they decided).
const std::set<std::string> kThigh = {"upleg", "upperleg", "thigh", "femur", "hip", "legupper", "uleg"};
const std::set<std::string> kKnee = {"leg",  "lowerleg", "loleg",    "calf", "shin",
                                     "knee", "tibia",    "leglower", "lleg", "lowleg"};
const std::set<std::string> kFoot = {"foot", "ankle"};
const std::set<std::string> kUpperArm = {"arm", "upperarm", "uparm", "humerus", "shoulder", "armupper"};
const std::set<std::string> kForearm = {"forearm", "lowerarm", "loarm", "elbow",
                                        "radius",  "armlower", "ulna",  "lowarm"};
const std::set<std::string> kWrist = {"hand", "wrist"};

struct Builder {
  const RawSkeleton& sk;
  std::vector<glm::vec3> pos;
  std::vector<std::vector<int>> children;
  std::vector<glm::vec3> sub_min, sub_max;  // bounding box of each joint's subtree, rest pose
  float height = 0;
  std::string why;
  std::string how;

  explicit Builder(const RawSkeleton& s) : sk(s) {
    pos = rest_positions(sk);
    const size_t n = sk.joints.size();
    children.resize(n);
    sub_min = pos;
    sub_max = pos;
    for (size_t i = n; i-- > 1;) {
      const int p = sk.joints[i].parent;
      children[static_cast<size_t>(p)].insert(children[static_cast<size_t>(p)].begin(), static_cast<int>(i));
      sub_min[static_cast<size_t>(p)] = glm::min(sub_min[static_cast<size_t>(p)], sub_min[i]);
      sub_max[static_cast<size_t>(p)] = glm::max(sub_max[static_cast<size_t>(p)], sub_max[i]);
    }
    if (n > 0) height = sub_max[0].y - sub_min[0].y;
  }

  const std::string& name(int j) const { return sk.joints[static_cast<size_t>(j)].name; }
  std::string quoted(int j) const { return "\"" + name(j) + "\""; }

  // From `start`, the child that maximises score() at each step, down to a leaf.
  template <class Score>
  std::vector<int> chain(int start, Score score) const {
    std::vector<int> c = {start};
    for (int j = start; !children[static_cast<size_t>(j)].empty();) {
      int best = -1;
      float best_score = 0;
      for (int k : children[static_cast<size_t>(j)])
        if (best < 0 || score(k) > best_score) best = k, best_score = score(k);
      c.push_back(best);
      j = best;
    }
    return c;
  }

  // The chain without points that coincide with the one before them (zero-length bones
  // such as CMU's LowerBack or a zero end site); the first of coincident points stays.
  std::vector<int> distinct(const std::vector<int>& c) const {
    std::vector<int> out;
    for (int j : c)
      if (out.empty() ||
          glm::distance(pos[static_cast<size_t>(j)], pos[static_cast<size_t>(out.back())]) > 1e-3f * height)
        out.push_back(j);
    return out;
  }

  // Side the names on a chain mark (the majority), or -1.
  int chain_side(const std::vector<int>& c) const {
    int votes[2] = {0, 0};
    for (int j : c)
      if (const int s = name_side(name(j), nullptr); s >= 0) ++votes[s];
    if (votes[0] == votes[1]) return -1;
    return votes[0] > votes[1] ? 0 : 1;
  }

  std::string part(int j) const {
    std::string p;
    name_side(name(j), &p);
    return without_digits(p);
  }

  // Three points on a limb chain: upper (hip, shoulder), middle (knee, elbow), lower
  // (ankle, wrist); by name when the names tell and the skeleton's points are joint
  // origins (BVH, FBX), else the two longest consecutive bones. `after` is how many
  // points must follow the lower one (the arm needs its hand). False when the chain is
  // too short.
  bool place_limb(const std::vector<int>& c, const std::set<std::string>& upper, const std::set<std::string>& middle,
                  const std::set<std::string>& lower, int after, int out[3], bool& by_name) const {
    const bool origins = !sk.joints[0].carried_by_own_rotation;
    if (origins) {
      int m = -1, u = -1, l = -1;
      for (size_t i = 0; i < c.size() && m < 0; ++i)
        if (middle.count(part(c[i]))) m = static_cast<int>(i);
      for (int i = 0; i < m; ++i)
        if (upper.count(part(c[static_cast<size_t>(i)]))) u = i;
      for (size_t i = static_cast<size_t>(std::max(m, 0)) + 1; m >= 0 && i < c.size() && l < 0; ++i)
        if (lower.count(part(c[i]))) l = static_cast<int>(i);
      if (u >= 0 && m >= 0 && l >= 0 && l + after < static_cast<int>(c.size())) {
        out[0] = c[static_cast<size_t>(u)], out[1] = c[static_cast<size_t>(m)], out[2] = c[static_cast<size_t>(l)];
        by_name = true;
        return true;
      }
    }
    const int last = static_cast<int>(c.size()) - 3 - after;  // the first of the two bones
    if (last < 0) return false;
    int best = 0;
    float best_len = -1;
    for (int i = 0; i <= last; ++i) {
      const float len = glm::distance(pos[static_cast<size_t>(c[i])], pos[static_cast<size_t>(c[i + 1])]) +
                        glm::distance(pos[static_cast<size_t>(c[i + 1])], pos[static_cast<size_t>(c[i + 2])]);
      if (len > best_len) best = i, best_len = len;
    }
    out[0] = c[static_cast<size_t>(best)], out[1] = c[static_cast<size_t>(best + 1)],
    out[2] = c[static_cast<size_t>(best + 2)];
    by_name = false;
    return true;
  }
};

}  // namespace

int name_side(const std::string& name, std::string* part) {
  std::string n = name;
  if (const size_t colon = n.rfind(':'); colon != std::string::npos) n = n.substr(colon + 1);
  if (lower(n.substr(0, 9)) == "mixamorig") n = n.substr(9);  // "mixamorig_Hips", "mixamorigHips"
  // Tokens at separators and lower-to-upper case changes ("LeftUpLeg" -> left, up, leg).
  std::vector<std::string> tokens;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) tokens.push_back(cur);
    cur.clear();
  };
  for (size_t i = 0; i < n.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(n[i]);
    if (c == '_' || c == '.' || c == '-' || c == ' ' || c == '|') {
      flush();
      continue;
    }
    if (std::isupper(c) && i > 0 && std::islower(static_cast<unsigned char>(n[i - 1]))) flush();
    cur += static_cast<char>(std::tolower(c));
  }
  flush();
  int side = -1;
  if (tokens.size() >= 2) {
    if ((side = token_side(tokens.front())) >= 0) {
      tokens.erase(tokens.begin());
    } else if ((side = token_side(tokens.back())) >= 0) {
      tokens.pop_back();
    }
  }
  if (side < 0 && !tokens.empty()) {
    std::string& t = tokens.front();
    if (t.rfind("left", 0) == 0 && t.size() > 4) {
      side = 0, t = t.substr(4);
    } else if (t.rfind("right", 0) == 0 && t.size() > 5) {
      side = 1, t = t.substr(5);
    } else if ((t[0] == 'l' || t[0] == 'r') && t.size() > 1 && is_part_word(without_digits(t.substr(1)))) {
      side = t[0] == 'l' ? 0 : 1, t = t.substr(1);
    }
  }
  if (part) {
    part->clear();
    for (const std::string& t : tokens) *part += t;
  }
  return side;
}

std::optional<ChosenMap> build_name_map(const RawSkeleton& sk, std::string* why_not) {
  auto fail = [&](const std::string& why) -> std::optional<ChosenMap> {
    if (why_not) *why_not = why;
    return std::nullopt;
  };
  if (sk.joints.size() < 10) return fail("it has " + std::to_string(sk.joints.size()) + " joints");
  Builder b(sk);
  const float h = b.height;
  if (!(h > 0)) return fail("its rest pose has no height");
  const auto& pos = b.pos;
  auto P = [&](int j) { return pos[static_cast<size_t>(j)]; };
  auto kids = [&](int j) -> const std::vector<int>& { return b.children[static_cast<size_t>(j)]; };

  // Hips: the first joint with two chains going down (legs) and one going up (spine).
  int hips = -1, spine = -1;
  std::vector<int> legs;
  for (size_t j = 0; j < sk.joints.size() && hips < 0; ++j) {
    std::vector<int> down;
    int up = -1;
    for (int k : b.children[j]) {
      if (b.sub_min[static_cast<size_t>(k)].y < pos[j].y - 0.25f * h) down.push_back(k);
      if (b.sub_max[static_cast<size_t>(k)].y > pos[j].y + 0.25f * h &&
          (up < 0 || b.sub_max[static_cast<size_t>(k)].y > b.sub_max[static_cast<size_t>(up)].y))
        up = k;
    }
    if (down.size() >= 2 && up >= 0) {
      hips = static_cast<int>(j), spine = up;
      std::sort(down.begin(), down.end(), [&](int a, int c) {
        return b.sub_min[static_cast<size_t>(a)].y < b.sub_min[static_cast<size_t>(c)].y;
      });
      legs = {down[0], down[1]};
    }
  }
  if (hips < 0)
    return fail(
        "no joint has two chains going down and one going up in the rest pose, as hips do (is the rest pose "
        "a figure standing with y up?)");

  // Chest: up the spine, the first joint with two chains reaching far out horizontally in
  // opposite directions (arms). Only "up" is assumed (y): the figure may face anywhere.
  auto horizontal = [](glm::vec3 v) { return glm::vec3(v.x, 0.0f, v.z); };
  auto subtree = [&](int k, auto&& visit) {
    std::vector<int> todo = {k};
    while (!todo.empty()) {
      const int j = todo.back();
      todo.pop_back();
      visit(j);
      for (int c : kids(j)) todo.push_back(c);
    }
  };
  // The horizontal offset from `o` of the subtree's point farthest out.
  auto farthest = [&](int k, glm::vec3 o) {
    glm::vec3 best(0.0f);
    subtree(k, [&](int j) {
      const glm::vec3 d = horizontal(P(j) - o);
      if (glm::length(d) > glm::length(best)) best = d;
    });
    return best;
  };
  auto reach = [&](int k, glm::vec3 dir) {
    float best = -INFINITY;
    subtree(k, [&](int j) { best = std::max(best, glm::dot(P(j), dir)); });
    return best;
  };
  int chest = -1, arm[2] = {-1, -1};
  glm::vec3 arm_dir[2];
  for (int c = spine; c >= 0 && chest < 0;) {
    std::vector<std::pair<int, glm::vec3>> out_far;
    for (int k : kids(c))
      if (const glm::vec3 d = farthest(k, P(c)); glm::length(d) > 0.15f * h) out_far.push_back({k, d});
    float best = 0;
    for (size_t x = 0; x < out_far.size(); ++x)
      for (size_t y = x + 1; y < out_far.size(); ++y) {
        const glm::vec3 &dx = out_far[x].second, &dy = out_far[y].second;
        const float lx = glm::length(dx), ly = glm::length(dy);
        if (glm::dot(dx, dy) < -0.5f * lx * ly && lx + ly > best) {
          best = lx + ly, chest = c;
          arm[0] = out_far[x].first, arm[1] = out_far[y].first;
          arm_dir[0] = dx / lx, arm_dir[1] = dy / ly;
        }
      }
    if (chest >= 0) break;
    int next = -1;
    for (int k : kids(c))
      if (next < 0 || b.sub_max[static_cast<size_t>(k)].y > b.sub_max[static_cast<size_t>(next)].y) next = k;
    c = next;
  }
  if (chest < 0)
    return fail("no joint up the spine from " + b.quoted(hips) + " has chains going left and right (arms)");
  int neck = -1;
  for (int k : kids(chest))
    if (k != arm[0] && k != arm[1] && b.sub_max[static_cast<size_t>(k)].y > P(chest).y + 0.02f * h &&
        (neck < 0 || b.sub_max[static_cast<size_t>(k)].y > b.sub_max[static_cast<size_t>(neck)].y))
      neck = k;
  if (neck < 0) return fail("the chest " + b.quoted(chest) + " has no chain going up (neck and head)");

  // Main chains: legs to their lowest point, arms to their farthest, the neck to its top.
  std::vector<int> leg_chain[2], arm_chain[2];
  for (int i = 0; i < 2; ++i) {
    leg_chain[i] =
        b.distinct(b.chain(legs[static_cast<size_t>(i)], [&](int k) { return -b.sub_min[static_cast<size_t>(k)].y; }));
    arm_chain[i] = b.distinct(b.chain(arm[i], [&](int k) { return reach(k, arm_dir[i]); }));
  }
  const std::vector<int> neck_chain =
      b.distinct(b.chain(neck, [&](int k) { return b.sub_max[static_cast<size_t>(k)].y; }));

  // Sides: by name when both chains of a pair say different sides, else by the rest
  // pose: the figure faces where its feet point (their chains' ends, across the arms'
  // line), and its left is up x forward (+x when it faces +z).
  glm::vec3 forward(0.0f);
  for (const auto& c : leg_chain) forward += horizontal(P(c.back()) - P(c.front()));
  forward -= glm::dot(forward, arm_dir[0]) * arm_dir[0];
  std::string facing = "the feet";
  if (glm::length(forward) < 0.02f * h) forward = glm::vec3(0, 0, 1), facing = "+z (the feet point nowhere)";
  const glm::vec3 left = glm::cross(glm::vec3(0, 1, 0), glm::normalize(forward));
  std::string sides_by;
  auto order = [&](std::vector<int>* pair, bool first_is_left_by_pose, const char* what) {
    const int s0 = b.chain_side(pair[0]), s1 = b.chain_side(pair[1]);
    if (s0 >= 0 && s1 >= 0 && s0 != s1) {
      if (s0 == 1) std::swap(pair[0], pair[1]);
      sides_by += std::string(sides_by.empty() ? "" : ", ") + what + " by name";
    } else {
      if (!first_is_left_by_pose) std::swap(pair[0], pair[1]);
      sides_by += std::string(sides_by.empty() ? "" : ", ") + what + " by the rest pose (facing " + facing + ")";
    }
  };
  auto mean_left = [&](const std::vector<int>& c) {
    float x = 0;
    for (int j : c) x += glm::dot(P(j), left);
    return x / static_cast<float>(c.size());
  };
  order(leg_chain, mean_left(leg_chain[0]) >= mean_left(leg_chain[1]), "legs");
  order(arm_chain, mean_left(arm_chain[0]) >= mean_left(arm_chain[1]), "arms");

  ChosenMap out;
  out.built = true;
  out.map.name = "auto";
  auto set = [&](int joint, int from, int toward = -1, float at = 0.0f) {
    out.resolved[static_cast<size_t>(joint)] = {from, toward, at};
    MapPoint& m = out.map.joints[static_cast<size_t>(joint)];
    m.from = b.name(from);
    m.toward = toward >= 0 ? b.name(toward) : "";
    m.at = at;
  };

  // Legs and arms.
  std::string legs_by, arms_by;
  for (int s = 0; s < 2; ++s) {
    int p[3];
    bool by_name = false;
    if (!b.place_limb(leg_chain[s], kThigh, kKnee, kFoot, 0, p, by_name))
      return fail("the " + std::string(s ? "right" : "left") + " leg from " + b.quoted(leg_chain[s][0]) +
                  " has fewer than 3 joints");
    set(s ? core::kRightHip : core::kLeftHip, p[0]);
    set(s ? core::kRightKnee : core::kLeftKnee, p[1]);
    set(s ? core::kRightFoot : core::kLeftFoot, p[2]);
    legs_by =
        by_name ? "by name (" + b.name(p[0]) + ", " + b.name(p[1]) + ", " + b.name(p[2]) + ")" : "by bone lengths";
    if (!b.place_limb(arm_chain[s], kUpperArm, kForearm, kWrist, 1, p, by_name))
      return fail("the " + std::string(s ? "right" : "left") + " arm from " + b.quoted(arm_chain[s][0]) +
                  " needs a shoulder, elbow, wrist and a hand beyond the wrist");
    const auto& c = arm_chain[s];
    const int hand = c[static_cast<size_t>(std::find(c.begin(), c.end(), p[2]) - c.begin() + 1)];
    set(s ? core::kRightShoulder : core::kLeftShoulder, p[0]);
    set(s ? core::kRightElbow : core::kLeftElbow, p[1]);
    set(s ? core::kRightHandDummy : core::kLeftHandDummy, p[2]);
    set(s ? core::kRightHand : core::kLeftHand, hand);
    arms_by =
        by_name ? "by name (" + b.name(p[0]) + ", " + b.name(p[1]) + ", " + b.name(p[2]) + ")" : "by bone lengths";
  }

  // Spine: pelvis at the hips, the collar at the neck's base, the two spine joints between.
  const int collar = neck_chain[0];
  std::vector<int> path;  // chest up to (not including) the hips
  for (int j = chest; j != hips; j = sk.joints[static_cast<size_t>(j)].parent) path.push_back(j);
  path.push_back(hips);
  std::reverse(path.begin(), path.end());
  std::vector<int> interior = b.distinct(path);
  interior.erase(interior.begin());  // the hips
  while (!interior.empty() && glm::distance(P(interior.back()), P(collar)) <= 1e-3f * h) interior.pop_back();
  set(core::kPelvis, hips);
  set(core::kCollar, collar);
  if (interior.size() >= 2) {
    set(core::kLowerSpine, interior.front());
    set(core::kUpperSpine, interior.back());
  } else if (interior.size() == 1) {
    set(core::kLowerSpine, hips, interior[0], 0.5f);
    set(core::kUpperSpine, interior[0]);
  } else {
    set(core::kLowerSpine, hips, collar, 0.333f);
    set(core::kUpperSpine, hips, collar, 0.667f);
  }

  // Neck: collar, neck joints, the head's base (named "head", else the point below the
  // top), the head's top (the chain's end).
  const size_t m = neck_chain.size() - 1;
  if (m == 0) return fail("the neck " + b.quoted(collar) + " has no joint or end site above it");
  const int top = neck_chain[m];
  size_t base = m >= 2 ? m - 1 : 1;
  for (size_t i = 1; i < m; ++i)
    if (b.part(neck_chain[i]) == "head") base = i;
  set(core::kHead, top);
  if (base >= 2) {
    set(core::kLowerNeck, neck_chain[1]);
    set(core::kUpperNeck, neck_chain[base]);
  } else {
    // One neck bone (Mixamo, Unity, Unreal): the two neck joints a third and two thirds up it.
    set(core::kLowerNeck, collar, neck_chain[base], 0.333f);
    set(core::kUpperNeck, collar, neck_chain[base], 0.667f);
  }

  out.how = "built from the hierarchy (hips " + b.quoted(hips) + ", chest " + b.quoted(chest) + ", neck " +
            b.quoted(collar) + ", head top " + b.quoted(top) + "); legs placed " + legs_by + ", arms " + arms_by +
            "; sides: " + sides_by;
  return out;
}

}  // namespace s2m::indexer
