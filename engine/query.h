#pragma once
// A query: one or more key poses drawn on a canvas, each as strokes or as joint
// positions, turned into 2D skeletons of the standard joints.
//
// Query file (JSON):
//   { "width": 800, "height": 600,            canvas size, y grows downward
//     "poses": [ { "time": 0.0,               optional, seconds
//                  "strokes": [ { "part": "spine", "points": [[x, y], ...] }, ... ] },
//                { "joints": { "pelvis": [x, y], "collar": [x, y], ... } } ],
//     "curves": [ { "kind": "trajectory",     optional; or "rotation"
//                   "joint": "right_hand",    optional, see Curve::joint
//                   "pose": 0,                optional, the key pose it starts from
//                   "points": [[x, y], ...] } ] }   optional
// Parts: spine, head, arm (left_arm, right_arm), leg (left_leg, right_leg); a stroke
// without "part" takes the next one of the drawing order spine, head, arm, arm, leg, leg.
// Key poses come in time order: a pose's "time" may not be before an earlier pose's.

#include <array>
#include <glm/vec2.hpp>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/skeleton.h"

namespace s2m::engine {

// A 2D skeleton: screen positions with y up (the canvas's y flipped), in canvas
// units. Joints that were not drawn are absent.
struct Sketch2D {
  std::array<glm::vec2, core::kJoints> joints{};
  std::array<bool, core::kJoints> present{};
};

enum class Part { kSpine, kHead, kLeftArm, kRightArm, kLeftLeg, kRightLeg };

struct Stroke {
  Part part;
  std::vector<glm::vec2> points;  // canvas units, y down, as drawn
};

struct KeyPose {
  std::optional<double> time;  // desired time, seconds
  std::vector<Stroke> strokes;  // empty when given as joints
  Sketch2D skeleton;
};

// A joint curve drawn beside a key pose (section 3.4.2): the path the joint travels
// (trajectory) or the arc its bone sweeps as it turns (rotation).
enum class CurveKind { kTrajectory, kRotation };
const char* to_string(CurveKind k);

struct Curve {
  CurveKind kind = CurveKind::kTrajectory;
  // The standard joint (core/skeleton.h) whose motion it shows; for a rotation, the
  // joint's own bone (from its parent to it) is the one that turns. When the query
  // leaves "joint" out, the joint of the pose's sketch nearest the curve's last drawn
  // point: comics artists draw motion lines trailing behind the moving part, so the
  // line ends at it (SMACC, section 4.1).
  int joint = -1;
  bool joint_inferred = false;
  int pose = 0;                    // index into Query::poses
  std::vector<glm::vec2> points;   // as Sketch2D: canvas units, y up (the canvas's y flipped)
};

struct Query {
  double width = 0, height = 0;
  std::vector<KeyPose> poses;
  std::vector<Curve> curves;
};

// The joint of `sketch` (hand dummies aside) nearest `point` (y up), ties to the lower
// joint index; -1 when the sketch has no joint.
int nearest_joint(const Sketch2D& sketch, const glm::vec2& point);

// Parses and checks a query; throws core::InputError naming `file` and the field at
// fault ("poses[0].strokes[2]: needs at least two points, has 1").
Query parse_query(const nlohmann::json& j, const std::string& file);
Query read_query(const std::string& path);

// Stroke-based skeleton extraction (section 3.3 of the method): four points evenly
// along the spine (pelvis, lower spine, upper spine, collar, the collar being the end
// nearer the head stroke, else the upper end); lower neck, upper neck and head along
// the head stroke (a closed head stroke is a circle: head at its centre); shoulders
// and hips at the start of the limb strokes (the end nearer the collar or pelvis;
// when both ends are near, the first drawn point); elbows and knees where the limb
// bends most sharply, or at the standard skeleton's bone-length ratio when it is
// straight; hands and feet at the far end. `where` prefixes error messages.
Sketch2D extract_skeleton(const std::vector<Stroke>& strokes, const std::string& where);

// Parses a part name ("spine", "head", "arm", "left_arm", ...); nullopt if unknown.
std::optional<Part> parse_part(const std::string& name);

}  // namespace s2m::engine
