// The stroke reader on hand-drawn figures (engine/sketch/query.h: read_parts, fit_limb,
// extract_skeleton): elbows and knees under wobble, parts in any drawing order.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>
#include <glm/trigonometric.hpp>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "core/database.h"
#include "core/error.h"
#include "engine/sketch/query.h"
#include "eval/draw_model.h"
#include "tests/hand_drawn.h"
#include "tests/test_util.h"

namespace s2m::engine {
namespace {

using testing::TrueFigure;
using testing::TrueLimb;

// ---- Elbows and knees ----

struct ElbowErrors {
  double midpoint_mean = 0;  // always halfway along (the bone-length ratio alone)
  double new_mean = 0, new_max = 0;
  int straight = 0;  // strokes fit_limb called straight
};

// Mean distance of the found elbows and knees to the true ones, as a fraction of the
// figure's height, over the limbs of `figures` random figures.
ElbowErrors measure_elbows(uint32_t seed, int figures, float min_bend_deg, float max_bend_deg) {
  std::mt19937 rng(seed);
  ElbowErrors e;
  int n = 0;
  for (int f = 0; f < figures; ++f) {
    const TrueFigure fig = testing::random_figure(rng, min_bend_deg, max_bend_deg);
    for (const TrueLimb& l : fig.limbs) {
      const std::vector<glm::vec2> stroke = testing::draw_through({l.root, l.mid, l.end}, testing::kWobble, rng);
      const LimbFit fit = fit_limb(stroke);
      const double err = glm::distance(fit.joint, l.mid) / fig.height;
      e.midpoint_mean += glm::distance(point_along(stroke, 0.5f), l.mid) / fig.height;
      e.new_mean += err;
      e.new_max = std::max(e.new_max, err);
      e.straight += !fit.bent;
      ++n;
    }
  }
  e.midpoint_mean /= n;
  e.new_mean /= n;
  return e;
}

// Clean strokes through shoulder, elbow, hand with the elbow halfway and a turn of `deg`.
std::vector<glm::vec2> clean_limb(float deg) {
  const TrueLimb l = testing::make_limb({100, 100}, 60, 60, 0.3f, deg * 3.14159265f / 180);
  std::mt19937 rng(1);  // spacing only: no wobble
  return testing::draw_through({l.root, l.mid, l.end}, 0, rng);
}

TEST(StrokeReaderTest, AStrokeBendsWhenTwoSegmentsFitItClearlyBetter) {
  // kMinBendGain is what a clean 20-degree bend gains: 15 degrees is straight, 25 bent.
  EXPECT_FALSE(fit_limb(clean_limb(15)).bent);
  EXPECT_TRUE(fit_limb(clean_limb(25)).bent);
  EXPECT_TRUE(fit_limb(clean_limb(-90)).bent);
  const LimbFit bent = fit_limb(clean_limb(60));
  EXPECT_LT(glm::distance(bent.joint, testing::make_limb({100, 100}, 60, 60, 0.3f, 60 * 3.14159265f / 180).mid), 1.0f);
  EXPECT_NEAR(bent.at, 0.5f, 1.0f / 64);
  // Straight and wobbling by 1% of the canvas: straight, the joint halfway along.
  std::mt19937 rng(3);
  int straight = 0;
  for (int i = 0; i < 200; ++i) {
    const TrueLimb l = testing::make_limb({400, 300}, 60, 60, 0.01f * static_cast<float>(i), 0);
    const LimbFit fit = fit_limb(testing::draw_through({l.root, l.end}, testing::kWobble, rng));
    straight += !fit.bent;
    if (!fit.bent) {
      EXPECT_LT(glm::distance(fit.joint, l.mid), 2 * testing::kWobble) << i;
    }
  }
  EXPECT_GE(straight, 190) << "straight wobbly strokes read as bent";
}

// Limbs drawn through known joints with 1%-of-canvas wobble (tests/hand_drawn.h), 100
// figures (400 limbs) per range of bends, seed 7. The wobble alone keeps the drawn line
// 1.1-1.3% of the figure's height from the true elbow, and no reading of the line can
// undo a wobble as long as the limb's own bend: the bound, 3%, sits above that floor.
// Where limbs fold, the fit finds the elbow the bone-length ratio (halfway) misses. The
// elbow at the sharpest turn, which the fit replaced, was 4-7% off on mildly bent limbs
// (docs/accuracy.md, what was tried).
TEST(StrokeReaderTest, ElbowsAndKneesLandNearTheDrawnJointsDespiteWobble) {
  for (auto [lo, hi] : {std::pair{0.0f, 30.0f}, {30.0f, 90.0f}, {90.0f, 150.0f}}) {
    const ElbowErrors e = measure_elbows(7, 100, lo, hi);
    EXPECT_LT(e.new_mean, 0.03) << lo << "-" << hi << " degrees";
    EXPECT_LT(e.new_max, 0.15) << lo << "-" << hi << " degrees";
    if (hi > 90) {  // where the bone-length ratio fails
      EXPECT_LT(e.new_mean, 0.85 * e.midpoint_mean) << lo << "-" << hi << " degrees";
    }
  }
}

// ---- Reading parts ----

using nlohmann::json;

// The standard joints a limb's stroke gives (dummy -1 for legs), or all -1.
struct LimbJoints {
  int root, mid, dummy, end;
};
LimbJoints joints_of(Part p) {
  switch (p) {
    case Part::kLeftArm: return {core::kLeftShoulder, core::kLeftElbow, core::kLeftHandDummy, core::kLeftHand};
    case Part::kRightArm: return {core::kRightShoulder, core::kRightElbow, core::kRightHandDummy, core::kRightHand};
    case Part::kLeftLeg: return {core::kLeftHip, core::kLeftKnee, -1, core::kLeftFoot};
    case Part::kRightLeg: return {core::kRightHip, core::kRightKnee, -1, core::kRightFoot};
    default: return {-1, -1, -1, -1};
  }
}

// The strokes of one figure by role: 0 spine (pelvis to collar), 1 head (a circle, or a
// line from the collar to the top of the head), 2 left arm, 3 right arm, 4 left leg,
// 5 right leg; limbs from root to end.
struct DrawnFigure {
  TrueFigure fig;
  bool open_head = false;
  std::array<std::vector<glm::vec2>, 6> strokes;
};

float distance_to_segment(const glm::vec2& p, const glm::vec2& a, const glm::vec2& b) {
  const float t = std::clamp(glm::dot(p - a, b - a) / glm::dot(b - a, b - a), 0.0f, 1.0f);
  return glm::distance(p, a + t * (b - a));
}

// Whether a drawing of the figure says what each stroke is, either way round: hands and
// feet end well away from where their limbs start (a stroke with both ends near the
// collar keeps its drawn direction: a hand on the chest), and with an open head no arm
// runs up along the head's line (it would look as much a head as the head does).
bool is_clear(const TrueFigure& f, bool open_head) {
  const float spine = glm::distance(f.pelvis, f.collar);
  for (int l = 0; l < 4; ++l) {
    const TrueLimb& t = f.limbs[l];
    if (glm::distance(t.end, l < 2 ? f.collar : f.pelvis) <= 0.4f * spine) return false;
    if (open_head && l < 2 && distance_to_segment(t.mid, f.collar, f.head_top) < 0.25f * spine) return false;
  }
  return true;
}

// A random clear figure, its six strokes drawn with wobble.
DrawnFigure draw_figure(uint32_t seed, bool open_head, float min_bend_deg = 40, float max_bend_deg = 120) {
  std::mt19937 rng(seed);
  DrawnFigure d;
  d.open_head = open_head;
  do {
    d.fig = testing::random_figure(rng, min_bend_deg, max_bend_deg);
  } while (!is_clear(d.fig, open_head));
  d.strokes[0] = testing::draw_through({d.fig.pelvis, d.fig.collar}, testing::kWobble, rng);
  d.strokes[1] = open_head ? testing::draw_through({d.fig.collar, d.fig.head_top}, testing::kWobble, rng)
                           : testing::draw_circle(d.fig.head_centre, d.fig.head_radius, testing::kWobble, rng);
  for (int l = 0; l < 4; ++l) {
    const TrueLimb& t = d.fig.limbs[l];
    d.strokes[2 + l] = testing::draw_through({t.root, t.mid, t.end}, testing::kWobble, rng);
  }
  return d;
}

json points_json(const std::vector<glm::vec2>& p) {
  json a = json::array();
  for (const glm::vec2& x : p) a.push_back({x.x, x.y});
  return a;
}

// A query of one pose: the figure's strokes of the roles in `order`, in that order, the
// k-th reversed when bit k of `flips` is set, with "part" names[role] where given.
json drawing(const DrawnFigure& d, const std::vector<int>& order, unsigned flips,
             const std::array<const char*, 6>& names = {}) {
  json strokes = json::array();
  for (size_t k = 0; k < order.size(); ++k) {
    std::vector<glm::vec2> p = d.strokes[order[k]];
    if (flips >> k & 1) std::reverse(p.begin(), p.end());
    json s = {{"points", points_json(p)}};
    if (names[order[k]]) s["part"] = names[order[k]];
    strokes.push_back(s);
  }
  return {{"width", testing::kCanvasWidth}, {"height", testing::kCanvasHeight}, {"poses", {{{"strokes", strokes}}}}};
}

// Parts of an unnamed drawing: spine, head, and the first drawn arm (leg) is the left one.
std::vector<Part> expected_parts(const std::vector<int>& order) {
  std::vector<Part> parts;
  bool arm = false, leg = false;
  for (int role : order) {
    if (role == 0) parts.push_back(Part::kSpine);
    if (role == 1) parts.push_back(Part::kHead);
    if (role == 2 || role == 3) parts.push_back(std::exchange(arm, true) ? Part::kRightArm : Part::kLeftArm);
    if (role == 4 || role == 5) parts.push_back(std::exchange(leg, true) ? Part::kRightLeg : Part::kLeftLeg);
  }
  return parts;
}

// How far an elbow or knee may land from the true one in these checks, a fraction of
// the figure's height: the tail, not the mean (2%). Of 8,000 limbs bent 20 to 150
// degrees the worst was 0.134, a moderately bent knee whose wobble the fit took for the
// bend.
constexpr float kElbowTolerance = 0.15f;

// The skeleton's joints against the figure's, each stroke read as `parts` (drawing order).
std::string wrong_joints(const Sketch2D& s, const DrawnFigure& d, const std::vector<int>& order,
                         const std::vector<Part>& parts) {
  std::string out;
  const auto check = [&](int joint, const glm::vec2& want, float tol) {
    const glm::vec2 got(s.joints[joint].x, -s.joints[joint].y);  // back to canvas y-down
    if (s.present[joint] && glm::distance(got, want) <= tol) return;
    out += ' ';
    out += core::kJointName[joint];
    out += " off by " + std::to_string(glm::distance(got, want));
  };
  const TrueFigure& f = d.fig;
  check(core::kPelvis, f.pelvis, 1e-3f);
  check(core::kCollar, f.collar, 1e-3f);
  check(core::kLowerSpine, f.pelvis + (f.collar - f.pelvis) / 3.0f, 2 * testing::kWobble);
  check(core::kUpperSpine, f.pelvis + (f.collar - f.pelvis) * (2.0f / 3), 2 * testing::kWobble);
  for (size_t k = 0; k < order.size(); ++k) {
    if (order[k] == 1)
      check(core::kHead, d.open_head ? f.head_top : f.head_centre, d.open_head ? 1e-3f : 1.5f * testing::kWobble);
    if (order[k] < 2) continue;
    const LimbJoints j = joints_of(parts[k]);
    if (j.root < 0) continue;  // read as something else: the parts check says so
    const TrueLimb& t = f.limbs[order[k] - 2];
    check(j.root, t.root, 1e-3f);
    check(j.mid, t.mid, kElbowTolerance * f.height);
    check(j.end, t.end, 1e-3f);
    // The hand dummy two thirds of the way from the elbow to the hand, on the forearm.
    if (j.dummy >= 0) check(j.dummy, t.mid + 0.67f * (t.end - t.mid), kElbowTolerance * f.height);
  }
  return out;
}

// Reads the drawing and checks every stroke's part and every joint; "" when all agree.
std::string misread(const DrawnFigure& d, const std::vector<int>& order, unsigned flips) {
  const Query q = parse_query(drawing(d, order, flips), "q.json");
  const KeyPose& pose = q.poses[0];
  const std::vector<Part> want = expected_parts(order);
  std::string out;
  for (size_t k = 0; k < order.size(); ++k) {
    if (pose.strokes[k].part != want[k])
      out += " strokes[" + std::to_string(k) + "] read as part " +
             std::to_string(static_cast<int>(pose.strokes[k].part)) + ", drawn as " +
             std::to_string(static_cast<int>(want[k]));
    if (pose.strokes[k].part_given) out += " strokes[" + std::to_string(k) + "] says its part was given";
    std::vector<glm::vec2> drawn = d.strokes[order[k]];
    if (flips >> k & 1) std::reverse(drawn.begin(), drawn.end());
    if (pose.strokes[k].canvas_points != drawn) out += " strokes[" + std::to_string(k) + "] is not kept as drawn";
  }
  return out + wrong_joints(pose.skeleton, d, order, want);
}

std::string order_name(const std::vector<int>& order, unsigned flips) {
  std::string s = "roles drawn";
  for (size_t k = 0; k < order.size(); ++k) {
    s += ' ';
    s += std::to_string(order[k]);
    if (flips >> k & 1) s += 'r';  // reversed
  }
  return s;
}

TEST(StrokeReaderTest, ReadsEveryDrawingOrderInEitherDirection) {
  // Three figures (closed head, open head), all 720 orders of their six strokes, each with
  // a seeded choice of reversed strokes; the guided order also with all 64.
  for (auto [seed, open_head] : {std::pair{11u, false}, {12u, true}, {13u, false}}) {
    const DrawnFigure d = draw_figure(seed, open_head);
    std::mt19937 rng(seed);
    std::vector<int> order = {0, 1, 2, 3, 4, 5};
    for (unsigned flips = 0; flips < 64; ++flips) EXPECT_EQ(misread(d, order, flips), "") << order_name(order, flips);
    do {
      const unsigned flips = rng() & 63;
      EXPECT_EQ(misread(d, order, flips), "") << "figure " << seed << ", " << order_name(order, flips);
    } while (std::next_permutation(order.begin(), order.end()));
  }
}

TEST(StrokeReaderTest, ReadsRandomFiguresInRandomOrders) {
  // 300 figures, bends of 20 to 150 degrees, closed and open heads, a random order and
  // random directions each: every part and joint right.
  std::mt19937 rng(5);
  for (uint32_t seed = 100; seed < 400; ++seed) {
    const DrawnFigure d = draw_figure(seed, seed % 3 == 0, 20, 150);
    std::vector<int> order = {0, 1, 2, 3, 4, 5};
    std::shuffle(order.begin(), order.end(), rng);
    const unsigned flips = rng() & 63;
    EXPECT_EQ(misread(d, order, flips), "") << "figure " << seed << ", " << order_name(order, flips);
  }
}

TEST(StrokeReaderTest, AFigureWithoutAHeadHasItsCollarAtTheUpperEnd) {
  // Five strokes in all 120 orders: the spine's upper end is the collar, arms attach there.
  for (uint32_t seed : {21u, 22u}) {
    const DrawnFigure d = draw_figure(seed, false);
    std::mt19937 rng(seed);
    std::vector<int> order = {0, 2, 3, 4, 5};
    do {
      const unsigned flips = rng() & 31;
      EXPECT_EQ(misread(d, order, flips), "") << "figure " << seed << ", " << order_name(order, flips);
    } while (std::next_permutation(order.begin(), order.end()));
    const Query q = parse_query(drawing(d, {0, 2, 3, 4, 5}, 0), "q.json");
    EXPECT_FALSE(q.poses[0].skeleton.present[core::kHead]);
  }
}

TEST(StrokeReaderTest, AnOpenHeadIsTheShortStrokeOnTopAndACircleItsOutline) {
  // The same figure with its head drawn both ways, in a few orders: the open line's far
  // end is the top of the head, the circle's centre the head.
  for (bool open_head : {true, false}) {
    const DrawnFigure d = draw_figure(31, open_head);
    for (const std::vector<int>& order :
         {std::vector<int>{1, 0, 2, 3, 4, 5}, {5, 4, 3, 2, 1, 0}, {2, 1, 4, 0, 3, 5}, {3, 5, 0, 2, 4, 1}}) {
      EXPECT_EQ(misread(d, order, 0b101010), "")
          << (open_head ? "open head, " : "closed head, ") << order_name(order, 0b101010);
      const Query q = parse_query(drawing(d, order, 0b101010), "q.json");
      const Sketch2D& s = q.poses[0].skeleton;
      const glm::vec2 head(s.joints[core::kHead].x, -s.joints[core::kHead].y);
      EXPECT_LT(glm::distance(head, open_head ? d.fig.head_top : d.fig.head_centre),
                open_head ? 1e-3f : 1.5f * testing::kWobble);
    }
  }
}

TEST(StrokeReaderTest, NamedPartsAreKeptAndTheRestTakeTheFreeOnes) {
  const DrawnFigure d = draw_figure(41, false);
  // Drawn left leg, left arm, spine, right leg, head, right arm; the right arm named
  // "left_arm" (kept: the matcher tries both labellings), the right leg only "leg",
  // the head "head". The unnamed arm takes the free side, right; the unnamed leg, drawn
  // before the bare "leg", takes left.
  const std::vector<int> order = {4, 2, 0, 5, 1, 3};
  const json q = drawing(d, order, 0b010101, {nullptr, "head", nullptr, "left_arm", nullptr, "leg"});
  const KeyPose pose = parse_query(q, "q.json").poses[0];
  const std::vector<Part> want = {Part::kLeftLeg,  Part::kRightArm, Part::kSpine,
                                  Part::kRightLeg, Part::kHead,     Part::kLeftArm};
  const bool given[] = {false, false, false, true, true, true};
  for (size_t k = 0; k < order.size(); ++k) {
    EXPECT_EQ(pose.strokes[k].part, want[k]) << "strokes[" << k << "]";
    EXPECT_EQ(pose.strokes[k].part_given, given[k]) << "strokes[" << k << "]";
  }
  EXPECT_EQ(wrong_joints(pose.skeleton, d, order, want), "");
  // Everything named: the names decide, whatever the geometry says.
  const json all = drawing(d, {0, 1, 2, 3, 4, 5}, 0, {"spine", "head", "right_arm", "left_arm", "leg", "leg"});
  const KeyPose named = parse_query(all, "q.json").poses[0];
  EXPECT_EQ(named.strokes[2].part, Part::kRightArm);
  EXPECT_EQ(named.strokes[3].part, Part::kLeftArm);
  EXPECT_EQ(named.strokes[4].part, Part::kLeftLeg);
  EXPECT_EQ(named.strokes[5].part, Part::kRightLeg);
  for (const Stroke& s : named.strokes) EXPECT_TRUE(s.part_given);
}

// The parts of the drawing order the reader replaced: strokes without "part" took the
// next free one of spine, head, arm, arm, leg, leg; a bare "arm" ("leg") the left side
// when free.
std::vector<Part> guided_order_parts(const json& strokes) {
  const Part order[] = {Part::kSpine, Part::kHead, Part::kLeftArm, Part::kRightArm, Part::kLeftLeg, Part::kRightLeg};
  bool used[6] = {};
  std::vector<Part> parts;
  size_t next = 0;
  for (const json& s : strokes) {
    Part p;
    if (!s.contains("part")) {
      while (used[next]) ++next;
      p = order[next];
    } else if (s["part"] == "arm" || s["part"] == "leg") {
      const int a = s["part"] == "arm" ? 2 : 4;
      p = used[a] ? order[a + 1] : order[a];
    } else {
      p = *parse_part(s["part"].get<std::string>());
    }
    used[static_cast<int>(p)] = true;
    parts.push_back(p);
  }
  return parts;
}

TEST(StrokeReaderTest, DrawingsInTheGuidedOrderReadAsBefore) {
  int poses = 0;
  for (const char* name : {"walk.json", "squat.json", "walk_with_hand_curve.json"}) {
    const std::string path = (testing::source_dir() / "data" / "sketches" / name).string();
    std::ifstream in(path);
    const json j = json::parse(in);
    const Query q = read_query(path);
    for (size_t i = 0; i < q.poses.size(); ++i) {
      const std::vector<Part> want = guided_order_parts(j["poses"][i]["strokes"]);
      ASSERT_EQ(q.poses[i].strokes.size(), want.size()) << name;
      for (size_t k = 0; k < want.size(); ++k) EXPECT_EQ(q.poses[i].strokes[k].part, want[k]) << name << " " << k;
      ++poses;
    }
  }
  EXPECT_EQ(poses, 3);
  // squat.json names no part: every stroke was recognised.
  // (The query is kept: a range-for over a member of a temporary would read freed memory.)
  const Query squat = read_query((testing::source_dir() / "data" / "sketches" / "squat.json").string());
  for (const Stroke& s : squat.poses[0].strokes) EXPECT_FALSE(s.part_given);
}

std::string error_of(const json& q) {
  try {
    parse_query(q, "query.json");
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(StrokeReaderTest, AStrokeLeavingTheSpineBelongsToTheHalfItLeavesFrom) {
  // An arm that starts on the spine a third of the way down and hangs beside it: its hand
  // (375, 320) is nearer the pelvis (400, 340) than its start is to the collar (400, 200),
  // which read it as a third leg before. Its start lies on the spine and its hand well
  // off it, so it leaves from the spine's upper half: an arm, its shoulder where it starts.
  auto line = [](glm::vec2 a, glm::vec2 b) {
    json pts = json::array();
    for (int k = 0; k <= 10; ++k) {
      const glm::vec2 p = a + (b - a) * (k / 10.0f);
      pts.push_back({p.x, p.y});
    }
    return json{{"points", pts}};
  };
  json head = json::array();
  for (int k = 0; k <= 16; ++k)
    head.push_back({400 + 18 * std::sin(k * 3.14159265 / 8), 180 - 18 * std::cos(k * 3.14159265 / 8)});
  const json strokes = {json{{"points", head}},       line({400, 200}, {400, 340}), line({400, 204}, {445, 290}),
                        line({400, 250}, {375, 320}), line({400, 342}, {375, 480}), line({400, 342}, {425, 480})};
  for (const std::vector<int>& order : {std::vector<int>{0, 1, 2, 3, 4, 5}, {3, 4, 1, 5, 0, 2}, {5, 3, 2, 1, 4, 0}}) {
    json ordered = json::array();
    for (int i : order) ordered.push_back(strokes[static_cast<size_t>(i)]);
    const Query q = parse_query(json{{"width", 800}, {"height", 600}, {"poses", {{{"strokes", ordered}}}}}, "q.json");
    const Sketch2D& sk = q.poses[0].skeleton;
    int arms = 0, legs = 0;
    for (const Stroke& st : q.poses[0].strokes) {
      arms += st.part == Part::kLeftArm || st.part == Part::kRightArm;
      legs += st.part == Part::kLeftLeg || st.part == Part::kRightLeg;
    }
    EXPECT_EQ(arms, 2);
    EXPECT_EQ(legs, 2);
    // One shoulder where the hanging arm starts, y up.
    const float d = std::min(glm::distance(sk.joints[core::kLeftShoulder], glm::vec2(400, -250)),
                             glm::distance(sk.joints[core::kRightShoulder], glm::vec2(400, -250)));
    EXPECT_LT(d, 1e-3f);
  }
}

// The kind of part (spine, head, arm, leg): sides are the matcher's to try (matcher.h).
int kind_of(Part p) { return p == Part::kSpine ? 0 : p == Part::kHead ? 1 : p <= Part::kRightArm ? 2 : 3; }

// The points of a polyline through `pts`, ten to a segment, as a query's "points".
json polyline(const std::vector<glm::vec2>& pts) {
  json a = json::array();
  for (size_t k = 0; k + 1 < pts.size(); ++k)
    for (int t = 0; t < 10; ++t) {
      const glm::vec2 p = pts[k] + (pts[k + 1] - pts[k]) * (t / 10.0f);
      a.push_back({p.x, p.y});
    }
  a.push_back({pts.back().x, pts.back().y});
  return a;
}

TEST(StrokeReaderTest, HandsClaspedAtThePelvisAreArms) {
  // A front view, both hands meeting in front of the pelvis (400, 340): each arm runs from
  // its shoulder to within a few units of the pelvis, whose two legs fill it. The arms
  // span the spine's two ends, so they are not refused as strokes crowded out of the
  // pelvis, in any order.
  auto line = [](const std::vector<glm::vec2>& pts) { return json{{"points", polyline(pts)}}; };
  json head = json::array();
  for (int k = 0; k <= 16; ++k)
    head.push_back({400 + 18 * std::sin(k * 3.14159265 / 8), 178 - 18 * std::cos(k * 3.14159265 / 8)});
  const json strokes = {json{{"points", head}},
                        line({{400, 200}, {400, 340}}),
                        line({{365, 205}, {350, 280}, {396, 338}}),
                        line({{435, 205}, {450, 280}, {404, 338}}),
                        line({{388, 350}, {380, 420}, {375, 480}}),
                        line({{412, 350}, {420, 420}, {425, 480}})};
  for (const std::vector<int>& order : {std::vector<int>{0, 1, 2, 3, 4, 5}, {3, 4, 1, 5, 0, 2}, {5, 2, 4, 1, 3, 0}}) {
    json ordered = json::array();
    for (int i : order) ordered.push_back(strokes[static_cast<size_t>(i)]);
    const Query q = parse_query(json{{"width", 800}, {"height", 600}, {"poses", {{{"strokes", ordered}}}}}, "q.json");
    for (size_t k = 0; k < order.size(); ++k) {
      const int want = order[k] == 0 ? 1 : order[k] == 1 ? 0 : order[k] < 4 ? 2 : 3;  // head, spine, arm, leg
      EXPECT_EQ(kind_of(q.poses[0].strokes[k].part), want) << "stroke " << order[k] << " drawn " << k << "th";
    }
  }
}

// eval's stroke model (eval/draw_model.h) on a random snapshot of `snaps` seen from a
// random camera (pitch 0-45 degrees), proportions 20% off.
engine::DrawnFigure model_figure(const core::SnapshotDb& snaps, std::mt19937_64& rng) {
  const size_t s = rng() % snaps.size();
  core::JointPositions pose;
  for (int j = 0; j < core::kJoints; ++j) pose[j] = snaps.joint(s, j);
  const float yaw = std::uniform_real_distribution<float>(0, 2 * glm::pi<float>())(rng);
  const float pitch = std::uniform_real_distribution<float>(0, glm::radians(45.0f))(rng);
  DrawOptions o;
  o.distort = 0.2;
  return engine::draw_figure(pose, yaw, pitch, o, rng());
}

TEST(StrokeReaderTest, ReadsTheStrokeModelsFiguresOfRealPosesInAnyOrder) {
  // eval's stroke model (eval/draw_model.h) on the sample's poses seen from random
  // cameras: limbs from the true shoulders and hips, apart from the spine, proportions 20%
  // off, ends 10% short or long, open and closed heads, drawn in a random order, unnamed.
  // Measured: 991 of 1,000 read with every stroke's kind right, none refused. On 3,000
  // figures of ../shared/mocap/cmu: 98.1% right, 0.07% refused (the reader before the
  // ranked readings: 14%, 80% refused; engine/sketch/query.cc).
  const core::SnapshotDb& snaps = testing::sample_database().snapshots;
  std::mt19937_64 rng(1);
  int right = 0, refused = 0;
  std::string first_failures;
  constexpr int kFigures = 1000;
  for (int n = 0; n < kFigures; ++n) {
    std::vector<Stroke> strokes = model_figure(snaps, rng).strokes;
    std::shuffle(strokes.begin(), strokes.end(), rng);
    std::vector<int> drawn;
    for (const Stroke& st : strokes) drawn.push_back(kind_of(st.part));
    std::string failure;
    try {
      read_parts(strokes, std::vector<StrokeName>(strokes.size()), "figure " + std::to_string(n));
      for (size_t k = 0; k < strokes.size(); ++k)
        if (kind_of(strokes[k].part) != drawn[k])
          failure += " strokes[" + std::to_string(k) + "] drawn as kind " + std::to_string(drawn[k]) + ", read as " +
                     std::to_string(kind_of(strokes[k].part)) + ";";
      if (failure.empty())
        ++right;
      else
        failure = "figure " + std::to_string(n) + ":" + failure;
    } catch (const core::InputError& e) {
      ++refused;
      failure = e.what();
    }
    if (!failure.empty() && first_failures.size() < 2000) first_failures += failure + "\n";
  }
  std::printf("the stroke model's figures read right: %d of %d, refused %d\n", right, kFigures, refused);
  EXPECT_GE(right, kFigures * 98 / 100) << first_failures;
  EXPECT_LE(refused, kFigures / 200) << first_failures;
}

// A hand folded onto the chest lies nearer the collar than its shoulder: the arm is
// still read from the shoulder, drawn outward (the usual way) or inward from the hand,
// because the two shoulders lie either side of the collar (engine/sketch/query.cc orient_arms).
TEST(StrokeReaderTest, AHandOnTheChestIsNotTakenForTheShoulder) {
  const auto line = polyline;
  // Front view, collar (400, 200), shoulders (365, 205) and (435, 205); the left forearm
  // folded up across the chest, its hand at (404, 230), 30 units from the collar against
  // the shoulder's 35.
  const std::vector<glm::vec2> left = {{365, 205}, {345, 275}, {404, 230}};
  for (bool inward : {false, true}) {
    std::vector<glm::vec2> drawn = left;
    if (inward) std::reverse(drawn.begin(), drawn.end());
    const json strokes = {{{"part", "spine"}, {"points", line({{400, 200}, {400, 340}})}},
                          {{"part", "left_arm"}, {"points", line(drawn)}},
                          {{"part", "right_arm"}, {"points", line({{435, 205}, {450, 280}, {460, 350}})}},
                          {{"part", "left_leg"}, {"points", line({{388, 340}, {380, 420}, {375, 480}})}},
                          {{"part", "right_leg"}, {"points", line({{412, 340}, {420, 420}, {425, 480}})}}};
    const Query q = parse_query(json{{"width", 800}, {"height", 600}, {"poses", {{{"strokes", strokes}}}}}, "q.json");
    const Sketch2D& sk = q.poses[0].skeleton;
    // Sketch2D is y up: the canvas's y negated.
    EXPECT_LT(glm::distance(sk.joints[core::kLeftShoulder], glm::vec2(365, -205)), 1.0f) << "drawn inward: " << inward;
    EXPECT_LT(glm::distance(sk.joints[core::kLeftHand], glm::vec2(404, -230)), 1.0f) << "drawn inward: " << inward;
  }
}

// On eval's stroke model (proportions 20% off, a fifth of the limbs drawn inward), the
// arms are read from their shoulders clearly more often than by the end nearer the
// collar alone (what legs use). Measured on 1,000 figures of the sample: 1,972 of 2,000
// arms against 1,870 by the nearer end.
TEST(StrokeReaderTest, ArmsAreReadFromTheirShouldersMoreOftenThanByTheNearerEnd) {
  const core::SnapshotDb& snaps = testing::sample_database().snapshots;
  std::mt19937_64 rng(2);
  int right = 0, nearer_right = 0, arms = 0;
  for (int n = 0; n < 1000; ++n) {
    const engine::DrawnFigure fig = model_figure(snaps, rng);
    Sketch2D sk;
    try {
      sk = extract_skeleton(fig.strokes, "figure " + std::to_string(n));
    } catch (const core::InputError&) {
      continue;
    }
    const glm::vec2 collar = glm::vec2(sk.joints[core::kCollar].x, -sk.joints[core::kCollar].y);
    for (const Stroke& st : fig.strokes) {
      if (st.part != Part::kLeftArm && st.part != Part::kRightArm) continue;
      const int shoulder = st.part == Part::kLeftArm ? core::kLeftShoulder : core::kRightShoulder;
      const glm::vec2 truth = fig.drawn[static_cast<size_t>(shoulder)];
      const glm::vec2 start_true =
          glm::distance(st.canvas_points.front(), truth) < glm::distance(st.canvas_points.back(), truth)
              ? st.canvas_points.front()
              : st.canvas_points.back();
      const glm::vec2 read(sk.joints[shoulder].x, -sk.joints[shoulder].y);
      const glm::vec2 nearer =
          glm::distance(st.canvas_points.front(), collar) <= glm::distance(st.canvas_points.back(), collar)
              ? st.canvas_points.front()
              : st.canvas_points.back();
      ++arms;
      right += glm::distance(read, start_true) < 1e-3f;
      nearer_right += glm::distance(nearer, start_true) < 1e-3f;
    }
  }
  std::printf("arms read from their shoulders: %d of %d (the nearer end: %d)\n", right, arms, nearer_right);
  EXPECT_GE(right, arms * 96 / 100);
  EXPECT_GE(right, nearer_right + arms / 50);
}

TEST(StrokeReaderTest, RefusesStrokesItCannotPlaceSayingWhichAndWhy) {
  const DrawnFigure d = draw_figure(51, false);
  const std::vector<int> all = {0, 1, 2, 3, 4, 5};
  json q = drawing(d, all, 0);
  json& strokes = q["poses"][0]["strokes"];
  const auto expect_error = [](const json& query, const std::string& want) {
    const std::string got = error_of(query);
    EXPECT_NE(got.find(want), std::string::npos) << "wanted: " << want << "\ngot: " << got;
  };
  // A seventh stroke.
  json seven = q;
  seven["poses"][0]["strokes"].push_back(strokes[2]);
  expect_error(seven, "query.json: poses[0].strokes[6]: a seventh stroke: a figure has six");
  // An arm drawn far from the figure.
  json far = q;
  for (json& p : far["poses"][0]["strokes"][3]["points"]) p[0] = p[0].get<float>() + 300;
  expect_error(far, "query.json: poses[0].strokes[3]: cannot be placed: it comes no nearer than");
  expect_error(far, "canvas units to the ends of the spine (strokes[0]), and a part attaches within");
  // A head far from the figure.
  json far_head = q;
  for (json& p : far_head["poses"][0]["strokes"][1]["points"]) p[1] = p[1].get<float>() - 250;
  expect_error(far_head, "query.json: poses[0].strokes[1]: cannot be placed: it comes no nearer than");
  // Two closed loops: a second circle in place of a leg.
  json loops = q;
  loops["poses"][0]["strokes"][5]["points"] = points_json(d.strokes[1]);
  for (json& p : loops["poses"][0]["strokes"][5]["points"]) p[0] = p[0].get<float>() + 60;
  expect_error(loops, "query.json: poses[0].strokes[5]: a second closed loop, and strokes[1] is the head");
  // A closed loop beside a named head.
  json named_head = drawing(d, all, 0, {nullptr, "head"});
  named_head["poses"][0]["strokes"].push_back({{"points", loops["poses"][0]["strokes"][5]["points"]}});
  named_head["poses"][0]["strokes"].erase(4);
  expect_error(named_head, "query.json: poses[0].strokes[5]: a closed loop, but strokes[1] is the head");
  // Three strokes at the pelvis under a head: three legs.
  json legs = drawing(d, {0, 1, 4, 5}, 0);
  legs["poses"][0]["strokes"].push_back(legs["poses"][0]["strokes"][2]);
  for (json& p : legs["poses"][0]["strokes"][4]["points"]) p[0] = p[0].get<float>() + 5;
  expect_error(legs,
               "query.json: poses[0].strokes[4]: cannot be placed: strokes[2], strokes[3] and strokes[4] start at the "
               "pelvis end of the spine (strokes[0]), which has room for 2 more legs");
  // Both arms named, the head a circle: an unnamed stroke from the collar, pointing away
  // from the pelvis, has nowhere to go.
  json arms = drawing(d, {0, 1, 2, 3, 4}, 0, {nullptr, nullptr, "arm", "arm"});
  const glm::vec2 collar = d.fig.collar + glm::vec2(-3, -3), away = glm::normalize(d.fig.collar - d.fig.pelvis);
  arms["poses"][0]["strokes"][4]["points"] =
      points_json({collar, collar + 40.0f * away + glm::vec2(-30, 0), collar + 80.0f * away + glm::vec2(-60, 0)});
  expect_error(arms,
               "query.json: poses[0].strokes[4]: cannot be placed: it starts at the collar end of the spine "
               "(strokes[0]), which has room for no more arms");
  // An arm named a leg leaves two unnamed legs for one free leg part.
  expect_error(
      drawing(d, all, 0, {nullptr, nullptr, "left_leg"}),
      "query.json: poses[0].strokes[5]: cannot be placed: strokes[4] and strokes[5] start at the pelvis end of "
      "the spine (strokes[0]), which has room for 1 more leg");
  // Nothing to be the spine.
  expect_error(drawing(d, {1}, 0), "query.json: poses[0]: needs a spine stroke");
  // Parts named twice.
  expect_error(drawing(d, all, 0, {"spine", "spine"}),
               "poses[0].strokes[1]: a second spine stroke (strokes[0] is the spine)");
  expect_error(drawing(d, all, 0, {nullptr, nullptr, "left_arm", "left_arm"}),
               "poses[0].strokes[3]: a second left_arm stroke (strokes[2] is the left_arm)");
}

}  // namespace
}  // namespace s2m::engine
