#include "viewer/timeline.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace s2m::viewer {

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

namespace {

double source_seconds(const TimeValue& t, double fps) { return t.frames ? t.value / fps : t.value; }

}  // namespace

std::vector<ResolvedRange> resolve_timeline(const Timeline& timeline, const core::MotionDb& db, double fps,
                                            double transition) {
  if (timeline.ranges.empty())
    throw core::InputError("",
                           "empty timeline: give --clip NAME:START-END, --timeline FILE.json or --from-query "
                           "QUERY.json");
  std::vector<ResolvedRange> out;
  for (const ClipRange& c : timeline.ranges) {
    ResolvedRange r;
    r.clip = core::find_clip(db, c.clip, c.origin);
    const core::ClipInfo& info = db.clips[static_cast<size_t>(r.clip)];
    const double duration = info.span();
    const double last = info.duration();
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
