#include "viewer/bvh_export.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "core/error.h"
#include "core/pose.h"

namespace s2m::viewer {

using core::kJoints;

namespace {

std::vector<int> children_of(int j) {
  std::vector<int> c;
  for (int k = 0; k < kJoints; ++k)
    if (core::kParent[k] == j) c.push_back(k);
  return c;
}

void add_standard(std::vector<BvhJoint>& out, int j, int parent) {
  BvhJoint b;
  b.name = std::string(core::kJointName[j]);
  b.parent = parent;
  b.point = j;
  const std::vector<int> kids = children_of(j);
  if (kids.size() == 1) b.carries = kids[0];
  if (j == core::kPelvis) b.carries = core::kPelvis;  // the root's own rotation
  b.end_site = kids.empty();
  const int self = static_cast<int>(out.size());
  out.push_back(b);
  if (kids.size() == 1) {
    add_standard(out, kids[0], self);
    return;
  }
  for (int k : kids) {
    BvhJoint branch;
    branch.name = b.name + "_to_" + std::string(core::kJointName[k]);
    branch.parent = self;
    branch.point = j;
    branch.carries = k;
    const int at = static_cast<int>(out.size());
    out.push_back(branch);
    add_standard(out, k, at);
  }
}

// Rotation matrix of a unit quaternion, row-major m[row][col], in double.
void to_matrix(const glm::dquat& q, double m[3][3]) {
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  m[0][0] = 1 - 2 * (y * y + z * z), m[0][1] = 2 * (x * y - w * z), m[0][2] = 2 * (x * z + w * y);
  m[1][0] = 2 * (x * y + w * z), m[1][1] = 1 - 2 * (x * x + z * z), m[1][2] = 2 * (y * z - w * x);
  m[2][0] = 2 * (x * z - w * y), m[2][1] = 2 * (y * z + w * x), m[2][2] = 1 - 2 * (x * x + y * y);
}

double unwrap_near(double a, double ref) { return a + 2 * M_PI * std::round((ref - a) / (2 * M_PI)); }

// Angles (z, x, y) in radians with M = Rz(z) Rx(x) Ry(y), the one of the two equivalent
// solutions (and multiples of a turn) nearest `prev`, so curves do not jump.
glm::dvec3 euler_zxy(const glm::quat& q, const glm::dvec3& prev) {
  double m[3][3];
  to_matrix(glm::normalize(glm::dquat(q)), m);
  const double cx = std::sqrt(m[0][1] * m[0][1] + m[1][1] * m[1][1]);
  const double x = std::atan2(m[2][1], cx);
  double z, y;
  if (cx > 1e-9) {
    z = std::atan2(-m[0][1], m[1][1]);
    y = std::atan2(-m[2][0], m[2][2]);
  } else {  // gimbal lock: x = +-90 degrees, only z + y or z - y is defined
    z = std::atan2(m[1][0], m[0][0]);
    y = 0;
  }
  glm::dvec3 best;
  double best_d = 1e300;
  for (const glm::dvec3 c : {glm::dvec3(z, x, y), glm::dvec3(z + M_PI, M_PI - x, y + M_PI)}) {
    const glm::dvec3 u(unwrap_near(c.x, prev.x), unwrap_near(c.y, prev.y), unwrap_near(c.z, prev.z));
    const double d = std::abs(u.x - prev.x) + std::abs(u.y - prev.y) + std::abs(u.z - prev.z);
    if (d < best_d) best_d = d, best = u;
  }
  return best;
}

void append_f(std::string& s, double v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.6f", v);
  s.append(buf, static_cast<size_t>(n));
}

void append_vec(std::string& s, const glm::vec3& v) {
  append_f(s, v.x);
  s += ' ';
  append_f(s, v.y);
  s += ' ';
  append_f(s, v.z);
}

}  // namespace

std::vector<BvhJoint> bvh_hierarchy() {
  std::vector<BvhJoint> out;
  add_standard(out, core::kPelvis, -1);
  return out;
}

std::string format_bvh(const Animation& anim) {
  const std::vector<BvhJoint> joints = bvh_hierarchy();
  const size_t n = joints.size();

  // The bind pose: world rotations of each bone and its bone vectors.
  std::array<glm::quat, kJoints> bind_world;
  core::JointPositions bind_bone;
  for (int j = 0; j < kJoints; ++j) {
    const int p = core::kParent[j];
    bind_world[j] = glm::normalize(p < 0 ? anim.bind_pose[j] : bind_world[p] * anim.bind_pose[j]);
    bind_bone[j] = bind_world[j] * anim.rest_offsets[j];
  }
  // The figure's forward direction in the bind pose: left (the hips) x up.
  glm::vec3 left = bind_bone[core::kLeftHip] - bind_bone[core::kRightHip];
  left.y = 0;
  glm::vec3 forward =
      glm::length(left) > 1e-6f ? glm::normalize(glm::cross(left, glm::vec3(0, 1, 0))) : glm::vec3(0, 0, 1);

  std::string s;
  s.reserve(4096 + static_cast<size_t>(anim.frame_count()) * n * 30);
  s += "HIERARCHY\n";
  std::vector<int> depth(n, 0);
  auto indent = [&](int d) { s.append(static_cast<size_t>(2 * d), ' '); };
  auto close_to = [&](int from_depth, int to_depth) {
    for (int d = from_depth; d >= to_depth; --d) {
      indent(d);
      s += "}\n";
    }
  };
  int open_depth = -1;  // depth of the innermost open joint
  for (size_t i = 0; i < n; ++i) {
    const BvhJoint& b = joints[i];
    const int d = b.parent < 0 ? 0 : depth[static_cast<size_t>(b.parent)] + 1;
    depth[i] = d;
    if (open_depth >= d) close_to(open_depth, d);
    indent(d);
    s += (b.parent < 0 ? "ROOT " : "JOINT ") + b.name + "\n";
    indent(d);
    s += "{\n";
    indent(d + 1);
    s += "OFFSET ";
    // A standard joint's point is its bone's end: the bone vector from the parent's
    // point; a branch joint sits on its parent's point.
    const bool is_point = b.parent >= 0 && joints[static_cast<size_t>(b.parent)].point != b.point;
    append_vec(s, is_point ? bind_bone[b.point] : glm::vec3(0.0f));
    s += "\n";
    indent(d + 1);
    s += b.parent < 0 ? "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                      : "CHANNELS 3 Zrotation Xrotation Yrotation\n";
    if (b.end_site) {
      const glm::vec3 bone = bind_bone[b.point];
      const float len = glm::length(bone);
      const glm::vec3 along = len > 1e-6f ? bone / len : glm::vec3(0, 1, 0);
      const bool foot = b.point == core::kLeftFoot || b.point == core::kRightFoot;
      const glm::vec3 tip = foot ? 0.3f * len * forward + 0.1f * len * along : 0.3f * len * along;
      indent(d + 1);
      s += "End Site\n";
      indent(d + 1);
      s += "{\n";
      indent(d + 2);
      s += "OFFSET ";
      append_vec(s, tip);
      s += "\n";
      indent(d + 1);
      s += "}\n";
    }
    open_depth = d;
  }
  close_to(open_depth, 0);

  const int frames = anim.frame_count();
  s += "MOTION\nFrames: " + std::to_string(frames) + "\n";
  char buf[64];
  std::snprintf(buf, sizeof buf, "Frame Time: %.8f\n", 1.0 / anim.fps);
  s += buf;

  std::array<glm::quat, kJoints> world;
  std::vector<glm::quat> bvh_world(n);
  std::vector<glm::dvec3> prev(n, glm::dvec3(0.0));
  core::JointPositions positions;
  for (int f = 0; f < frames; ++f) {
    core::forward_kinematics(anim.rest_offsets, anim.pose(f), anim.root_positions[static_cast<size_t>(f)], positions,
                             world.data());
    append_vec(s, anim.root_positions[static_cast<size_t>(f)]);
    for (size_t i = 0; i < n; ++i) {
      const BvhJoint& b = joints[i];
      const glm::quat parent_world = b.parent < 0 ? glm::quat(1, 0, 0, 0) : bvh_world[static_cast<size_t>(b.parent)];
      // The BVH joint's world rotation W * B^-1 turns the bind bone onto the posed bone.
      bvh_world[i] =
          b.carries < 0 ? parent_world : glm::normalize(world[b.carries] * glm::inverse(bind_world[b.carries]));
      const glm::quat local = glm::inverse(parent_world) * bvh_world[i];
      prev[i] = euler_zxy(local, prev[i]);
      for (int a = 0; a < 3; ++a) {
        s += ' ';
        append_f(s, prev[i][a] * (180.0 / M_PI));
      }
    }
    s += '\n';
  }
  return s;
}

void write_bvh(const Animation& animation, const std::filesystem::path& path) {
  const std::string text = format_bvh(animation);
  const std::filesystem::path tmp = path.string() + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw core::InputError(path.string(), "cannot open " + tmp.string() + " for writing");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw core::InputError(path.string(), "writing " + tmp.string() + " failed (disk full?)");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw core::InputError(path.string(), "cannot rename " + tmp.string() + " into place: " + ec.message());
  }
}

}  // namespace s2m::viewer
