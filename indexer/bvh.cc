// BVH (Biovision hierarchy) reader: HIERARCHY into RawSkeleton, MOTION into RawClip values.
//
// The hierarchy is read as a token stream that crosses lines (so `JOINT Foo {` and `{` on
// its own line both work); the few constructs that are line-bound in practice (a joint's
// name, OFFSET's three numbers, CHANNELS' count and names, the MOTION header) are read
// from their own line so that a missing value is reported there instead of swallowing
// the next keyword. Frames are read as a stream of channel_count numbers per frame that
// may wrap across lines but must end at a line end.

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "indexer/readers.h"
#include "indexer/text.h"

namespace s2m::indexer {

namespace {

// What was found where something else was expected: the quoted token, or where the text ended.
std::string or_end_of_file(std::string_view tok) { return tok.empty() ? "the end of the file" : in_quotes(tok); }
std::string or_end_of_line(std::string_view tok) { return tok.empty() ? "the end of the line" : in_quotes(tok); }

// Whitespace-separated tokens of the whole text with the line they are on.
class TokenStream {
 public:
  TokenStream(std::string_view text, const std::string& file) : cur_(text, file) {}

  // The next token, moving to later lines as needed; empty at the end of the text.
  std::string_view next() {
    for (;;) {
      const std::string_view tok = next_token(rest_);
      if (!tok.empty()) return tok;
      if (!cur_.next(rest_)) return {};
    }
  }
  // The next token of the current line only; empty at the line's end.
  std::string_view next_on_line() { return next_token(rest_); }
  std::string_view peek_on_line() const {
    std::string_view r = rest_;
    return next_token(r);
  }

  // The line of the token last returned (the last line once the text is exhausted).
  int line() const { return cur_.line_number(); }
  LineCursor& cursor() { return cur_; }
  [[noreturn]] void fail(const std::string& message) const { cur_.fail(message); }
  [[noreturn]] void fail_at(int line, const std::string& message) const {
    throw core::InputError(cur_.file(), line, message);
  }

 private:
  LineCursor cur_;
  std::string_view rest_;  // the unread part of the current line
};

// Channel name -> (is_rotation, axis); false when the name is not a BVH channel.
bool parse_channel(std::string_view name, bool& rotation, int& axis) {
  static constexpr std::string_view kNames[6] = {"xposition", "yposition", "zposition",
                                                 "xrotation", "yrotation", "zrotation"};
  for (int i = 0; i < 6; ++i) {
    if (iequals(name, kNames[i])) {
      rotation = i >= 3;
      axis = i % 3;
      return true;
    }
  }
  return false;
}

// Builds the skeleton from HIERARCHY ... up to, not including, MOTION.
class HierarchyParser {
 public:
  HierarchyParser(TokenStream& tokens, RawSkeleton& skeleton) : in_(tokens), sk_(skeleton) {}

  void parse() {
    const std::string_view first = in_.next();
    if (!iequals(first, "HIERARCHY"))
      in_.fail("expected HIERARCHY at the start of the file, found " + or_end_of_file(first));
    const std::string_view root = in_.next();
    if (!iequals(root, "ROOT")) in_.fail("expected ROOT after HIERARCHY, found " + or_end_of_file(root));
    const int root_line = in_.line();
    open_joint(-1, read_name("ROOT"), "ROOT", root_line);

    // An explicit stack rather than recursion: a hostile file nesting a million joints
    // must get an error or a skeleton, never a stack overflow.
    while (!open_.empty()) {
      const std::string_view tok = in_.next();
      const int line = in_.line();
      Open& top = open_.back();
      if (tok.empty()) {
        in_.fail("the hierarchy ends inside " + what(top) + ": expected } (" + std::to_string(open_.size()) +
                 " still open)");
      } else if (tok == "}") {
        if (!top.has_offset) in_.fail(what(top) + " closes without an OFFSET");
        open_.pop_back();
      } else if (iequals(tok, "OFFSET")) {
        if (top.has_offset) in_.fail(what(top) + " has a second OFFSET");
        if (top.has_children) in_.fail("the OFFSET of " + what(top) + " must come before its children");
        read_offset(sk_.joints[top.joint]);
        top.has_offset = true;
      } else if (iequals(tok, "CHANNELS") && !top.end_site) {
        if (top.has_channels) in_.fail(what(top) + " has a second CHANNELS");
        // Frame values follow the order of CHANNELS lines in the file; requiring them
        // before the children keeps that the same as joints[] order.
        if (top.has_children) in_.fail("the CHANNELS of " + what(top) + " must come before its children");
        read_channels(top.joint);
        top.has_channels = true;
      } else if (iequals(tok, "JOINT") && !top.end_site) {
        top.has_children = true;
        const int parent = top.joint;  // `top` dangles once open_joint grows the stack
        open_joint(parent, read_name("JOINT"), "JOINT", line);
      } else if (iequals(tok, "End") && !top.end_site) {
        const std::string_view site = in_.next_on_line();
        if (!iequals(site, "Site"))
          in_.fail("expected \"End Site\", found \"End\" followed by " +
                   (site.empty() ? std::string("nothing") : in_quotes(site)));
        top.has_children = true;
        const int parent = top.joint;
        expect_open_brace("End Site");
        open_joint(parent, sk_.joints[parent].name + "_End", "End Site", line);
        open_.back().end_site = true;
      } else if (iequals(tok, "MOTION")) {
        in_.fail("MOTION inside " + what(top) + ": unbalanced braces, expected } (" + std::to_string(open_.size()) +
                 " still open)");
      } else if (top.end_site) {
        in_.fail("expected OFFSET or } in " + what(top) + ", found " + in_quotes(tok));
      } else if (iequals(tok, "ROOT")) {
        in_.fail("expected JOINT, End Site, OFFSET, CHANNELS or } in " + what(top) + ", found a second ROOT inside it");
      } else {
        in_.fail("expected JOINT, End Site, OFFSET, CHANNELS or } in " + what(top) + ", found " + in_quotes(tok));
      }
    }
  }

 private:
  struct Open {
    int joint;
    bool end_site = false;
    bool has_offset = false;
    bool has_channels = false;
    bool has_children = false;
  };

  std::string what(const Open& o) const {
    const std::string& name = sk_.joints[o.joint].name;
    if (o.end_site) return "the End Site of " + name.substr(0, name.size() - 4);
    return (o.joint == 0 ? "ROOT " : "JOINT ") + name;
  }

  // The name after ROOT/JOINT: the rest of the keyword's line up to an optional `{`
  // (names with blanks are joined by one space). The `{` itself is consumed here.
  std::string read_name(std::string_view keyword) {
    std::string name;
    bool brace = false;
    for (std::string_view tok = in_.next_on_line(); !tok.empty(); tok = in_.next_on_line()) {
      if (tok == "{") {
        brace = true;
        break;
      }
      if (!name.empty()) name += ' ';
      name += tok;
    }
    if (name.empty()) in_.fail("expected a joint name after " + std::string(keyword));
    if (!brace) expect_open_brace(std::string(keyword) + " " + name);
    return name;
  }

  // The `{` that opens a block, on the keyword's line or a later one.
  void expect_open_brace(const std::string& after) {
    const std::string_view tok = in_.next();
    if (tok != "{") in_.fail("expected { after " + after + ", found " + or_end_of_file(tok));
  }

  // `line` is where the ROOT/JOINT/End keyword is, for the duplicate-name message.
  void open_joint(int parent, std::string name, std::string_view keyword, int line) {
    const auto [it, inserted] = first_line_.try_emplace(name, line);
    if (!inserted) {
      in_.fail_at(line, "duplicate joint name " + in_quotes(name) + " (" + std::string(keyword) + "; first at line " +
                            std::to_string(it->second) + ")");
    }
    RawJoint j;
    j.name = std::move(name);
    j.parent = parent;
    j.first_channel = sk_.channel_count;  // channel-less joints point past the last channel so far
    sk_.joints.push_back(std::move(j));
    open_.push_back(Open{static_cast<int>(sk_.joints.size()) - 1});
  }

  void read_offset(RawJoint& j) {
    for (int a = 0; a < 3; ++a) {
      const std::string_view tok = in_.next_on_line();
      const float v = static_cast<float>(expect_number(in_.cursor(), tok, "a number for OFFSET of " + j.name));
      if (!std::isfinite(v)) in_.fail("OFFSET of " + j.name + " has " + in_quotes(tok) + ", expected a finite number");
      j.offset[a] = v;
    }
  }

  void read_channels(int joint) {
    RawJoint& j = sk_.joints[joint];
    const std::string_view count_tok = in_.next_on_line();
    long count = 0;
    if (!parse_int(count_tok, count) || count < 0) {
      in_.fail("expected a channel count (0 to 6) after CHANNELS of " + j.name + ", found " +
               or_end_of_line(count_tok));
    }
    // The names are counted on this line: a count that disagrees with them is an error,
    // not a reason to read keywords of the next line as channel names. Anything after
    // the names that is not a channel (a `}` of a one-line block) is left for the caller.
    int listed = 0;
    bool seen[2][3] = {};
    for (std::string_view tok = in_.peek_on_line(); !tok.empty(); tok = in_.peek_on_line()) {
      bool rotation = false;
      int axis = 0;
      if (!parse_channel(tok, rotation, axis)) {
        if (tok == "}" || iequals(tok, "JOINT") || iequals(tok, "End")) break;
        in_.fail("unknown channel " + in_quotes(tok) + " in CHANNELS of " + j.name +
                 "; expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation");
      }
      in_.next_on_line();
      if (seen[rotation][axis]) in_.fail("channel " + in_quotes(tok) + " is listed twice in CHANNELS of " + j.name);
      seen[rotation][axis] = true;
      if (rotation) {
        j.rotations.push_back(RawRotation{axis, listed});
      } else {
        j.translation_slot[axis] = listed;
      }
      ++listed;
    }
    if (listed != count) {
      in_.fail("CHANNELS of " + j.name + " says " + std::to_string(count) + " but lists " + std::to_string(listed) +
               " channel names");
    }
    j.first_channel = sk_.channel_count;
    j.channel_count = listed;
    sk_.channel_count += listed;
  }

  TokenStream& in_;
  RawSkeleton& sk_;
  std::vector<Open> open_;
  std::unordered_map<std::string, int> first_line_;  // joint name -> line it was declared on
};

// The value after `label` (which ends in ':'), written "Label: v" or "Label:v": nullopt
// when `tok` is not the label, empty when the line ends after it.
std::optional<std::string_view> label_value(TokenStream& in, std::string_view tok, std::string_view label) {
  if (tok.size() > label.size() && iequals(tok.substr(0, label.size()), label)) return tok.substr(label.size());
  if (!iequals(tok, label)) return std::nullopt;
  return in.next_on_line();
}

// MOTION, `Frames: N`, `Frame Time: t`. Returns N; sets clip.fps. `frames_line` gets the
// line of `Frames:` for the truncation message.
int read_motion_header(TokenStream& in, RawClip& clip, int& frames_line) {
  const std::string_view motion = in.next();
  if (motion == "}") in.fail("unbalanced braces: a } after the ROOT joint was already closed");
  if (iequals(motion, "ROOT")) in.fail("a second ROOT: one skeleton per BVH file is supported");
  if (!iequals(motion, "MOTION")) in.fail("expected MOTION after the hierarchy, found " + or_end_of_file(motion));

  const std::string_view frames_tok = in.next();
  frames_line = in.line();
  const std::optional<std::string_view> n_tok = label_value(in, frames_tok, "Frames:");
  if (!n_tok) in.fail("expected \"Frames: N\" after MOTION, found " + or_end_of_file(frames_tok));
  long n = 0;
  if (!parse_int(*n_tok, n) || n < 0 || n > INT_MAX) {
    in.fail("Frames: expects a whole number of frames, 0 or more, found " + or_end_of_line(*n_tok));
  }

  const std::string_view frame_tok = in.next();
  std::optional<std::string_view> t_tok;
  if (iequals(frame_tok, "Frame")) t_tok = label_value(in, in.next_on_line(), "Time:");
  if (!t_tok) in.fail("expected \"Frame Time: seconds\" after Frames:, found " + or_end_of_file(frame_tok));
  double t = 0;
  if (!parse_number(*t_tok, t) || !std::isfinite(t) || t <= 0) {
    in.fail("Frame Time: expects seconds per frame, a number above 0, found " + or_end_of_line(*t_tok));
  }
  if (const std::string_view extra = in.next_on_line(); !extra.empty()) {
    in.fail("unexpected " + in_quotes(extra) + " after Frame Time: (frame values start on the next line)");
  }
  clip.fps = 1.0 / t;
  // Frame times are printed with few digits (".0083333"): snap a rate that is an integer
  // to within 0.01% to it, so 120 fps stays 120.
  if (const double r = std::round(clip.fps); r > 0 && std::abs(clip.fps - r) < 1e-4 * r) clip.fps = r;
  return static_cast<int>(n);
}

// One frame value. Float parsing first (the common, fast path); a value float cannot hold
// is retried as a double so that "1e-50" reads as 0 and "1e39" is reported as too large.
bool parse_value(std::string_view tok, float& out) {
  if (parse_number(tok, out)) return true;
  double d = 0;
  if (!parse_number(tok, d)) return false;
  out = static_cast<float>(d);
  return true;
}

void read_frames(LineCursor& cur, RawClip& clip, int frame_count, int frames_line, size_t text_bytes) {
  const int n = clip.skeleton.channel_count;
  // A lying Frames: must not make us allocate gigabytes: every value takes at least two
  // bytes ("0 "), so never reserve more than the file could hold.
  const uint64_t wanted = static_cast<uint64_t>(frame_count) * static_cast<uint64_t>(n);
  clip.values.reserve(static_cast<size_t>(std::min<uint64_t>(wanted, text_bytes / 2 + 1)));

  std::string_view line;
  for (int f = 0; f < frame_count; ++f) {
    int start_line = 0;  // line where this frame's first value is
    int found = 0;       // values of this frame read so far
    while (found < n) {
      if (!cur.next(line)) {
        if (found == 0) {
          throw core::InputError(cur.file(), frames_line,
                                 "Frames: says " + std::to_string(frame_count) + " but the file ends after " +
                                     std::to_string(f) + " frames (line " + std::to_string(cur.line_number()) +
                                     "): truncated file?");
        }
        throw core::InputError(cur.file(), start_line,
                               "frame " + std::to_string(f) + " has " + std::to_string(found) +
                                   " values, the hierarchy needs " + std::to_string(n) +
                                   " (the file ends there: truncated file?)");
      }
      std::string_view rest = line;
      std::string_view tok = next_token(rest);
      if (tok.empty()) continue;  // blank lines carry nothing, even inside a wrapped frame
      if (start_line == 0) start_line = cur.line_number();
      const int found_before_line = found;
      for (; !tok.empty(); tok = next_token(rest)) {
        if (found == n) {
          // The frame is complete but this line goes on. Count what is on the line to
          // tell a long line from a short earlier line (or a wrapped frame gone wrong).
          int on_line = found - found_before_line;
          for (; !tok.empty(); tok = next_token(rest)) ++on_line;
          const std::string needs = ", the hierarchy needs " + std::to_string(n);
          const std::string frame = "frame " + std::to_string(f);
          if (start_line == cur.line_number()) cur.fail(frame + " has " + std::to_string(on_line) + " values" + needs);
          if (on_line >= n) {
            // This line holds a whole frame by itself: the lines before it were short.
            const int last_short = cur.line_number() - 1;
            const std::string where =
                start_line == last_short ? ""
                                         : " on lines " + std::to_string(start_line) + "-" + std::to_string(last_short);
            throw core::InputError(cur.file(), start_line,
                                   frame + " has " + std::to_string(found_before_line) + " values" + where + needs);
          }
          cur.fail(frame + ", which starts at line " + std::to_string(start_line) + ", has " +
                   std::to_string(found_before_line + on_line) + " values by the end of this line" + needs);
        }
        float v;
        if (!parse_value(tok, v)) {
          cur.fail("frame " + std::to_string(f) + ": expected a number for value " + std::to_string(found) +
                   ", found " + in_quotes(tok));
        }
        if (!std::isfinite(v)) {
          cur.fail("frame " + std::to_string(f) + ": value " + std::to_string(found) + " is " + in_quotes(tok) +
                   ", expected a finite number");
        }
        clip.values.push_back(v);
        ++found;
      }
    }
  }
  // Data past the last frame: whole frames, one a line, are frames that Frames: did not
  // count (exporters that write N+1 frames; Blender reads them all), read with a note.
  // Anything else means Frames: or the hierarchy is wrong, and stopping silently would
  // hide that.
  int extra = 0;
  std::vector<float> frame;
  while (cur.next(line)) {
    std::string_view rest = line;
    std::string_view tok = next_token(rest);
    if (tok.empty()) continue;
    frame.clear();
    bool whole = true;
    for (; !tok.empty() && whole; tok = next_token(rest)) {
      float v;
      whole = parse_value(tok, v) && std::isfinite(v) && static_cast<int>(frame.size()) < n;
      if (whole) frame.push_back(v);
    }
    if (!whole || static_cast<int>(frame.size()) != n || frame_count + extra == INT_MAX)
      cur.fail("more frame values than Frames: " + std::to_string(frame_count) + " says (the hierarchy needs " +
               std::to_string(n) + " per frame)");
    clip.values.insert(clip.values.end(), frame.begin(), frame.end());
    ++extra;
  }
  if (extra > 0) {
    clip.frame_count = frame_count + extra;
    clip.notes.push_back("Frames: says " + std::to_string(frame_count) + " (line " + std::to_string(frames_line) +
                         ") but " + std::to_string(frame_count + extra) + " whole frames follow; all are read");
  }
}

// Position channels on a joint are its translation from the parent in place of its
// OFFSET, as Blender's importer reads them (io_anim_bvh: the bone's location is the
// channels minus the rest head), on the root and on any other joint.
void use_positions_as_blender_does(RawSkeleton& sk) {
  for (RawJoint& j : sk.joints) {
    const auto& slot = j.translation_slot;
    j.translation_replaces_offset = slot[0] >= 0 || slot[1] >= 0 || slot[2] >= 0;
  }
}

}  // namespace

RawClip parse_bvh(std::string_view text, const std::string& file) {
  RawClip clip;
  clip.name = std::filesystem::path(file).stem().string();
  clip.source = file;
  clip.skeleton_source = file;
  clip.skeleton.degrees = true;
  clip.skeleton.metres_per_unit = 1.0;  // BVH states no unit; the builder decides

  // A UTF-8 byte order mark, which some Windows exporters write, is not part of HIERARCHY.
  text = strip_bom(text);
  TokenStream in(text, file);
  HierarchyParser(in, clip.skeleton).parse();
  int frames_line = 0;
  clip.frame_count = read_motion_header(in, clip, frames_line);
  // The header's line is fully read (read_motion_header checked), so the cursor now
  // stands at the first frame line.
  LineCursor& cur = in.cursor();
  read_frames(cur, clip, clip.frame_count, frames_line, text.size());
  use_positions_as_blender_does(clip.skeleton);
  return clip;
}

RawClip read_bvh(const std::filesystem::path& path) {
  return parse_file(path, [&](std::string_view text) { return parse_bvh(text, path.string()); });
}

}  // namespace s2m::indexer
