// The compiled part of the Python package sketch2mocap (python/sketch2mocap/__init__.py
// is the API users call). core::InputError and core::UsageError become the package's
// InputError and UsageError (python/sketch2mocap/_errors.py), with the same message.

#include <dlfcn.h>

#include <mutex>

#include "binding.h"
#include "core/error.h"
#include "core/skeleton.h"
#include "engine/match/ann.h"
#include "engine/search/search.h"
#include "indexer/collection.h"

namespace s2m::python {

void register_errors(py::module_& m) {
  // The classes are Python's (subclasses of ValueError carrying file, line and message).
  const py::module_ errors = py::module_::import("sketch2mocap._errors");
  static py::handle input_error = py::object(errors.attr("InputError")).release();
  static py::handle usage_error = py::object(errors.attr("UsageError")).release();
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const core::InputError& e) {
      const py::handle type = dynamic_cast<const core::UsageError*>(&e) ? usage_error : input_error;
      const py::object error = type(e.what(), e.file(), e.line(), e.message());
      PyErr_SetObject(type.ptr(), error.ptr());
    }
  });
  m.attr("InputError") = input_error;
  m.attr("UsageError") = usage_error;
}

// libs2m_assimp.so and libs2m_image.so, loaded on demand (core/shared_library.h), resolve
// core, indexer and engine symbols against what is loaded globally; Python loads this
// module RTLD_LOCAL, so before a command that may load one, the module makes its own
// symbols global.
void share_symbols() {
  static std::once_flag once;
  std::call_once(once, [] {
    Dl_info info;
    if (::dladdr(reinterpret_cast<void*>(&share_symbols), &info) != 0 && info.dli_fname != nullptr)
      ::dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
  });
}

}  // namespace s2m::python

PYBIND11_MODULE(_core, m) {
  namespace py = pybind11;
  using namespace s2m;
  m.doc() = "The compiled part of sketch2mocap; use the package (import sketch2mocap), not this module.";
  python::register_errors(m);
  m.attr("__version__") = S2M_VERSION;
  py::tuple names(core::kJoints), parents(core::kJoints);
  for (int j = 0; j < core::kJoints; ++j) {
    names[static_cast<size_t>(j)] = std::string(core::kJointName[static_cast<size_t>(j)]);
    parents[static_cast<size_t>(j)] = core::kParent[static_cast<size_t>(j)];
  }
  m.attr("JOINT_NAMES") = names;
  m.attr("PARENTS") = parents;
  m.attr("POSITION_STEP") = core::kPositionStep;
  m.attr("MAX_TOP") = engine::SearchRequest::kMaxTop;
  m.def("_share_symbols", &python::share_symbols,
        "Makes the module's symbols global, for the libraries it loads on demand (FBX input, drawings on paper).");
  // The defaults of the command line's flags, for the keywords of python/sketch2mocap/__init__.py.
  m.def("_defaults", [] {
    const app::EngineArgs e;
    const engine::SearchRequest r;
    const indexer::IndexOptions io;
    const engine::AnnParams ap;
    py::dict d;
    d["backend"] = e.backend;
    d["cost"] = e.cost;
    d["iterations"] = e.iterations;
    d["shrink"] = e.shrink;
    d["pitch_range"] = py::make_tuple(e.pitch_range.at(0), e.pitch_range.at(1));
    d["consensus"] = e.consensus;
    d["consensus_margin"] = e.consensus_margin;
    d["diversity"] = e.diversity;
    d["ann_neighbours"] = e.ann_search.neighbours;
    d["ann_checks"] = e.ann_search.checks;
    d["top"] = r.top;
    d["time_sigma"] = r.time_sigma;
    d["curve_weight"] = r.curve_weight;
    d["curve_window"] = r.curve_window;
    d["snapshot_rate"] = io.resample.snapshot_rate;
    d["angle_threshold"] = io.resample.angle_threshold;
    d["time_threshold"] = io.resample.time_threshold;
    d["fps"] = io.amc_fps;
    d["ann_yaws"] = ap.yaws;
    d["ann_pitches"] = ap.pitches;
    d["ann_run"] = ap.run_metres;
    d["ann_max_run"] = ap.max_run;
    d["ann_trees"] = ap.trees;
    d["ann_branching"] = ap.branching;
    return d;
  });
  python::register_database(m);
  python::register_search(m);
  python::register_index(m);
  python::register_motion(m);
  python::register_evaluate(m);
}
