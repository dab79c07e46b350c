#pragma once
// The timeline a blend is made from: ranges of clips placed on the output's time axis
// (Yoo 2012, section 3.5, Figure 3.10). It comes from `--clip NAME:START-END[@AT]`
// arguments, from a timeline JSON file, or from the output of `query --json`.
//
// Timeline JSON (every field but "ranges" optional):
//   {
//     "fps": 30,                               output frames per second
//     "transition": 0.4,                       seconds of overlap for ranges without "at"
//     "skeleton": "walk",                      clip whose bone lengths the output uses
//     "bind_pose": "rest" | "mean",
//     "camera": {"yaw": 30.0, "pitch": 10.0},  degrees: the default camera of `render`
//     "ranges": [
//       {"clip": "walk", "start": 0.5, "end": 2.0},        seconds in the clip
//       {"clip": "run", "start": "30f", "end": "150f", "at": 1.8},
//       {"clip": "jump"}                                    the whole clip
//     ]
//   }
// A time is a number of seconds (1.5, or the string "1.5") or a frame count ("180f":
// source frames for start and end, output frames for at). "at" is where the range
// starts on the output timeline; without it a range starts `transition` seconds before
// the previous one ends, so the two blend over that overlap.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/database.h"

namespace s2m::viewer {

struct TimeValue {
  double value = 0;
  bool frames = false;  // `value` counts frames rather than seconds
};

struct ClipRange {
  std::string clip;
  std::optional<TimeValue> start, end;  // absent: the clip's first / last frame
  std::optional<TimeValue> at;          // absent: follow the previous range
  // A range made from a query result reaches past the clip when the match is near its
  // start or end: it is cut to the clip instead of being an error.
  bool clamp_to_clip = false;
  std::string origin;  // where the range was given, for messages: "--clip walk:1-2"
};

// Camera angles in degrees, as `query --json` prints them.
struct CameraAngles {
  double yaw = 0, pitch = 0;
};

struct Timeline {
  std::vector<ClipRange> ranges;
  // Settings the file may carry; command-line flags override them.
  std::optional<double> fps, transition;
  std::optional<std::string> skeleton, bind_pose;
  std::optional<CameraAngles> camera;
};

// "180f" or "1.5" (seconds). Throws InputError naming `origin`.
TimeValue parse_time(std::string_view text, const std::string& origin);

// NAME, NAME:START-END or either with @AT. Throws InputError("--clip SPEC", ...).
ClipRange parse_clip_range(std::string_view spec);

// A timeline JSON file (format above). Throws InputError naming the file and the field.
Timeline parse_timeline_json(std::string_view text, const std::string& file);
Timeline read_timeline(const std::filesystem::path& path);

// The timeline of a `query --json` result: for each sketched pose in order, its first
// `top` results, each the range of `window_s` seconds either side of the matched
// snapshot (cut to the clip). The camera is the first result's.
Timeline timeline_from_query(std::string_view text, const std::string& file, int top, double window_s);

// The JSON of a timeline, in the format parse_timeline_json reads.
std::string timeline_to_json(const Timeline& timeline);

// A range checked against the database: source seconds and output seconds.
struct ResolvedRange {
  int clip = -1;      // index into MotionDb::clips
  double start = 0;   // seconds from the clip's first frame
  double end = 0;     // seconds, > start
  double at = 0;      // seconds on the output timeline where `start` plays
  std::string label;  // "walk 0.50-2.00 s", for messages and reports
  double duration() const { return end - start; }
  double out_end() const { return at + duration(); }
};

// Checks every range against `db` and places it on the output timeline (`fps` gives
// output frames for "at" in frames; `transition` the overlap of ranges without "at",
// at most half of either range). Ranges are returned in timeline order. Throws
// InputError for an empty timeline, an unknown clip (listing the database's clips), a
// range outside its clip, an end before its start, and ranges that overlap more than
// their neighbours (a range inside another, or three at once).
std::vector<ResolvedRange> resolve_timeline(const Timeline& timeline, const core::MotionDb& db, double fps,
                                            double transition);

// Index of a clip by name, or throws the "unknown clip" InputError naming `origin`.
int find_clip(const core::MotionDb& db, const std::string& name, const std::string& origin);

}  // namespace s2m::viewer
