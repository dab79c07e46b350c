// sketch2mocap.open and Database: the clip table, the snapshots as numpy arrays, a
// clip's poses. Layouts: core/database.h.

#include <pybind11/stl/filesystem.h>

#include <filesystem>

#include "binding.h"
#include "core/error.h"
#include "engine/rank/action_labels.h"

namespace s2m::python {

namespace {

constexpr int kStoredJoints = core::kJoints - 1;  // the pelvis is not stored

// A clip of an open database (it keeps the database alive).
struct Clip {
  DatabasePtr db;
  int index = 0;
  const core::ClipInfo& info() const { return db->db.motion.clips[static_cast<size_t>(index)]; }
};

// The clip named `clip` (a name, as results give it) or at that index.
int clip_index(const OpenDatabase& d, const py::object& clip) {
  if (py::isinstance<py::int_>(clip)) {
    const int i = clip.cast<int>();
    const int n = static_cast<int>(d.db.motion.clips.size());
    if (i < 0 || i >= n)
      throw core::InputError(d.path,
                             "clip " + std::to_string(i) + ": no such clip (0 to " + std::to_string(n - 1) + ")");
    return i;
  }
  if (py::isinstance<Clip>(clip)) return clip.cast<const Clip&>().index;
  const std::string name = py::str(clip).cast<std::string>();
  return core::find_clip(d.db.motion, name, d.path + ": clip \"" + name + "\"");
}

DatabasePtr open_file(const std::filesystem::path& path, const std::string& check) {
  core::Sections sections = core::Sections::kSnapshots;
  if (check == "all")
    sections = core::Sections::kAll;
  else if (check == "index")
    sections = core::Sections::kIndex;
  else if (check != "snapshots")
    throw core::UsageError("check", "must be \"index\", \"snapshots\" or \"all\", not \"" + check + "\"");
  auto d = std::make_shared<OpenDatabase>();
  d->path = path.string();
  {
    py::gil_scoped_release release;
    d->db = core::open_database(path, sections);
  }
  return d;
}

// [snapshot][joint 1..20][axis] in metres: the stored steps times kPositionStep, as
// SnapshotDb::pose decodes them (a copy: the file stores int16 steps).
py::array_t<float> snapshot_positions(const DatabasePtr& d) {
  const core::SnapshotDb& s = d->db.snapshots;
  const size_t n = s.size();
  py::array_t<float> out({static_cast<py::ssize_t>(n), py::ssize_t{kStoredJoints}, py::ssize_t{3}});
  float* o = out.mutable_data();
  const size_t values = n * core::kStoredPerSnapshot;
  py::gil_scoped_release release;
  const int16_t* q = s.positions.data();
  for (size_t i = 0; i < values; ++i) o[i] = q[i] * core::kPositionStep;
  return out;
}

py::array_t<float> snapshot_pose(const DatabasePtr& d, py::ssize_t snapshot) {
  const core::SnapshotDb& s = d->db.snapshots;
  const auto n = static_cast<py::ssize_t>(s.size());
  if (snapshot < 0) snapshot += n;
  if (snapshot < 0 || snapshot >= n)
    throw py::index_error("snapshot " + std::to_string(snapshot) + " of " + std::to_string(n));
  const core::SnapshotPose p = s.pose(static_cast<size_t>(snapshot));
  py::array_t<float> out({py::ssize_t{core::kJoints}, py::ssize_t{3}});
  std::copy(p.begin(), p.end(), out.mutable_data());
  return out;
}

py::tuple clip_poses(const DatabasePtr& d, const py::object& clip) {
  const int c = clip_index(*d, clip);
  const core::MotionDb& m = d->db.motion;
  const core::ClipInfo& info = m.clips[static_cast<size_t>(c)];
  const auto frames = static_cast<py::ssize_t>(info.frame_count);
  py::array_t<float> positions({frames, py::ssize_t{core::kJoints}, py::ssize_t{3}});
  py::array_t<float> rotations({frames, py::ssize_t{core::kJoints}, py::ssize_t{4}});
  float* p = positions.mutable_data();
  float* r = rotations.mutable_data();
  {
    py::gil_scoped_release release;
    const glm::quat* q = m.rotations.data() + info.first_frame * core::kJoints;
    for (int32_t f = 0; f < info.frame_count; ++f) {
      const core::JointPositions joints = m.frame_joints(c, f);
      for (const glm::vec3& x : joints) *p++ = x.x, *p++ = x.y, *p++ = x.z;
      for (int j = 0; j < core::kJoints; ++j, ++q) *r++ = q->x, *r++ = q->y, *r++ = q->z, *r++ = q->w;
    }
  }
  d->db.check_file();
  return py::make_tuple(positions, rotations);
}

py::dict resample_dict(const core::ResampleParams& p) {
  py::dict out;
  out["method"] = core::to_string(p.method);
  out["snapshot_rate"] = p.snapshot_rate;
  out["angle_threshold"] = p.angle_threshold;
  out["time_threshold"] = p.time_threshold;
  return out;
}

}  // namespace

void register_database(py::module_& m) {
  py::class_<Clip>(m, "Clip", "A clip of a database: its name, description, action label, rate and sizes.")
      .def_property_readonly(
          "index", [](const Clip& c) { return c.index; }, "Its place in Database.clips.")
      .def_property_readonly(
          "name", [](const Clip& c) { return c.info().name; }, "Its name, e.g. \"131_01\".")
      .def_property_readonly(
          "description", [](const Clip& c) { return c.info().description; },
          "Free text from the collection's description file; may be empty.")
      .def_property_readonly(
          "action",
          [](const Clip& c) -> py::object {
            const int label = engine::action_label(c.info().description);
            if (label < 0) return py::none();
            return py::str(engine::action_labels()[static_cast<size_t>(label)]);
          },
          "The action label read from the description (\"walk\", \"kick\", ...), None when none applies; "
          "results' \"action\" in the JSON.")
      .def_property_readonly(
          "source", [](const Clip& c) { return c.info().source; }, "The file it was read from.")
      .def_property_readonly(
          "fps", [](const Clip& c) { return c.info().fps; }, "Frames per second of its frames.")
      .def_property_readonly(
          "frames", [](const Clip& c) { return c.info().frame_count; }, "How many frames it has.")
      .def_property_readonly(
          "duration", [](const Clip& c) { return c.info().span(); },
          "Seconds its frames cover (frames / fps), as `info --json`'s duration_s.")
      .def_property_readonly(
          "first_snapshot", [](const Clip& c) { return c.info().first_snapshot; },
          "Its first snapshot; its snapshots are contiguous.")
      .def_property_readonly(
          "snapshot_count", [](const Clip& c) { return c.info().snapshot_count; },
          "How many snapshots (key poses) it has.")
      .def("__repr__", [](const Clip& c) {
        return "<Clip " + c.info().name + ": " + std::to_string(c.info().frame_count) + " frames at " +
               py::str(py::float_(c.info().fps)).cast<std::string>() + " fps>";
      });

  py::class_<OpenDatabase, DatabasePtr>(m, "Database",
                                        "A database file written by `index` (or sketch2mocap.index), mapped: open it "
                                        "with sketch2mocap.open(path).")
      .def_property_readonly(
          "path", [](const DatabasePtr& d) { return d->path; }, "The file, as given to open().")
      .def_property_readonly(
          "generator", [](const DatabasePtr& d) { return d->db.generator; },
          "The program and version that wrote the file.")
      .def_property_readonly(
          "resample", [](const DatabasePtr& d) { return resample_dict(d->db.params); },
          "How the snapshots were resampled: method, snapshot_rate, angle_threshold, time_threshold.")
      .def_property_readonly("clip_count", [](const DatabasePtr& d) { return d->db.motion.clips.size(); })
      .def_property_readonly(
          "frame_count", [](const DatabasePtr& d) { return d->db.motion.total_frames(); },
          "Frames of every clip together.")
      .def_property_readonly(
          "snapshot_count", [](const DatabasePtr& d) { return d->db.snapshots.size(); },
          "Snapshots (key poses), what a search scores.")
      .def(
          "__len__", [](const DatabasePtr& d) { return d->db.snapshots.size(); }, "snapshot_count")
      .def_property_readonly(
          "sections",
          [](const DatabasePtr& d) {
            py::dict out;
            for (const core::SectionSize& s : core::section_sizes(d->db)) out[py::str(s.tag)] = s.bytes;
            return out;
          },
          "Bytes of each section of the file (META, REST, ROTS, ROOT, MEAN, SPOS, SIDX).")
      .def_property_readonly(
          "clips",
          [](const DatabasePtr& d) {
            py::list out;
            for (size_t c = 0; c < d->db.motion.clips.size(); ++c) out.append(Clip{d, static_cast<int>(c)});
            return out;
          },
          "Every clip, in the database's order (a list of Clip).")
      .def(
          "clip",
          [](const DatabasePtr& d, const py::object& clip) {
            return Clip{d, clip_index(*d, clip)};
          },
          py::arg("clip"), "The clip of this name (or index). Raises InputError naming the clip when there is none.")
      .def_property_readonly("snapshot_positions", &snapshot_positions,
                             "float32 array (N, 20, 3): every snapshot's joints 1 to 20 (JOINT_NAMES[1:]) in metres, "
                             "y up, relative to the pelvis (joint 0, at the origin, is not stored). A new copy at "
                             "each access, decoded from snapshot_steps (value = step * POSITION_STEP, as "
                             "snapshot_pose decodes it).")
      .def_property_readonly(
          "snapshot_steps",
          [](const DatabasePtr& d) {
            const core::SnapshotDb& s = d->db.snapshots;
            return readonly_view(s.positions.data(),
                                 {static_cast<py::ssize_t>(s.size()), py::ssize_t{kStoredJoints}, py::ssize_t{3}},
                                 keep_alive(d));
          },
          "int16 array (N, 20, 3): the stored positions, steps of POSITION_STEP metres. A read-only view of the "
          "mapped file (no copy); it keeps the database open.")
      .def_property_readonly(
          "snapshot_clip",
          [](const DatabasePtr& d) {
            const auto& v = d->db.snapshots.clip;
            return readonly_view(v.data(), {static_cast<py::ssize_t>(v.size())}, keep_alive(d));
          },
          "int32 array (N,): each snapshot's clip (index into clips). A read-only view (no copy).")
      .def_property_readonly(
          "snapshot_frame",
          [](const DatabasePtr& d) {
            const auto& v = d->db.snapshots.frame;
            return readonly_view(v.data(), {static_cast<py::ssize_t>(v.size())}, keep_alive(d));
          },
          "int32 array (N,): each snapshot's frame of its clip. A read-only view (no copy).")
      .def_property_readonly(
          "snapshot_time",
          [](const DatabasePtr& d) {
            const auto& v = d->db.snapshots.time;
            return readonly_view(v.data(), {static_cast<py::ssize_t>(v.size())}, keep_alive(d));
          },
          "float32 array (N,): each snapshot's time in its clip, seconds (frame / fps). A read-only view (no copy).")
      .def("snapshot_pose", &snapshot_pose, py::arg("snapshot"),
           "float32 array (21, 3): one snapshot's joints in metres, the pelvis (0, 0, 0) included, as the engine "
           "decodes them (SnapshotDb::pose).")
      .def("clip_poses", &clip_poses, py::arg("clip"),
           "(positions, rotations) of every frame of a clip (a name, an index or a Clip): positions float32 "
           "(frames, 21, 3), world metres, y up, by forward kinematics (MotionDb::frame_joints); rotations float32 "
           "(frames, 21, 4), quaternions x, y, z, w: each joint's bone relative to its parent's, the pelvis's "
           "its world rotation. Copies.")
      .def("__repr__", [](const DatabasePtr& d) {
        return "<Database " + d->path + ": " + std::to_string(d->db.motion.clips.size()) + " clips, " +
               std::to_string(d->db.motion.total_frames()) + " frames, " + std::to_string(d->db.snapshots.size()) +
               " snapshots>";
      });

  m.def("open", &open_file, py::arg("path"), py::arg("check") = "snapshots",
        "Opens a database file written by `index` (or sketch2mocap.index) and maps it.\n\n"
        "check: which sections are checked (hash, values) now: \"snapshots\" (what a search reads; the default, as "
        "`query`), \"all\" (also the motion: clip_poses, blend), or \"index\" (only the clip table); the others are "
        "checked when first used. Raises InputError naming the file for a missing, truncated or damaged file.");
}

}  // namespace s2m::python
