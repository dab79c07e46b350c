#pragma once
// The text formats of a timeline (viewer/timeline.h), at the command line's edge:
// `--clip NAME:START-END[@AT]` arguments, the timeline JSON file, and a query's results
// as `query --json` prints them.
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
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "viewer/timeline.h"

namespace s2m::app {

// "180f" or "1.5" (seconds). Throws InputError naming `origin`.
viewer::TimeValue parse_time(std::string_view text, const std::string& origin);

// NAME, NAME:START-END or either with @AT. Throws InputError("--clip SPEC", ...).
viewer::ClipRange parse_clip_range(std::string_view spec);

// A timeline JSON file (format above). Throws InputError naming the file and the field.
viewer::Timeline parse_timeline_json(std::string_view text, const std::string& file);
viewer::Timeline read_timeline(const std::filesystem::path& path);

// The JSON of a timeline, in the format parse_timeline_json reads.
std::string timeline_to_json(const viewer::Timeline& timeline);

// The timeline of a query's results (`query --json`, result_json.h): for each sketched
// pose in order, its first `top` results, each the range of `window_s` seconds either
// side of the matched snapshot (cut to the clip). The camera is the first result's.
// `file` names the source in messages.
viewer::Timeline timeline_from_query(const nlohmann::json& results, const std::string& file, int top,
                                     double window_s);

// Fills the settings a timeline leaves out (fps 30, transition `default_transition`) and
// checks them: fps within 1..240, transition 0..10 s, bind pose "rest" or "mean".
// Throws InputError naming `file`.
void settle_timeline(viewer::Timeline& timeline, const std::string& file, double default_transition);

}  // namespace s2m::app
