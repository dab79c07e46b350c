// sketch2mocap.index: what `index` does (app/index_commands.cc), with its flags as
// keywords (python/sketch2mocap/__init__.py) and the progress reported to a callable.

#include <chrono>
#include <filesystem>
#include <optional>

#include "binding.h"
#include "core/error.h"
#include "engine/match/ann.h"
#include "indexer/collection.h"
#include "indexer/name_map.h"

namespace s2m::python {

namespace {

std::string text_or_empty(const py::dict& s, const char* key) {
  const py::object v = s[py::str(key)];
  return v.is_none() ? std::string() : py::str(v).cast<std::string>();
}

indexer::IndexOptions index_options(const py::dict& s, indexer::NameMap& user_map) {
  indexer::IndexOptions opt;
  const std::string resample = setting<std::string>(s, "resample");
  if (resample != "angle" && resample != "time")
    throw core::UsageError("resample", "must be \"angle\" or \"time\", not \"" + resample + "\"");
  // The ranges of index's flags.
  opt.resample.method = resample == "time" ? core::ResampleMethod::kTime : core::ResampleMethod::kAngle;
  opt.resample.snapshot_rate = setting<double>(s, "snapshot_rate");
  check_range("snapshot_rate", opt.resample.snapshot_rate, 0.1, 1000);
  opt.resample.angle_threshold = setting<double>(s, "angle_threshold");
  check_range("angle_threshold", opt.resample.angle_threshold, 0.1, 180);
  opt.resample.time_threshold = setting<double>(s, "time_threshold");
  check_range("time_threshold", opt.resample.time_threshold, 0, 3600);
  opt.amc_fps = setting<double>(s, "fps");
  check_range("fps", opt.amc_fps, 1, 10000);
  opt.jobs = setting<int>(s, "jobs");
  if (opt.jobs < 0) throw core::UsageError("jobs", "must be 0 (every core) or more");
  opt.skeleton = text_or_empty(s, "skeleton");
  static const std::map<std::string, indexer::BvhUnits> units = {
      {"auto", indexer::BvhUnits::kAuto},      {"m", indexer::BvhUnits::kMetres},
      {"dm", indexer::BvhUnits::kDecimetres},  {"cm", indexer::BvhUnits::kCentimetres},
      {"mm", indexer::BvhUnits::kMillimetres}, {"inch", indexer::BvhUnits::kInches},
      {"cmu", indexer::BvhUnits::kCmu}};
  const std::string unit = setting<std::string>(s, "units");
  const auto u = units.find(unit);
  if (u == units.end())
    throw core::UsageError("units", "must be one of auto, m, dm, cm, mm, inch, cmu, not \"" + unit + "\"");
  opt.build.bvh_units = u->second;
  if (const std::string map = text_or_empty(s, "map"); !map.empty()) {
    user_map = indexer::read_name_map(map);
    opt.build.user_map = &user_map;
  }
  if (const std::string d = text_or_empty(s, "descriptions"); !d.empty())
    opt.descriptions = indexer::read_descriptions(d);
  return opt;
}

// index --ann: the FLANN candidate index beside the database (as app/index_commands.cc write_ann).
void write_ann(const core::Database& db, const std::string& database, const py::dict& s) {
  engine::AnnParams p;
  const std::string algorithm = setting<std::string>(s, "ann_algorithm");
  if (algorithm != "kdtree" && algorithm != "kmeans")
    throw core::UsageError("ann_algorithm", "must be \"kdtree\" or \"kmeans\", not \"" + algorithm + "\"");
  p.algorithm = algorithm == "kmeans" ? engine::AnnAlgorithm::kKMeans : engine::AnnAlgorithm::kKdForest;
  p.yaws = setting<int>(s, "ann_yaws");
  check_range("ann_yaws", p.yaws, 1, 72);
  p.pitches = setting<int>(s, "ann_pitches");
  check_range("ann_pitches", p.pitches, 1, 9);
  p.run_metres = setting<float>(s, "ann_run");
  check_range("ann_run", p.run_metres, 0, 1);
  p.max_run = setting<int>(s, "ann_max_run");
  check_range("ann_max_run", p.max_run, 1, 4096);
  p.trees = setting<int>(s, "ann_trees");
  check_range("ann_trees", p.trees, 1, 64);
  p.branching = setting<int>(s, "ann_branching");
  check_range("ann_branching", p.branching, 2, 4096);
  py::gil_scoped_release release;
  engine::AnnIndex::build(db.snapshots, p).save(engine::ann_path(database));
}

py::dict index(const std::vector<std::string>& paths, const std::string& output, const py::dict& s,
               const py::object& progress) {
  if (paths.empty()) throw core::UsageError("paths", "give at least one motion file or folder");
  if (output.empty()) throw core::UsageError("out", "give the database file to write");
  indexer::NameMap user_map;
  const indexer::IndexOptions opt = index_options(s, user_map);
  const bool strict = setting<bool>(s, "strict");
  const bool ann = setting<bool>(s, "ann");
  share_symbols();  // FBX, glTF and Collada are read by libs2m_assimp.so
  std::vector<indexer::Rejected> rejected;
  std::optional<py::error_already_set> callback_error;
  indexer::IndexResult r;
  {
    py::gil_scoped_release release;
    const std::vector<std::filesystem::path> roots(paths.begin(), paths.end());
    const std::vector<indexer::MotionFile> files = indexer::find_motion_files(roots, opt, rejected);
    // Called from the worker threads, one at a time; the first exception the callable
    // raises stops the calls and is raised once the indexing is done.
    r = indexer::index_files(files, opt, [&](const indexer::Progress& p) {
      if (progress.is_none()) return;
      py::gil_scoped_acquire acquire;
      if (callback_error) return;
      try {
        progress(p.files_done, p.files_total, p.frames_done);
      } catch (py::error_already_set& e) {
        callback_error = std::move(e);
      }
    });
  }
  if (callback_error) throw std::move(*callback_error);
  rejected.insert(rejected.end(), r.rejected.begin(), r.rejected.end());
  if (r.database.motion.clips.empty()) {
    std::string why;
    for (const indexer::Rejected& x : rejected) why += "\n  " + x.reason;
    throw core::InputError(output, "nothing could be indexed; no database written" + why);
  }
  if (strict && !rejected.empty()) {
    std::string why;
    for (const indexer::Rejected& x : rejected) why += "\n  " + x.reason;
    throw core::InputError(
        output, "strict: " + std::to_string(rejected.size()) + " files were rejected; no database written:" + why);
  }
  {
    py::gil_scoped_release release;
    core::write_database(r.database, output);
  }
  if (ann) write_ann(r.database, output, s);
  py::dict out;
  out["clips"] = r.database.motion.clips.size();
  out["frames"] = r.frames_read;
  out["snapshots"] = r.database.snapshots.size();
  out["seconds"] = r.seconds;
  py::list rejected_list, notes;
  for (const indexer::Rejected& x : rejected) rejected_list.append(py::make_tuple(x.file, x.reason));
  for (const auto& n : r.notes) notes.append(py::make_tuple(n.clip, n.file, n.text));
  out["rejected"] = rejected_list;
  out["notes"] = notes;
  py::dict maps;
  for (const auto& [how, n] : r.maps) maps[py::str(how)] = n;
  out["maps"] = maps;
  return out;
}

}  // namespace

void register_index(py::module_& m) {
  m.def("_index", &index, py::arg("paths"), py::arg("out"), py::arg("settings"), py::arg("progress"));
}

}  // namespace s2m::python
