#pragma once
// What the parts of the Python module (_core) share: the open database every object made
// from it keeps alive, the conversions of settings and arrays, and the registration
// function of each part. The public API, its keywords and docstrings are in
// python/sketch2mocap/__init__.py (and its stubs, __init__.pyi); this is what it calls.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

#include "app/matching.h"
#include "core/database.h"
#include "engine/search/collection.h"

namespace s2m::python {

namespace py = pybind11;

// A database file opened from Python. Arrays, results and motions made from it hold it
// (shared_ptr), so the mapping outlives every view of it.
struct OpenDatabase {
  std::string path;
  core::Database db;
  // The search of each matching setting (EngineArgs, as its key), made on its first query
  // as `query` makes it (app::searcher_options: the calibration beside the file is read).
  std::shared_ptr<const engine::Collection> collection(const app::EngineArgs& engine);
  // Forgets them, so the next query reads the calibration again (after evaluate's calibrate).
  void forget_searches();

 private:
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const engine::Collection>> collections_;
};
using DatabasePtr = std::shared_ptr<OpenDatabase>;

// The capsule that keeps `db` alive as the base of a numpy view.
py::capsule keep_alive(const DatabasePtr& db);
// A read-only numpy view of `n` elements at `data` with `shape`, its base `base`.
template <typename T>
py::array readonly_view(const T* data, std::vector<py::ssize_t> shape, py::handle base) {
  py::array a(py::dtype::of<T>(), std::move(shape), {}, data, base);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// Reading a settings dict the Python layer passes (every key present): the value of
// `key` as T; a missing key is a bug of the Python layer (KeyError).
template <typename T>
T setting(const py::dict& s, const char* key) {
  return s[py::str(key)].cast<T>();
}
// Throws core::UsageError naming `name` unless lo <= value <= hi (the command line's
// CLI::Range of the same flag).
void check_range(const std::string& name, double value, double lo, double hi);
// The matching flags (MATCHING of the README) from a settings dict, checked as the
// command line checks them.
app::EngineArgs engine_args(const py::dict& s, bool with_cost);

// nlohmann::json to Python objects and back (pybind11_json).
py::object to_python(const nlohmann::json& j);
nlohmann::json to_json(const py::handle& o);

// Makes the module's symbols global before a command that may load libs2m_assimp.so or
// libs2m_image.so, whose references to core and engine resolve against them.
void share_symbols();

void register_errors(py::module_& m);
void register_database(py::module_& m);
void register_search(py::module_& m);
void register_index(py::module_& m);
void register_motion(py::module_& m);
void register_evaluate(py::module_& m);

}  // namespace s2m::python
