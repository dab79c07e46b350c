#include "viewer/timeline.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"

namespace s2m::viewer {

namespace {

// Seconds as people write them: "3", "2.992", "0.5".
std::string secs(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", s);
  std::string out = buf;
  while (out.size() > 1 && out.back() == '0') out.pop_back();
  if (out.back() == '.') out.pop_back();
  return out;
}

std::string time_text(const TimeValue& t) {
  if (!t.frames) return secs(t.value);
  return std::to_string(static_cast<long long>(std::llround(t.value))) + "f";
}

double source_seconds(const TimeValue& t, double fps) { return t.frames ? t.value / fps : t.value; }

TimeValue json_time(const nlohmann::json& v, const std::string& origin) {
  if (v.is_number()) {
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < 0) throw core::InputError(origin, "a time must be 0 or more seconds");
    return {x, false};
  }
  if (v.is_string()) return parse_time(v.get<std::string>(), origin);
  throw core::InputError(origin, "a time is a number of seconds or a string such as \"1.5\" or \"180f\"");
}

}  // namespace

TimeValue parse_time(std::string_view text, const std::string& origin) {
  TimeValue t;
  std::string_view num = text;
  if (!num.empty() && (num.back() == 'f' || num.back() == 'F')) {
    t.frames = true;
    num.remove_suffix(1);
  } else if (!num.empty() && num.back() == 's') {
    num.remove_suffix(1);
  }
  double v = 0;
  const auto [ptr, ec] = std::from_chars(num.data(), num.data() + num.size(), v);
  if (num.empty() || ec != std::errc() || ptr != num.data() + num.size() || !std::isfinite(v)) {
    throw core::InputError(origin,
                           "\"" + std::string(text) + "\" is not a time: write seconds (1.5) or source frames (180f)");
  }
  if (v < 0) throw core::InputError(origin, "\"" + std::string(text) + "\": times must be 0 or more");
  if (t.frames && v != std::floor(v))
    throw core::InputError(origin, "\"" + std::string(text) + "\": a frame number must be whole");
  t.value = v;
  return t;
}

ClipRange parse_clip_range(std::string_view spec) {
  ClipRange r;
  r.origin = "--clip " + std::string(spec);
  std::string_view rest = spec;
  if (const size_t at = rest.rfind('@'); at != std::string_view::npos) {
    r.at = parse_time(rest.substr(at + 1), r.origin);
    rest = rest.substr(0, at);
  }
  // Times never hold a ':', clip names may: the range follows the last one.
  const size_t colon = rest.rfind(':');
  r.clip = std::string(rest.substr(0, colon));
  if (colon != std::string_view::npos) {
    const std::string_view range = rest.substr(colon + 1);
    const size_t dash = range.find('-');
    if (dash == std::string_view::npos)
      throw core::InputError(r.origin, "expected NAME:START-END[@AT], e.g. walk:0.5-2.0 or walk:60f-240f@1.5");
    r.start = parse_time(range.substr(0, dash), r.origin);
    r.end = parse_time(range.substr(dash + 1), r.origin);
  }
  if (r.clip.empty()) throw core::InputError(r.origin, "the clip name is missing (NAME:START-END[@AT])");
  return r;
}

Timeline parse_timeline_json(std::string_view text, const std::string& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw core::InputError(file, std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object()) throw core::InputError(file, "a timeline is a JSON object with \"ranges\"");
  Timeline t;
  auto number = [&](const char* key) -> std::optional<double> {
    if (!j.contains(key)) return std::nullopt;
    if (!j[key].is_number()) throw core::InputError(file, std::string("\"") + key + "\" must be a number");
    return j[key].get<double>();
  };
  auto string = [&](const char* key) -> std::optional<std::string> {
    if (!j.contains(key)) return std::nullopt;
    if (!j[key].is_string()) throw core::InputError(file, std::string("\"") + key + "\" must be a string");
    return j[key].get<std::string>();
  };
  t.fps = number("fps");
  t.transition = number("transition");
  t.skeleton = string("skeleton");
  t.bind_pose = string("bind_pose");
  if (j.contains("camera")) {
    const auto& c = j["camera"];
    if (!c.is_object() || !c.contains("yaw") || !c.contains("pitch") || !c["yaw"].is_number() ||
        !c["pitch"].is_number())
      throw core::InputError(file, "\"camera\" must be {\"yaw\": degrees, \"pitch\": degrees}");
    t.camera = CameraAngles{c["yaw"].get<double>(), c["pitch"].get<double>()};
  }
  if (!j.contains("ranges") || !j["ranges"].is_array())
    throw core::InputError(file, "needs an array \"ranges\" of {\"clip\": NAME, \"start\": s, \"end\": s, \"at\": s}");
  const auto& ranges = j["ranges"];
  for (size_t i = 0; i < ranges.size(); ++i) {
    const auto& x = ranges[i];
    ClipRange r;
    r.origin = file + ": ranges[" + std::to_string(i) + "]";
    if (!x.is_object() || !x.contains("clip") || !x["clip"].is_string())
      throw core::InputError(r.origin, "each range needs \"clip\": NAME");
    r.clip = x["clip"].get<std::string>();
    if (x.contains("start")) r.start = json_time(x["start"], r.origin + ".start");
    if (x.contains("end")) r.end = json_time(x["end"], r.origin + ".end");
    if (x.contains("at")) r.at = json_time(x["at"], r.origin + ".at");
    if (x.contains("clamp")) r.clamp_to_clip = x["clamp"].is_boolean() && x["clamp"].get<bool>();
    t.ranges.push_back(std::move(r));
  }
  return t;
}

Timeline read_timeline(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw core::InputError(path.string(), "cannot open the timeline file");
  std::ostringstream s;
  s << in.rdbuf();
  return parse_timeline_json(s.str(), path.string());
}

Timeline timeline_from_query(std::string_view text, const std::string& file, int top, double window_s) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw core::InputError(file, std::string("not valid JSON (expected the output of `query --json`): ") + e.what());
  }
  if (!j.is_object() || !j.contains("poses") || !j["poses"].is_array())
    throw core::InputError(file, "expected the output of `query --json` (an object with \"poses\")");
  Timeline t;
  for (size_t p = 0; p < j["poses"].size(); ++p) {
    const auto& pose = j["poses"][p];
    if (!pose.contains("results") || !pose["results"].is_array()) continue;
    const auto& results = pose["results"];
    for (size_t i = 0; i < results.size() && static_cast<int>(i) < top; ++i) {
      const auto& x = results[i];
      ClipRange r;
      r.origin = file + ": poses[" + std::to_string(p) + "].results[" + std::to_string(i) + "]";
      if (!x.contains("clip") || !x["clip"].is_string() || !x.contains("time") || !x["time"].is_number())
        throw core::InputError(r.origin, "a result needs \"clip\" and \"time\"");
      r.clip = x["clip"].get<std::string>();
      const double time = x["time"].get<double>();
      r.start = TimeValue{std::max(0.0, time - window_s), false};
      r.end = TimeValue{time + window_s, false};
      r.clamp_to_clip = true;
      if (!t.camera && x.contains("yaw") && x.contains("pitch") && x["yaw"].is_number() && x["pitch"].is_number())
        t.camera = CameraAngles{x["yaw"].get<double>(), x["pitch"].get<double>()};
      t.ranges.push_back(std::move(r));
    }
  }
  if (t.ranges.empty()) throw core::InputError(file, "the query found no results to blend");
  return t;
}

std::string timeline_to_json(const Timeline& t) {
  nlohmann::json j;
  if (t.fps) j["fps"] = *t.fps;
  if (t.transition) j["transition"] = *t.transition;
  if (t.skeleton) j["skeleton"] = *t.skeleton;
  if (t.bind_pose) j["bind_pose"] = *t.bind_pose;
  if (t.camera) j["camera"] = {{"yaw", t.camera->yaw}, {"pitch", t.camera->pitch}};
  j["ranges"] = nlohmann::json::array();
  auto time = [](const TimeValue& v) -> nlohmann::json {
    if (v.frames) return time_text(v);
    return v.value;
  };
  for (const ClipRange& r : t.ranges) {
    nlohmann::json x = {{"clip", r.clip}};
    if (r.start) x["start"] = time(*r.start);
    if (r.end) x["end"] = time(*r.end);
    if (r.at) x["at"] = time(*r.at);
    if (r.clamp_to_clip) x["clamp"] = true;
    j["ranges"].push_back(std::move(x));
  }
  return j.dump(2) + "\n";
}

int find_clip(const core::MotionDb& db, const std::string& name, const std::string& origin) {
  for (size_t i = 0; i < db.clips.size(); ++i)
    if (db.clips[i].name == name) return static_cast<int>(i);
  std::string list;
  for (size_t i = 0; i < db.clips.size() && i < 12; ++i) list += (i ? ", " : "") + db.clips[i].name;
  if (db.clips.size() > 12) list += ", ...";
  throw core::InputError(origin, "unknown clip \"" + name + "\" (the database has " + std::to_string(db.clips.size()) +
                                     (db.clips.size() == 1 ? " clip: " : " clips: ") + list + ")");
}

std::vector<ResolvedRange> resolve_timeline(const Timeline& timeline, const core::MotionDb& db, double fps,
                                            double transition) {
  if (timeline.ranges.empty())
    throw core::InputError("",
                           "empty timeline: give --clip NAME:START-END, --timeline FILE.json or --from-query "
                           "QUERY.json");
  std::vector<ResolvedRange> out;
  for (const ClipRange& c : timeline.ranges) {
    ResolvedRange r;
    r.clip = find_clip(db, c.clip, c.origin);
    const core::ClipInfo& info = db.clips[static_cast<size_t>(r.clip)];
    const double duration = info.frame_count / info.fps;
    const double last = (info.frame_count - 1) / info.fps;
    r.start = c.start ? source_seconds(*c.start, info.fps) : 0.0;
    r.end = c.end ? source_seconds(*c.end, info.fps) : last;
    const std::string given = (c.start ? time_text(*c.start) : "0") + "-" + (c.end ? time_text(*c.end) : "end");
    const std::string clip_span =
        "(0-" + secs(duration) + " s, " + std::to_string(info.frame_count) + " frames at " + secs(info.fps) + " fps)";
    if (r.end < r.start)
      throw core::InputError(c.origin, "end " + secs(r.end) + " s is before start " + secs(r.start) + " s");
    if (c.clamp_to_clip) {
      r.end = std::min(r.end, last);
      r.start = std::min(r.start, r.end);
    }
    // A range may end one frame past the last (a 360-frame clip at 120 fps is "0-3 s");
    // sampling holds the last frame there.
    if (r.start > duration + 1e-9 || r.end > duration + 1e-9)
      throw core::InputError(c.origin, "range " + given + " (" + secs(r.start) + "-" + secs(r.end) +
                                           " s) is outside clip " + info.name + " " + clip_span);
    // Only a one-frame clip (a pose) makes a range of no length.
    if (!(r.end > r.start) && info.frame_count > 1)
      throw core::InputError(
          c.origin, "range " + given + " of clip " + info.name + " is empty (start = end = " + secs(r.start) + " s)");
    r.label = info.name + " " + secs(r.start) + "-" + secs(r.end) + " s";
    if (c.at) {
      r.at = c.at->frames ? c.at->value / fps : c.at->value;
    } else if (out.empty()) {
      r.at = 0;
    } else {
      const ResolvedRange& prev = out.back();
      const double overlap = std::max(0.0, std::min({transition, prev.duration() / 2, r.duration() / 2}));
      r.at = std::max(0.0, prev.out_end() - overlap);
    }
    out.push_back(std::move(r));
  }
  std::stable_sort(out.begin(), out.end(), [](const ResolvedRange& a, const ResolvedRange& b) { return a.at < b.at; });
  for (size_t i = 1; i < out.size(); ++i) {
    if (out[i].out_end() <= out[i - 1].out_end() + 1e-9)
      throw core::InputError("", "range " + out[i].label + " at " + secs(out[i].at) + "-" + secs(out[i].out_end()) +
                                     " s lies inside range " + out[i - 1].label + " at " + secs(out[i - 1].at) + "-" +
                                     secs(out[i - 1].out_end()) +
                                     " s on the timeline: ranges may overlap only where one ends and the next begins");
    if (i >= 2 && out[i].at < out[i - 2].out_end() - 1e-9)
      throw core::InputError("", "ranges " + out[i - 2].label + ", " + out[i - 1].label + " and " + out[i].label +
                                     " overlap at once around " + secs(out[i].at) +
                                     " s on the timeline: a transition blends two ranges, not three");
  }
  return out;
}

}  // namespace s2m::viewer
