// Conversions the parts of the module share: settings to the command line's engine
// flags, JSON to and from Python objects, and the open database's searches.

#include <pybind11_json/pybind11_json.hpp>
#include <sstream>

#include "binding.h"
#include "core/error.h"

namespace s2m::python {

py::capsule keep_alive(const DatabasePtr& db) {
  return py::capsule(new DatabasePtr(db), [](void* p) { delete static_cast<DatabasePtr*>(p); });
}

void check_range(const std::string& name, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi)) {
    std::ostringstream out;
    out << "must be within " << lo << " to " << hi << ", not " << value;
    throw core::UsageError(name, out.str());
  }
}

namespace {

void check_member(const std::string& name, const std::string& value, std::initializer_list<const char*> allowed) {
  std::string list;
  for (const char* a : allowed) {
    if (value == a) return;
    list += std::string(list.empty() ? "" : ", ") + a;
  }
  throw core::UsageError(name, "must be one of " + list + ", not \"" + value + "\"");
}

std::string optional_text(const py::dict& s, const char* key) {
  const py::object v = s[py::str(key)];
  return v.is_none() ? std::string() : py::str(v).cast<std::string>();
}

}  // namespace

app::EngineArgs engine_args(const py::dict& s, bool with_cost) {
  app::EngineArgs e;
  e.backend = setting<std::string>(s, "backend");
  check_member("backend", e.backend, {"auto", "cpu", "vulkan", "reference"});
  if (with_cost) {
    e.cost = setting<std::string>(s, "cost");
    check_member("cost", e.cost, {"points", "angle"});
  }
  // The ranges of app/matching.cc's flags.
  e.iterations = setting<int>(s, "iterations");
  check_range("iterations", e.iterations, 1, 12);
  e.shrink = setting<float>(s, "shrink");
  check_range("shrink", e.shrink, 1.5, 5.0);
  const auto pitch = setting<std::vector<float>>(s, "pitch_range");
  if (pitch.size() != 2) throw core::UsageError("pitch_range", "must be two numbers: (MIN, MAX) degrees");
  if (!(pitch[0] < pitch[1]) || pitch[0] < -89 || pitch[1] > 89)
    throw core::UsageError("pitch_range", "needs MIN < MAX within -89..89 degrees");
  e.pitch_range = pitch;
  e.consensus = setting<int>(s, "consensus");
  check_range("consensus", e.consensus, 0, 32);
  e.consensus_margin = setting<double>(s, "consensus_margin");
  check_range("consensus_margin", e.consensus_margin, 0, 1);
  e.diversity = setting<double>(s, "diversity");
  check_range("diversity", e.diversity, 0, 1);
  e.ann = setting<bool>(s, "ann");
  e.ann_index = optional_text(s, "ann_index");
  e.ann_search.neighbours = setting<int>(s, "ann_neighbours");
  check_range("ann_neighbours", e.ann_search.neighbours, 1, 1000000);
  e.ann_search.checks = setting<int>(s, "ann_checks");
  check_range("ann_checks", e.ann_search.checks, 1, 100000000);
  if (s.contains("calibration")) e.calibration = optional_text(s, "calibration");
  return e;
}

py::object to_python(const nlohmann::json& j) { return pyjson::from_json(j); }

nlohmann::json to_json(const py::handle& o) {
  // Containers here, so numpy arrays and scalars anywhere in them convert too; the
  // leaves as pybind11_json converts them. First what a query is mostly made of (lists
  // of [x, y] floats), without the general checks: a sketch's points are most of the
  // binding's own cost per search (bench/python_search_bench.py).
  PyObject* p = o.ptr();
  if (PyFloat_CheckExact(p)) return PyFloat_AS_DOUBLE(p);
  if (PyList_CheckExact(p)) {
    const Py_ssize_t n = PyList_GET_SIZE(p);
    nlohmann::json j = nlohmann::json::array();
    auto& items = j.get_ref<nlohmann::json::array_t&>();
    items.reserve(static_cast<size_t>(n));
    for (Py_ssize_t i = 0; i < n; ++i) items.push_back(to_json(py::handle(PyList_GET_ITEM(p, i))));
    return j;
  }
  if (PyLong_CheckExact(p)) {
    int overflow = 0;
    const long long v = PyLong_AsLongLongAndOverflow(p, &overflow);
    if (!overflow) return v;
  }
  if (PyUnicode_CheckExact(p)) {
    Py_ssize_t n = 0;
    const char* text = PyUnicode_AsUTF8AndSize(p, &n);
    if (text != nullptr) return std::string(text, static_cast<size_t>(n));
    PyErr_Clear();
  }
  if (py::isinstance<py::dict>(o)) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(o)) j[py::str(k).cast<std::string>()] = to_json(v);
    return j;
  }
  if (py::isinstance<py::list>(o) || py::isinstance<py::tuple>(o)) {
    nlohmann::json j = nlohmann::json::array();
    for (const py::handle v : o) j.push_back(to_json(v));
    return j;
  }
  if (py::isinstance<py::array>(o)) return to_json(o.attr("tolist")());
  if (!py::isinstance<py::float_>(o) && !py::isinstance<py::int_>(o) && py::hasattr(o, "dtype") &&
      py::hasattr(o, "item"))
    return to_json(o.attr("item")());  // a numpy scalar
  try {
    return pyjson::to_json(o);
  } catch (const std::runtime_error&) {
    throw core::UsageError("query", "holds a " + py::str(py::type::handle_of(o).attr("__name__")).cast<std::string>() +
                                        ", which is not JSON (dict, list, str, number, bool, None or a numpy array)");
  }
}

std::shared_ptr<const engine::Collection> OpenDatabase::collection(const app::EngineArgs& e) {
  std::ostringstream key;
  key << e.backend << '|' << e.cost << '|' << e.iterations << '|' << e.shrink << '|' << e.pitch_range[0] << ','
      << e.pitch_range[1] << '|' << e.ann << '|' << e.ann_index << '|' << e.ann_search.neighbours << ','
      << e.ann_search.checks << '|' << e.consensus << '|' << e.consensus_margin << '|' << e.diversity << '|'
      << e.calibration;
  std::lock_guard<std::mutex> lock(mutex_);
  auto& c = collections_[key.str()];
  if (!c) {
    // As `query` builds it, for requests up to the largest `top` (SearchRequest::kMaxTop,
    // within the Vulkan backend's limit, so the backend chosen is the command's).
    engine::SearcherOptions options = app::searcher_options(e, engine::SearchRequest::kMaxTop, &db, path);
    options.ann = app::open_ann(e, path, db.snapshots);
    c = std::make_shared<const engine::Collection>(db, path, options, [](const std::string&) {});
  }
  return c;
}

void OpenDatabase::forget_searches() {
  std::lock_guard<std::mutex> lock(mutex_);
  collections_.clear();
}

}  // namespace s2m::python
