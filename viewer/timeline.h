#pragma once
// The timeline a blend is made from: ranges of clips placed on the output's time axis
// (Yoo 2012, section 3.5, Figure 3.10). The command line and the sketch pad build it
// from `--clip` arguments, a timeline JSON file or a query's results (app/timeline_io.h
// reads and writes those formats); here it is checked against the database and placed
// on the output's time axis.

#include <optional>
#include <string>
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

// A camera, radians (core/camera.h).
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

// Seconds as people write them ("3", "2.992", "0.5"), and a time as it was given ("1.5", "180f").
std::string secs(double seconds);
std::string time_text(const TimeValue& t);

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

}  // namespace s2m::viewer
