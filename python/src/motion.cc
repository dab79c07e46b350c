// sketch2mocap.blend and Motion: clip ranges merged into one animation as `blend` merges
// them (app/viewer_commands.cc, viewer/blend.h), its poses as arrays, and its BVH.

#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <filesystem>
#include <optional>

#include "app/timeline_io.h"
#include "binding.h"
#include "core/error.h"
#include "viewer/blend.h"
#include "viewer/bvh_export.h"
#include "viewer/timeline.h"

namespace s2m::python {

namespace {

struct Motion {
  DatabasePtr db;
  viewer::Timeline timeline;  // as settled: fps, transition, bind pose
  viewer::Animation animation;
  std::vector<viewer::ResolvedRange> ranges;
};

// One range of the list: "NAME[:START-END][@AT]" as --clip reads it, or a dict of the
// timeline JSON's "ranges" (clip, start, end, at).
viewer::ClipRange read_range(const py::handle& item, size_t i) {
  const std::string origin = "ranges[" + std::to_string(i) + "]";
  if (py::isinstance<py::str>(item)) {
    try {
      return app::parse_clip_range(item.cast<std::string>());
    } catch (const core::InputError& e) {
      throw core::UsageError(e.file(), e.message());  // a malformed range, as blend's --clip
    }
  }
  const nlohmann::json doc = {{"ranges", nlohmann::json::array({to_json(item)})}};
  viewer::Timeline one = app::parse_timeline_json(doc.dump(), origin);
  return std::move(one.ranges.at(0));
}

viewer::Timeline read_timeline(const py::object& ranges, const py::object& query_json, int top, double window) {
  if (!query_json.is_none()) return app::timeline_from_query(to_json(query_json), "search result", top, window);
  if (py::isinstance<py::dict>(ranges)) return app::parse_timeline_json(to_json(ranges).dump(), "timeline");
  viewer::Timeline tl;
  size_t i = 0;
  for (const py::handle item : ranges) tl.ranges.push_back(read_range(item, i++));
  if (tl.ranges.empty()) throw core::UsageError("ranges", "give at least one range to blend");
  return tl;
}

Motion blend(const DatabasePtr& d, const py::object& ranges, const py::object& query_json, const py::dict& s) {
  const int top = setting<int>(s, "top");
  check_range("top", top, 1, 1000);
  const double window = setting<double>(s, "window");
  check_range("window", window, 0.05, 60);
  Motion m;
  m.db = d;
  viewer::Timeline& tl = m.timeline;
  tl = read_timeline(ranges, query_json, top, window);
  // Keywords win over the timeline's settings, as blend's flags do (gather_timeline).
  if (const py::object fps = s["fps"]; !fps.is_none()) {
    tl.fps = fps.cast<double>();
    check_range("fps", *tl.fps, 1, 1000);
  }
  if (!tl.fps) tl.fps = 30;
  if (const py::object t = s["transition"]; !t.is_none()) {
    tl.transition = t.cast<double>();
    check_range("transition", *tl.transition, 0, 60);
  }
  if (!tl.transition) tl.transition = 0.4;
  if (const py::object k = s["skeleton"]; !k.is_none()) tl.skeleton = k.cast<std::string>();
  if (const py::object b = s["bind_pose"]; !b.is_none()) tl.bind_pose = b.cast<std::string>();
  if (!tl.bind_pose) tl.bind_pose = "rest";
  if (!(*tl.fps > 0)) throw core::InputError("timeline", "\"fps\" must be above 0");
  if (*tl.transition < 0) throw core::InputError("timeline", "\"transition\" must be 0 or more seconds");
  if (*tl.bind_pose != "rest" && *tl.bind_pose != "mean")
    throw core::InputError("timeline", "\"bind_pose\" must be \"rest\" or \"mean\", not \"" + *tl.bind_pose + "\"");
  py::gil_scoped_release release;
  if (tl.skeleton) core::find_clip(d->db.motion, *tl.skeleton, "skeleton");
  m.animation = viewer::blend_timeline(d->db.motion, tl, &m.ranges);
  d->db.check_file();
  return m;
}

py::array_t<float> positions(const Motion& m) {
  const viewer::Animation& a = m.animation;
  py::array_t<float> out({py::ssize_t{a.frame_count()}, py::ssize_t{core::kJoints}, py::ssize_t{3}});
  float* o = out.mutable_data();
  py::gil_scoped_release release;
  for (int f = 0; f < a.frame_count(); ++f)
    for (const glm::vec3& p : a.positions(f)) *o++ = p.x, *o++ = p.y, *o++ = p.z;
  return out;
}

py::array_t<float> rotations(const Motion& m) {
  const viewer::Animation& a = m.animation;
  py::array_t<float> out({py::ssize_t{a.frame_count()}, py::ssize_t{core::kJoints}, py::ssize_t{4}});
  float* o = out.mutable_data();
  for (const glm::quat& q : a.rotations) *o++ = q.x, *o++ = q.y, *o++ = q.z, *o++ = q.w;
  return out;
}

const char* seam_name(viewer::SeamKind k) {
  switch (k) {
    case viewer::SeamKind::kTransition: return "transition";
    case viewer::SeamKind::kInterpolation: return "interpolation";
    case viewer::SeamKind::kCut: return "cut";
  }
  return "?";
}

}  // namespace

void register_motion(py::module_& m) {
  py::class_<Motion>(m, "Motion",
                     "An animation of the standard skeleton blended from clip ranges (sketch2mocap.blend), as "
                     "`blend` makes it: its poses as arrays, its BVH.")
      .def_property_readonly(
          "fps", [](const Motion& x) { return x.animation.fps; }, "Output frames per second.")
      .def_property_readonly("frame_count", [](const Motion& x) { return x.animation.frame_count(); })
      .def_property_readonly(
          "duration", [](const Motion& x) { return x.animation.duration(); },
          "Seconds from the first frame to the last.")
      .def_property_readonly(
          "skeleton_clip", [](const Motion& x) { return x.animation.skeleton_clip; },
          "The clip whose bone lengths the motion has.")
      .def_property_readonly("positions", &positions,
                             "float32 array (frames, 21, 3): world joint positions, metres, y up (a copy).")
      .def_property_readonly("rotations", &rotations,
                             "float32 array (frames, 21, 4): local rotations as quaternions x, y, z, w, as "
                             "Database.clip_poses gives them (a copy).")
      .def_property_readonly(
          "root_positions",
          [](const Motion& x) {
            const auto& r = x.animation.root_positions;
            py::array_t<float> out({static_cast<py::ssize_t>(r.size()), py::ssize_t{3}});
            float* o = out.mutable_data();
            for (const glm::vec3& p : r) *o++ = p.x, *o++ = p.y, *o++ = p.z;
            return out;
          },
          "float32 array (frames, 3): the pelvis, world metres.")
      .def_property_readonly(
          "rest_offsets",
          [](const Motion& x) {
            py::array_t<float> out({py::ssize_t{core::kJoints}, py::ssize_t{3}});
            float* o = out.mutable_data();
            for (const glm::vec3& p : x.animation.rest_offsets) *o++ = p.x, *o++ = p.y, *o++ = p.z;
            return out;
          },
          "float32 array (21, 3): each joint's bone vector from its parent in the rest pose, metres.")
      .def_property_readonly(
          "ranges",
          [](const Motion& x) {
            py::list out;
            for (const viewer::ResolvedRange& r : x.ranges) {
              py::dict d;
              d["clip"] = x.db->db.motion.clips[static_cast<size_t>(r.clip)].name;
              d["start"] = r.start;
              d["end"] = r.end;
              d["at"] = r.at;
              d["label"] = r.label;
              out.append(d);
            }
            return out;
          },
          "The ranges as placed, in timeline order: clip, start and end (seconds of the clip), at (seconds of "
          "the output), label.")
      .def_property_readonly(
          "seams",
          [](const Motion& x) {
            py::list out;
            for (const viewer::Seam& s : x.animation.seams) {
              py::dict d;
              d["kind"] = seam_name(s.kind);
              d["from"] = s.from;
              d["to"] = s.to;
              d["start"] = s.start;
              d["end"] = s.end;
              out.append(d);
            }
            return out;
          },
          "Where consecutive ranges meet: kind (transition, interpolation, cut), from, to, start, end (seconds).")
      .def_property_readonly(
          "camera",
          [](const Motion& x) -> py::object {
            if (!x.timeline.camera) return py::none();
            return py::make_tuple(x.timeline.camera->yaw * 180 / M_PI, x.timeline.camera->pitch * 180 / M_PI);
          },
          "(yaw, pitch) in degrees of the first search result the ranges came from, else None.")
      .def(
          "timeline",
          [](const Motion& x) { return to_python(nlohmann::json::parse(app::timeline_to_json(x.timeline))); },
          "The timeline as a dict in the timeline JSON format (`blend --save-timeline`).")
      .def(
          "bvh", [](const Motion& x) { return viewer::format_bvh(x.animation); },
          "The BVH file's text (27 joints, metres, y up; viewer/bvh_export.h).")
      .def(
          "to_bvh",
          [](const Motion& x, const std::filesystem::path& path) {
            py::gil_scoped_release release;
            viewer::write_bvh(x.animation, path);
          },
          py::arg("path"), "Writes the BVH file, as `blend -o OUT.bvh` does (the same bytes).")
      .def("__repr__", [](const Motion& x) {
        return "<Motion: " + std::to_string(x.ranges.size()) + " ranges, " + std::to_string(x.animation.frame_count()) +
               " frames at " + py::str(py::float_(x.animation.fps)).cast<std::string>() + " fps>";
      });

  m.def("_blend", &blend, py::arg("db"), py::arg("ranges"), py::arg("query_json"), py::arg("settings"));
}

}  // namespace s2m::python
