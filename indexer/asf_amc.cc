// ASF (Acclaim skeleton) and AMC (Acclaim motion) readers.
//
// The ASF is small and read once per subject, so its parser favours clear checks over
// speed. The AMC is the bulk of the corpus (about 1 KB per frame), so its loop avoids
// allocations: tokens are string_views into the file, values go straight into their
// channel slots, and bone names are matched against the bone that followed the same
// bone in the previous frame (CMU files repeat one order) before falling back to a map.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <glm/vec3.hpp>

#include "core/error.h"
#include "indexer/readers.h"
#include "indexer/text.h"

namespace s2m::indexer {

namespace {

constexpr double kPi = 3.14159265358979323846;


// Everything from '#' on is a comment, in ASF and AMC alike.
std::string_view strip_comment(std::string_view line) {
  const void* hash = std::memchr(line.data(), '#', line.size());
  if (hash) line = line.substr(0, static_cast<const char*>(hash) - line.data());
  return line;
}

// The AMC reader's cursor: the line's tokens are read straight from the text, and the
// line ends where a token scan meets "\n" (a "#" ends it early: the rest is a comment).
// The lines and tokens are those of LineCursor, strip_comment and next_token.
class AmcScanner {
 public:
  AmcScanner(std::string_view text, const std::string& file)
      : p_(text.data()), end_(text.data() + text.size()), file_(file) {}

  // Moves to the start of the next line, past what is left of this one; false at the end.
  bool next_line() {
    if (started_) {
      while (p_ != end_ && *p_ != '\n' && *p_ != '#') ++p_;
      if (p_ != end_ && *p_ == '#') {
        const void* nl = std::memchr(p_, '\n', static_cast<size_t>(end_ - p_));
        p_ = nl ? static_cast<const char*>(nl) : end_;
      }
      if (p_ == end_) return false;
      ++p_;  // the "\n"
    }
    started_ = true;
    if (p_ == end_) return false;
    ++line_;
    return true;
  }
  // The line's next token; empty at its end (or at a comment).
  std::string_view token() {
    while (p_ != end_ && is_blank(*p_)) ++p_;
    const char* const start = p_;
    while (p_ != end_ && !is_blank(*p_) && *p_ != '\n' && *p_ != '#') ++p_;
    return {start, static_cast<size_t>(p_ - start)};
  }
  // Whether nothing but blanks or a comment is left on the line.
  bool at_line_end() {
    while (p_ != end_ && is_blank(*p_)) ++p_;
    return p_ == end_ || *p_ == '\n' || *p_ == '#';
  }
  const char* position() const { return p_; }
  const char* end() const { return end_; }
  int line_number() const { return line_; }
  [[noreturn]] void fail(const std::string& message) const { throw core::InputError(file_, line_, message); }

 private:
  const char* p_;
  const char* end_;
  const std::string& file_;
  int line_ = 0;
  bool started_ = false;
};

// Rotation about one principal axis, the same convention as raw_forward_kinematics
// (right-handed, column vectors; glm matrices are built column by column).
glm::dmat3 axis_rotation(int axis, double radians) {
  const double c = std::cos(radians), s = std::sin(radians);
  switch (axis) {
    case 0: return glm::dmat3(1, 0, 0, 0, c, s, 0, -s, c);
    case 1: return glm::dmat3(c, 0, -s, 0, 1, 0, s, 0, c);
    default: return glm::dmat3(c, s, 0, -s, c, 0, 0, 0, 1);
  }
}

// An ASF rotation order such as "XYZ" lists the axes in the order they are applied:
// "XYZ" with angles (ax, ay, az) is the matrix Rz(az) * Ry(ay) * Rx(ax).
using AxisOrder = std::array<int, 3>;

bool parse_axis_order(std::string_view tok, AxisOrder& order) {
  if (tok.size() != 3) return false;
  bool used[3] = {false, false, false};
  for (int i = 0; i < 3; ++i) {
    const char c = static_cast<char>(tok[i] | 0x20);  // ASCII lower case
    if (c < 'x' || c > 'z' || used[c - 'x']) return false;
    used[c - 'x'] = true;
    order[i] = c - 'x';
  }
  return true;
}

glm::dmat3 compose(const glm::dvec3& radians, const AxisOrder& order) {
  glm::dmat3 m(1.0);
  for (int axis : order) m = axis_rotation(axis, radians[axis]) * m;
  return m;
}

// Degrees of freedom, in the order of `kDofNames`.
enum Dof { kRx, kRy, kRz, kTx, kTy, kTz, kLength };
constexpr std::array<std::string_view, 7> kDofNames = {"rx", "ry", "rz", "tx", "ty", "tz", "l"};

bool parse_dof(std::string_view tok, Dof& dof) {
  const std::string low = lower(tok);
  for (size_t i = 0; i < kDofNames.size(); ++i)
    if (low == kDofNames[i]) {
      dof = static_cast<Dof>(i);
      return true;
    }
  return false;
}

bool is_rotation(Dof d) { return d <= kRz; }

// A number that must be finite (ASF geometry); fails quoting the token otherwise.
double expect_finite(const LineCursor& cur, std::string_view tok, std::string_view what) {
  const double v = expect_number(cur, tok, what);
  if (!std::isfinite(v)) cur.fail("expected " + std::string(what) + ", found " + in_quotes(tok));
  return v;
}

glm::dvec3 expect_vec3(const LineCursor& cur, std::string_view& rest, std::string_view what) {
  glm::dvec3 v;
  for (int i = 0; i < 3; ++i) v[i] = expect_finite(cur, next_token(rest), what);
  return v;
}

void expect_line_end(const LineCursor& cur, std::string_view rest, std::string_view after) {
  const std::string_view tok = next_token(rest);
  if (!tok.empty()) cur.fail("unexpected " + in_quotes(tok) + " after " + std::string(after));
}

// One `begin ... end` block of :bonedata, plus what :hierarchy says about it.
struct AsfBone {
  std::string name;
  int line = 0;       // of `begin`
  int name_line = 0;  // of `name`
  int direction_line = 0;
  glm::dvec3 direction{0.0};
  double length = 0.0;
  bool has_direction = false;
  bool has_length = false;
  glm::dvec3 axis_angles{0.0};  // in the ASF's angle unit
  AxisOrder axis_order{0, 1, 2};
  std::vector<Dof> dofs;
  int limit_count = 0;  // ranges given by `limits`
  int limits_line = 0;
  int parent = -1;  // node index (0 = root), -1 while the hierarchy gives none
  int parent_line = 0;
  std::vector<int> children;  // node indices, in hierarchy order
};

class AsfParser {
 public:
  AsfParser(std::string_view text, const std::string& file) : cur_(strip_bom(text), file) {
    nodes_.push_back(AsfBone{});  // node 0 is the root; :root fills its fields
    nodes_[0].name = "root";
    index_.emplace("root", 0);
  }

  RawSkeleton parse();

 private:
  enum class Section { kStart, kSkip, kUnits, kDocumentation, kRoot, kBonedata, kHierarchy };

  void close_blocks(std::string_view found);
  void units_line(std::string_view rest);
  void root_line(std::string_view rest);
  void bonedata_line(std::string_view rest);
  void hierarchy_line(std::string_view rest);
  void parse_limits(std::string_view rest);
  void check_bone(const AsfBone& bone);
  std::vector<int> joint_order() const;
  RawSkeleton build(const std::vector<int>& order) const;

  LineCursor cur_;
  Section section_ = Section::kStart;
  bool have_root_ = false;
  double length_unit_ = 1.0;  // :units length; metres_per_unit = 0.0254 / length_unit_
  bool degrees_ = true;

  std::vector<Dof> root_order_;
  AxisOrder root_axis_{0, 1, 2};
  glm::dvec3 root_position_{0.0};
  glm::dvec3 root_orientation_{0.0};

  std::vector<AsfBone> nodes_;                  // [0] root, then bones in file order
  std::unordered_map<std::string, int> index_;  // name -> node
  int bone_begin_ = 0;                          // line of the open bone's `begin`, 0 if none
  bool in_limits_ = false;                      // the open bone's last keyword was `limits`
  int hierarchy_begin_ = 0;                     // line of the open hierarchy `begin`, 0 if none
};

RawSkeleton AsfParser::parse() {
  std::string_view line;
  while (cur_.next(line)) {
    const std::string_view body = strip_comment(line);
    std::string_view probe = body;
    const std::string_view first = next_token(probe);
    if (first.empty()) continue;
    if (first.front() == ':') {
      close_blocks(first);
      const std::string kw = lower(first);
      if (kw == ":units") {
        section_ = Section::kUnits;
      } else if (kw == ":documentation") {
        section_ = Section::kDocumentation;
      } else if (kw == ":root") {
        section_ = Section::kRoot;
        have_root_ = true;
      } else if (kw == ":bonedata") {
        section_ = Section::kBonedata;
      } else if (kw == ":hierarchy") {
        section_ = Section::kHierarchy;
      } else {
        section_ = Section::kSkip;  // :version, :name and keywords we do not use
      }
      continue;
    }
    switch (section_) {
      case Section::kStart: cur_.fail("expected a :keyword such as :version or :root, found " + in_quotes(first));
      case Section::kSkip:
      case Section::kDocumentation: break;
      case Section::kUnits: units_line(body); break;
      case Section::kRoot: root_line(body); break;
      case Section::kBonedata: bonedata_line(body); break;
      case Section::kHierarchy: hierarchy_line(body); break;
    }
  }
  close_blocks({});
  if (!have_root_) cur_.fail("the file ends without a :root section");
  return build(joint_order());
}

// A keyword line or the end of the file while a begin/end block is open means the
// block was cut off.
void AsfParser::close_blocks(std::string_view found) {
  const std::string where = found.empty() ? "the file ends" : in_quotes(found) + " comes";
  if (bone_begin_)
    cur_.fail("the bone block begun at line " + std::to_string(bone_begin_) + " has no \"end\" (" + where + " first)");
  if (hierarchy_begin_)
    cur_.fail("the :hierarchy block begun at line " + std::to_string(hierarchy_begin_) + " has no \"end\" (" + where +
              " first)");
}

void AsfParser::units_line(std::string_view rest) {
  const std::string key = lower(next_token(rest));
  const std::string_view value = next_token(rest);
  if (key == "length") {
    length_unit_ = expect_finite(cur_, value, "the length unit (a number)");
    if (length_unit_ <= 0) cur_.fail("the length unit must be positive, found " + in_quotes(value));
  } else if (key == "mass") {
    expect_finite(cur_, value, "the mass unit (a number)");
  } else if (key == "angle") {
    const std::string unit = lower(value);
    if (unit == "deg" || unit == "degree" || unit == "degrees") {
      degrees_ = true;
    } else if (unit == "rad" || unit == "radian" || unit == "radians") {
      degrees_ = false;
    } else {
      cur_.fail("expected the angle unit deg or rad, found " + in_quotes(value));
    }
  } else {
    return;  // unknown unit, not needed
  }
  expect_line_end(cur_, rest, key);
}

void AsfParser::root_line(std::string_view rest) {
  const std::string key = lower(next_token(rest));
  if (key == "order") {
    root_order_.clear();
    for (std::string_view tok = next_token(rest); !tok.empty(); tok = next_token(rest)) {
      Dof dof;
      if (!parse_dof(tok, dof) || dof == kLength)
        cur_.fail("unknown root channel " + in_quotes(tok) + " (expected TX TY TZ RX RY RZ)");
      if (std::find(root_order_.begin(), root_order_.end(), dof) != root_order_.end())
        cur_.fail("root channel " + in_quotes(tok) + " is listed twice");
      root_order_.push_back(dof);
    }
  } else if (key == "axis") {
    const std::string_view tok = next_token(rest);
    if (!parse_axis_order(tok, root_axis_))
      cur_.fail("expected the root rotation order (a permutation of XYZ), found " + in_quotes(tok));
    expect_line_end(cur_, rest, "the root axis");
  } else if (key == "position") {
    root_position_ = expect_vec3(cur_, rest, "a root position coordinate");
    expect_line_end(cur_, rest, "the root position");
  } else if (key == "orientation") {
    root_orientation_ = expect_vec3(cur_, rest, "a root orientation angle");
    expect_line_end(cur_, rest, "the root orientation");
  }
  // Other keys are not used.
}

void AsfParser::bonedata_line(std::string_view rest) {
  std::string_view tok = next_token(rest);
  // "limits(-10 10)" has no blank before its first range: split the key off.
  if (const size_t paren = tok.find('('); paren != std::string_view::npos && paren > 0) {
    rest = std::string_view(tok.data() + paren, rest.data() + rest.size() - (tok.data() + paren));
    tok = tok.substr(0, paren);
  }
  if (!bone_begin_) {
    if (lower(tok) != "begin") cur_.fail("expected \"begin\" of a bone, found " + in_quotes(tok));
    expect_line_end(cur_, rest, "begin");
    bone_begin_ = cur_.line_number();
    nodes_.push_back(AsfBone{});
    nodes_.back().line = bone_begin_;
    in_limits_ = false;
    return;
  }
  AsfBone& bone = nodes_.back();
  // Continuation lines of `limits` start with '(' and carry more ranges.
  if (tok.front() == '(') {
    if (!in_limits_) cur_.fail("a limits range " + in_quotes(tok) + " outside a \"limits\" entry");
    parse_limits(std::string_view(tok.data(), rest.data() + rest.size() - tok.data()));
    return;
  }
  in_limits_ = false;
  const std::string key = lower(tok);
  if (key == "end") {
    expect_line_end(cur_, rest, "end");
    check_bone(bone);
    if (!index_.emplace(bone.name, static_cast<int>(nodes_.size()) - 1).second)
      throw core::InputError(cur_.file(), bone.name_line,
                             "bone " + bone.name + " is defined twice (first at line " +
                                 std::to_string(nodes_[index_[bone.name]].name_line) + ")");
    bone_begin_ = 0;
  } else if (key == "begin") {
    cur_.fail("\"begin\" inside the bone block begun at line " + std::to_string(bone_begin_) +
              " (its \"end\" is missing)");
  } else if (key == "id") {
    long id;
    const std::string_view v = next_token(rest);
    if (!parse_int(v, id)) cur_.fail("expected a bone id (an integer), found " + in_quotes(v));
    expect_line_end(cur_, rest, "the id");
  } else if (key == "name") {
    const std::string_view name = next_token(rest);
    if (name.empty()) cur_.fail("expected a bone name after \"name\"");
    expect_line_end(cur_, rest, "the bone name");
    bone.name = std::string(name);
    bone.name_line = cur_.line_number();
  } else if (key == "direction") {
    bone.direction = expect_vec3(cur_, rest, "a direction coordinate");
    bone.has_direction = true;
    bone.direction_line = cur_.line_number();
    expect_line_end(cur_, rest, "the direction");
  } else if (key == "length") {
    const std::string_view v = next_token(rest);
    bone.length = expect_finite(cur_, v, "the bone length");
    if (bone.length < 0) cur_.fail("the bone length must not be negative, found " + in_quotes(v));
    bone.has_length = true;
    expect_line_end(cur_, rest, "the length");
  } else if (key == "axis") {
    bone.axis_angles = expect_vec3(cur_, rest, "an axis angle");
    const std::string_view order = next_token(rest);
    if (!order.empty()) {  // the order is optional and XYZ when left out
      if (!parse_axis_order(order, bone.axis_order))
        cur_.fail("expected the axis rotation order (a permutation of XYZ), found " + in_quotes(order));
      expect_line_end(cur_, rest, "the axis order");
    }
  } else if (key == "dof") {
    bone.dofs.clear();
    for (std::string_view d = next_token(rest); !d.empty(); d = next_token(rest)) {
      Dof dof;
      if (!parse_dof(d, dof)) cur_.fail("unknown dof " + in_quotes(d) + " (expected rx ry rz tx ty tz l)");
      if (std::find(bone.dofs.begin(), bone.dofs.end(), dof) != bone.dofs.end())
        cur_.fail("dof " + in_quotes(d) + " is listed twice");
      bone.dofs.push_back(dof);
    }
  } else if (key == "limits") {
    bone.limit_count = 0;
    bone.limits_line = cur_.line_number();
    in_limits_ = true;
    parse_limits(rest);
  }
  // Other keys (bodymass, cofmass, ...) are not used.
}

// Ranges "(lo hi)", any number per line; "inf" is allowed (unbounded). The values are
// not kept (RawJoint has no limits), but they are checked so a garbled line fails.
void AsfParser::parse_limits(std::string_view rest) {
  AsfBone& bone = nodes_.back();
  while (true) {
    while (!rest.empty() && is_blank(rest.front())) rest.remove_prefix(1);
    if (rest.empty()) return;
    if (rest.front() != '(') cur_.fail("expected a limits range \"(min max)\", found " + in_quotes(next_token(rest)));
    const size_t close = rest.find(')');
    if (close == std::string_view::npos) cur_.fail("a limits range has no closing \")\"");
    std::string_view inside = rest.substr(1, close - 1);
    rest.remove_prefix(close + 1);
    for (int i = 0; i < 2; ++i) expect_number(cur_, next_token(inside), "a limit (a number)");
    expect_line_end(cur_, inside, "a limits range");
    ++bone.limit_count;
  }
}

// Called at the bone's `end`; missing entries are reported at its `begin`.
void AsfParser::check_bone(const AsfBone& bone) {
  auto fail_at = [&](int line, const std::string& message) { throw core::InputError(cur_.file(), line, message); };
  if (bone.name.empty()) fail_at(bone.line, "the bone has no name");
  if (bone.name == "root") fail_at(bone.name_line, "a bone is named \"root\", which is the root's name");
  if (!bone.has_direction) fail_at(bone.line, "bone " + bone.name + " has no direction");
  if (!bone.has_length) fail_at(bone.line, "bone " + bone.name + " has no length");
  if (bone.length > 0 && glm::length(bone.direction) < 1e-12)
    fail_at(bone.direction_line,
            "bone " + bone.name + " has a zero direction but length " + std::to_string(bone.length));
  if (bone.limits_line && bone.limit_count != static_cast<int>(bone.dofs.size()))
    fail_at(bone.limits_line, "bone " + bone.name + " has " + std::to_string(bone.limit_count) + " limits ranges for " +
                                  std::to_string(bone.dofs.size()) + " dof");
}

void AsfParser::hierarchy_line(std::string_view rest) {
  const std::string_view parent_name = next_token(rest);
  const std::string key = lower(parent_name);
  if (key == "begin" && rest.find_first_not_of(" \t\r\v\f") == std::string_view::npos) {
    if (hierarchy_begin_)
      cur_.fail("\"begin\" inside the :hierarchy block begun at line " + std::to_string(hierarchy_begin_));
    hierarchy_begin_ = cur_.line_number();
    return;
  }
  if (key == "end" && rest.find_first_not_of(" \t\r\v\f") == std::string_view::npos) {
    if (!hierarchy_begin_) cur_.fail("\"end\" without \"begin\" in :hierarchy");
    hierarchy_begin_ = 0;
    return;
  }
  const auto p = index_.find(std::string(parent_name));
  if (p == index_.end()) cur_.fail("the hierarchy names unknown bone " + in_quotes(parent_name));
  for (std::string_view child = next_token(rest); !child.empty(); child = next_token(rest)) {
    const auto c = index_.find(std::string(child));
    if (c == index_.end()) cur_.fail("the hierarchy names unknown bone " + in_quotes(child));
    if (c->second == 0) cur_.fail("the hierarchy makes root a child of " + std::string(parent_name));
    if (c->second == p->second) cur_.fail("the hierarchy makes bone " + std::string(child) + " its own parent");
    AsfBone& bone = nodes_[c->second];
    if (bone.parent >= 0)
      cur_.fail("bone " + bone.name + " has two parents: " + nodes_[bone.parent].name + " (line " +
                std::to_string(bone.parent_line) + ") and " + std::string(parent_name));
    bone.parent = p->second;
    bone.parent_line = cur_.line_number();
    nodes_[p->second].children.push_back(c->second);
  }
}

// Nodes in depth-first order from the root, children in hierarchy order, so parents
// come first. Every bone must be reached: each has at most one parent, so a bone that
// is not reached is below a bone with no parent or on a cycle; say which.
std::vector<int> AsfParser::joint_order() const {
  const int n = static_cast<int>(nodes_.size());
  std::vector<int> order;
  std::vector<bool> reached(n, false);
  std::vector<int> stack{0};
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    reached[i] = true;
    order.push_back(i);
    for (auto c = nodes_[i].children.rbegin(); c != nodes_[i].children.rend(); ++c) stack.push_back(*c);
  }
  for (int i = 1; i < n; ++i) {
    if (reached[i]) continue;
    std::vector<bool> on_path(n, false);
    int x = i;
    while (nodes_[x].parent >= 0 && !on_path[x]) {
      on_path[x] = true;
      x = nodes_[x].parent;
    }
    const std::string what = "bone " + nodes_[i].name + " is not reachable from root";
    if (nodes_[x].parent < 0) {
      const std::string why = x == i ? ": the hierarchy gives it no parent"
                                     : ": the hierarchy gives its ancestor " + nodes_[x].name + " no parent";
      throw core::InputError(cur_.file(), nodes_[x].line, what + why);
    }
    // x is the first node seen twice: the cycle runs from x back to x.
    std::string cycle = nodes_[x].name;
    for (int y = nodes_[x].parent; y != x; y = nodes_[y].parent) cycle = nodes_[y].name + " -> " + cycle;
    cycle = nodes_[x].name + " -> " + cycle;
    throw core::InputError(cur_.file(), nodes_[x].parent_line,
                           what + ": the hierarchy has a cycle (parent -> child) " + cycle);
  }
  return order;
}

RawSkeleton AsfParser::build(const std::vector<int>& order) const {
  RawSkeleton sk;
  sk.metres_per_unit = 0.0254 / length_unit_;
  sk.degrees = degrees_;
  const double to_rad = degrees_ ? kPi / 180.0 : 1.0;
  std::vector<int> joint_of(nodes_.size(), -1);
  for (int node : order) {
    const AsfBone& bone = nodes_[node];
    const std::vector<Dof>& dofs = node == 0 ? root_order_ : bone.dofs;
    RawJoint j;
    j.name = bone.name;
    j.carried_by_own_rotation = true;
    j.first_channel = sk.channel_count;
    j.channel_count = static_cast<int>(dofs.size());
    sk.channel_count += j.channel_count;
    std::array<int, 3> rotation_slot{-1, -1, -1};
    for (int s = 0; s < j.channel_count; ++s) {
      const Dof d = dofs[s];
      if (is_rotation(d))
        rotation_slot[d - kRx] = s;
      else if (d == kLength)
        j.length_slot = s;
      else
        j.translation_slot[d - kTx] = s;
    }
    if (node == 0) {
      // The root composes its rotation channels in its `axis` order, and its
      // orientation is a fixed rotation in front of them.
      j.offset = glm::vec3(root_position_);
      j.pre = glm::mat3(compose(root_orientation_ * to_rad, root_axis_));
      for (auto a = root_axis_.rbegin(); a != root_axis_.rend(); ++a)
        if (rotation_slot[*a] >= 0) j.rotations.push_back({*a, rotation_slot[*a]});
    } else {
      j.parent = joint_of[bone.parent];
      j.offset = bone.length > 0 ? glm::vec3(glm::normalize(bone.direction) * bone.length) : glm::vec3(0.0f);
      const glm::dmat3 c = compose(bone.axis_angles * to_rad, bone.axis_order);
      j.pre = glm::mat3(c);
      j.post = glm::mat3(glm::transpose(c));
      // The dof listed first is applied first, so it is the rightmost factor.
      for (int s = j.channel_count - 1; s >= 0; --s)
        if (is_rotation(dofs[s])) j.rotations.push_back({dofs[s] - kRx, s});
    }
    joint_of[node] = static_cast<int>(sk.joints.size());
    sk.joints.push_back(std::move(j));
  }
  return sk;
}

std::string skeleton_label(const std::string& skeleton_source) {
  if (skeleton_source.empty()) return "the skeleton";
  return "skeleton " + std::filesystem::path(skeleton_source).filename().string();
}

}  // namespace

RawSkeleton parse_asf(std::string_view text, const std::string& file) { return AsfParser(text, file).parse(); }

RawSkeleton read_asf(const std::filesystem::path& path) { return parse_asf(read_file(path), path.string()); }

RawClip parse_amc(std::string_view text, const std::string& file, const RawSkeleton& skeleton,
                  const std::string& skeleton_source, double fps) {
  RawClip clip;
  clip.name = std::filesystem::path(file).stem().string();
  clip.source = file;
  clip.skeleton_source = skeleton_source;
  clip.fps = fps;
  clip.skeleton = skeleton;

  const std::string skel = skeleton_label(skeleton_source);
  const int n = static_cast<int>(skeleton.joints.size());
  const int cc = skeleton.channel_count;
  // Views into `skeleton`, which outlives this call (clip.skeleton may move on return).
  std::unordered_map<std::string_view, int> by_name;
  by_name.reserve(2 * n);
  int bones_with_dof = 0;
  for (int i = 0; i < n; ++i) {
    by_name.emplace(skeleton.joints[i].name, i);
    if (skeleton.joints[i].channel_count > 0) ++bones_with_dof;
  }

  // One pass over the bytes: lines, comments and tokens are found by the same scan
  // (AmcScanner), where splitting lines first read every byte twice; a line-by-line
  // memchr was 8% of `index`'s samples on the CMU sample (docs/speed-and-scale.md).
  AmcScanner cur(strip_bom(text), file);
  enum class Unit { kUnstated, kDegrees, kRadians } unit = Unit::kUnstated;
  int unit_line = 0;

  long number = 0;                  // the current frame's number as written
  int frame_line = 0;               // line of that number
  int frames = 0;                   // frames begun so far; the current one is frames - 1
  const char* first_frame_at = nullptr;  // where the first frame's number begins
  int seen = 0;                     // bones with dofs seen in the current frame
  std::vector<int> seen_in(n, -1);  // last frame each joint's line was in
  std::vector<int> seen_line(n, 0);
  // follow[0]: the first bone of the last frame; follow[j + 1]: the bone after j.
  std::vector<int> follow(n + 1, -1);
  int prev = 0;

  // Every bone with dofs must have had its line before the next frame or the end.
  auto finish_frame = [&](bool at_end) {
    if (frames == 0 || seen == bones_with_dof) return;
    for (int j = 0; j < n; ++j)
      if (skeleton.joints[j].channel_count > 0 && seen_in[j] != frames - 1)
        throw core::InputError(file, frame_line,
                               "frame " + std::to_string(number) + " has no line for bone " + skeleton.joints[j].name +
                                   (at_end ? " (the file ends before it)" : ""));
  };

  while (cur.next_line()) {
    const char* const line_start = cur.position();
    const std::string_view tok = cur.token();
    if (tok.empty()) continue;

    if (tok.front() == ':') {
      if (frames > 0) cur.fail("unexpected keyword " + in_quotes(tok) + " after the frames began");
      const std::string kw = lower(tok);
      Unit u = Unit::kUnstated;
      if (kw == ":degrees") u = Unit::kDegrees;
      if (kw == ":radians") u = Unit::kRadians;
      if (u != Unit::kUnstated) {
        if (unit != Unit::kUnstated && unit != u)
          cur.fail("both :DEGREES and :RADIANS are given (the other at line " + std::to_string(unit_line) + ")");
        unit = u;
        unit_line = cur.line_number();
      }
      continue;  // :FULLY-SPECIFIED and other header keywords carry nothing we need
    }

    // A lone integer starts a frame; bone lines always carry a name and values.
    long n_frame;
    if (cur.at_line_end() && parse_int(tok, n_frame)) {
      finish_frame(false);
      // Bounded so that number + 1 below cannot overflow.
      if (n_frame > std::numeric_limits<int>::max() || n_frame < -std::numeric_limits<int>::max())
        cur.fail("frame number " + in_quotes(tok) + " is too large");
      if (frames > 0 && n_frame != number + 1)
        cur.fail("frame numbers jump from " + std::to_string(number) + " to " + std::to_string(n_frame) +
                 " (expected " + std::to_string(number + 1) + ")");
      number = n_frame;
      frame_line = cur.line_number();
      ++frames;
      seen = 0;
      prev = 0;
      if (frames == 1) {
        first_frame_at = line_start;
      } else if (frames == 2) {
        // Room for as many frames as the rest of the file holds at the first frame's
        // length, and a few: growing by doubling copied and zeroed the values twice over.
        // The first frame is complete here (finish_frame), at least two bytes a value,
        // so this is at most about twice the file's size, however the file lies.
        const size_t per_frame = static_cast<size_t>(std::max<std::ptrdiff_t>(1, line_start - first_frame_at));
        const size_t left = static_cast<size_t>(cur.end() - first_frame_at);
        clip.values.reserve((left / per_frame + 8) * static_cast<size_t>(cc));
      }
      clip.values.resize(static_cast<size_t>(frames) * cc);  // within the reserve, or grows geometrically
      continue;
    }

    if (frames == 0) cur.fail("expected a frame number before the first bone line, found " + in_quotes(tok));
    const int frame = frames - 1;
    int j = follow[prev];
    if (j < 0 || skeleton.joints[j].name != tok) {
      const auto it = by_name.find(tok);
      if (it == by_name.end())
        cur.fail("frame " + std::to_string(number) + ": bone " + in_quotes(tok) + " is not in " + skel);
      j = it->second;
    }
    follow[prev] = j;
    prev = j + 1;

    const RawJoint& joint = skeleton.joints[j];
    if (seen_in[j] == frame)
      cur.fail("frame " + std::to_string(number) + ": bone " + joint.name + " appears twice (first at line " +
               std::to_string(seen_line[j]) + ")");
    seen_in[j] = frame;
    seen_line[j] = cur.line_number();
    if (joint.channel_count > 0) ++seen;

    float* dst = clip.values.data() + static_cast<size_t>(frame) * cc + joint.first_channel;
    int k = 0;
    for (; k < joint.channel_count; ++k) {
      const std::string_view v = cur.token();
      if (v.empty()) break;
      if (!parse_number(v, dst[k]) || !std::isfinite(dst[k]))
        cur.fail("frame " + std::to_string(number) + ": bone " + joint.name + ": expected a number, found " +
                 in_quotes(v));
    }
    if (k == joint.channel_count) {
      while (!cur.token().empty()) ++k;
    }
    if (k != joint.channel_count)
      cur.fail("frame " + std::to_string(number) + ": bone " + joint.name + " has " + std::to_string(k) + " values, " +
               skel + " gives it " + std::to_string(joint.channel_count) + " dof");
  }
  if (frames == 0) cur.fail("the file ends without any frames");
  finish_frame(true);
  clip.frame_count = frames;

  // skeleton.degrees describes `values`, so bring rotation channels to the ASF's unit.
  const bool file_degrees = unit == Unit::kUnstated ? skeleton.degrees : unit == Unit::kDegrees;
  if (file_degrees != skeleton.degrees) {
    const float scale = static_cast<float>(skeleton.degrees ? 180.0 / kPi : kPi / 180.0);
    std::vector<int> angle_channels;
    for (const RawJoint& joint : skeleton.joints)
      for (const RawRotation& r : joint.rotations) angle_channels.push_back(joint.first_channel + r.slot);
    for (int f = 0; f < frames; ++f) {
      float* v = clip.values.data() + static_cast<size_t>(f) * cc;
      for (int c : angle_channels) v[c] *= scale;
    }
  }
  return clip;
}

RawClip read_amc(const std::filesystem::path& path, const RawSkeleton& skeleton, const std::string& skeleton_source,
                 double fps) {
  return parse_file(
      path, [&](std::string_view text) { return parse_amc(text, path.string(), skeleton, skeleton_source, fps); });
}

}  // namespace s2m::indexer
