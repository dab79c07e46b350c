#include "app/timeline_io.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/json_text.h"

namespace s2m::app {

namespace {

double radians(double degrees) { return degrees * M_PI / 180; }
double degrees(double radians) { return radians * 180 / M_PI; }

viewer::TimeValue json_time(const nlohmann::json& v, const std::string& origin) {
  if (v.is_number()) {
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < 0) throw core::InputError(origin, "a time must be 0 or more seconds");
    return {x, false};
  }
  if (v.is_string()) return parse_time(v.get<std::string>(), origin);
  throw core::InputError(origin, "a time is a number of seconds or a string such as \"1.5\" or \"180f\"");
}

}  // namespace

viewer::TimeValue parse_time(std::string_view text, const std::string& origin) {
  viewer::TimeValue t;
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

viewer::ClipRange parse_clip_range(std::string_view spec) {
  viewer::ClipRange r;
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

viewer::Timeline parse_timeline_json(std::string_view text, const std::string& file) {
  const nlohmann::json j = core::parse_json(text, file);
  if (!j.is_object()) throw core::InputError(file, "a timeline is a JSON object with \"ranges\"");
  viewer::Timeline t;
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
    t.camera = viewer::CameraAngles{radians(c["yaw"].get<double>()), radians(c["pitch"].get<double>())};
  }
  if (!j.contains("ranges") || !j["ranges"].is_array())
    throw core::InputError(file, "needs an array \"ranges\" of {\"clip\": NAME, \"start\": s, \"end\": s, \"at\": s}");
  const auto& ranges = j["ranges"];
  for (size_t i = 0; i < ranges.size(); ++i) {
    const auto& x = ranges[i];
    viewer::ClipRange r;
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

viewer::Timeline read_timeline(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw core::InputError(path.string(), "cannot open the timeline file");
  std::ostringstream s;
  s << in.rdbuf();
  return parse_timeline_json(s.str(), path.string());
}

viewer::Timeline timeline_from_query(const nlohmann::json& j, const std::string& file, int top, double window_s) {
  if (!j.is_object() || !j.contains("poses") || !j["poses"].is_array())
    throw core::InputError(file, "expected the output of `query --json` (an object with \"poses\")");
  viewer::Timeline t;
  for (size_t p = 0; p < j["poses"].size(); ++p) {
    const auto& pose = j["poses"][p];
    if (!pose.contains("results") || !pose["results"].is_array()) continue;
    const auto& results = pose["results"];
    for (size_t i = 0; i < results.size() && static_cast<int>(i) < top; ++i) {
      const auto& x = results[i];
      viewer::ClipRange r;
      r.origin = file + ": poses[" + std::to_string(p) + "].results[" + std::to_string(i) + "]";
      if (!x.contains("clip") || !x["clip"].is_string() || !x.contains("time") || !x["time"].is_number())
        throw core::InputError(r.origin, "a result needs \"clip\" and \"time\"");
      r.clip = x["clip"].get<std::string>();
      const double time = x["time"].get<double>();
      r.start = viewer::TimeValue{std::max(0.0, time - window_s), false};
      r.end = viewer::TimeValue{time + window_s, false};
      r.clamp_to_clip = true;
      if (!t.camera && x.contains("yaw") && x.contains("pitch") && x["yaw"].is_number() && x["pitch"].is_number())
        t.camera = viewer::CameraAngles{radians(x["yaw"].get<double>()), radians(x["pitch"].get<double>())};
      t.ranges.push_back(std::move(r));
    }
  }
  if (t.ranges.empty()) throw core::InputError(file, "the query found no results to blend");
  return t;
}

std::string timeline_to_json(const viewer::Timeline& t) {
  nlohmann::json j;
  if (t.fps) j["fps"] = *t.fps;
  if (t.transition) j["transition"] = *t.transition;
  if (t.skeleton) j["skeleton"] = *t.skeleton;
  if (t.bind_pose) j["bind_pose"] = *t.bind_pose;
  if (t.camera) j["camera"] = {{"yaw", degrees(t.camera->yaw)}, {"pitch", degrees(t.camera->pitch)}};
  j["ranges"] = nlohmann::json::array();
  auto time = [](const viewer::TimeValue& v) -> nlohmann::json {
    if (v.frames) return viewer::time_text(v);
    return v.value;
  };
  for (const viewer::ClipRange& r : t.ranges) {
    nlohmann::json x = {{"clip", r.clip}};
    if (r.start) x["start"] = time(*r.start);
    if (r.end) x["end"] = time(*r.end);
    if (r.at) x["at"] = time(*r.at);
    if (r.clamp_to_clip) x["clamp"] = true;
    j["ranges"].push_back(std::move(x));
  }
  return j.dump(2) + "\n";
}

void settle_timeline(viewer::Timeline& t, const std::string& file, double default_transition) {
  if (!t.fps) t.fps = 30.0;
  if (!t.transition) t.transition = default_transition;
  if (!(*t.fps >= 1 && *t.fps <= 240)) throw core::InputError(file, "\"fps\" must be between 1 and 240");
  if (!(*t.transition >= 0 && *t.transition <= 10))
    throw core::InputError(file, "\"transition\" must be 0 to 10 seconds");
  if (t.bind_pose && *t.bind_pose != "rest" && *t.bind_pose != "mean")
    throw core::InputError(file, "\"bind_pose\" must be \"rest\" or \"mean\", not \"" + *t.bind_pose + "\"");
}

}  // namespace s2m::app
