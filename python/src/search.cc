// Database.search and Database.search_many (their keywords: python/sketch2mocap/__init__.py):
// every query read by engine::parse_query (or read_query for a file), searched by the
// engine::Collection `query` builds, the results as objects whose fields are those of
// `query --json` (app/result_json.h), the GIL released while the engine works.

#include <chrono>
#include <optional>
#include <vector>

#include "app/result_json.h"
#include "binding.h"
#include "core/error.h"
#include "engine/match/pose_math.h"
#include "engine/rank/action_labels.h"
#include "engine/rank/consensus.h"

namespace s2m::python {

namespace {

// What a result needs after the search: the query, the request and the engine's answer,
// with the collection and database they refer to.
struct SearchState {
  DatabasePtr db;
  std::shared_ptr<const engine::Collection> collection;
  engine::Query query;
  engine::SearchRequest request;
  engine::SearchResult result;
  std::string origin;
};

std::optional<std::string> action_of(const core::ClipInfo& clip) {
  const int label = engine::action_label(clip.description);
  if (label < 0) return std::nullopt;
  return engine::action_labels()[static_cast<size_t>(label)];
}

// A snapshot a key pose matched: the fields of a result of `query --json`.
struct Hit {
  int rank = 0;
  std::string clip;
  int clip_index = 0;
  int database = 0;
  std::string description;
  std::optional<std::string> action;
  int pose = 0;
  int snapshot = 0, frame = 0;
  double time = 0, score = 0;
  std::optional<double> time_weight;     // in a combined ranking: G of Equation 3.5
  std::optional<double> consensus;       // consensus_deg
  std::optional<double> error_estimate;  // error_estimate_deg
  double yaw = 0, pitch = 0;             // degrees
  std::optional<bool> promoted;          // one key pose: moved up by action variety
  bool arms_swapped = false, legs_swapped = false;
  engine::Projection projection;
};

// A clip of a combined ranking (several key poses or curves).
struct ClipResult {
  int rank = 0;
  std::string clip;
  int clip_index = 0;
  int database = 0;
  std::string description;
  std::optional<std::string> action;
  double score = 0, pose_score = 0;
  std::optional<double> curve_score;
  py::list poses;   // Hit, one per key pose
  py::list curves;  // dicts, one per curve
};

struct Result {
  std::shared_ptr<const SearchState> state;
  py::list poses;  // [key pose] list of Hit
  py::list clips;  // ClipResult, combined only
  py::list main;   // what the sequence holds: `clips` when combined, else poses[0]
  const py::list& ranking() const { return main; }
};

void set_camera(Hit& h, float yaw, float pitch, uint8_t labelling) {
  h.yaw = engine::yaw_degrees(yaw);
  h.pitch = engine::degrees(pitch);
  h.arms_swapped = (labelling & 1) != 0;
  h.legs_swapped = (labelling & 2) != 0;
}

Hit make_hit(const SearchState& s, int32_t database, int32_t clip, int32_t snapshot, size_t rank, size_t pose) {
  const core::Database& db = s.collection->database(static_cast<size_t>(database));
  const core::ClipInfo& info = db.motion.clips[static_cast<size_t>(clip)];
  Hit h;
  h.rank = static_cast<int>(rank);
  h.clip = s.collection->clip_name(static_cast<size_t>(database), clip);
  h.clip_index = clip;
  h.database = database;
  h.description = info.description;
  h.action = action_of(info);
  h.pose = static_cast<int>(pose);
  h.snapshot = snapshot;
  h.frame = db.snapshots.frame[static_cast<size_t>(snapshot)];
  h.time = db.snapshots.time[static_cast<size_t>(snapshot)];
  return h;
}

Result make_result(std::shared_ptr<const SearchState> state) {
  const SearchState& s = *state;
  Result out;
  for (size_t p = 0; p < s.result.poses.size(); ++p) {
    py::list hits;
    const auto& ranking = s.result.poses[p].hits;
    for (size_t i = 0; i < ranking.size(); ++i) {
      const engine::SnapshotHit& x = ranking[i];
      Hit h = make_hit(s, x.database, x.clip, x.snapshot, i + 1, p);
      h.score = x.score;
      if (x.risk_deg >= 0) h.consensus = x.risk_deg;
      if (x.error_estimate_deg >= 0) h.error_estimate = x.error_estimate_deg;
      h.promoted = x.promoted;
      set_camera(h, x.yaw, x.pitch, x.labelling);
      h.projection = x.projection;
      hits.append(std::move(h));
    }
    out.poses.append(hits);
  }
  for (size_t i = 0; i < s.result.clips.size(); ++i) {
    const engine::RankedClip& rc = s.result.clips[i];
    const engine::ClipMatch& m = rc.match;
    const core::ClipInfo& info = s.collection->database(static_cast<size_t>(rc.database)).motion.clips[m.clip];
    ClipResult c;
    c.rank = static_cast<int>(i + 1);
    c.clip = s.collection->clip_name(static_cast<size_t>(rc.database), m.clip);
    c.clip_index = m.clip;
    c.database = rc.database;
    c.description = info.description;
    c.action = action_of(info);
    c.score = m.score;
    c.pose_score = m.pose_score;
    if (!s.query.curves.empty()) c.curve_score = m.curve_score;
    for (size_t j = 0; j < m.poses.size(); ++j) {
      const engine::PoseHit& x = m.poses[j];
      Hit h = make_hit(s, rc.database, m.clip, x.snapshot, i + 1, j);
      h.score = x.score;
      h.time_weight = x.weight;
      set_camera(h, x.yaw, x.pitch, x.labelling);
      if (j < rc.projections.size()) h.projection = rc.projections[j];
      c.poses.append(std::move(h));
    }
    for (size_t k = 0; k < m.curves.size(); ++k) {
      const engine::CurveHit& x = m.curves[k];
      py::dict curve;
      curve["curve"] = k;
      curve["joint"] = app::joint_name(x.joint);
      curve["score"] = x.score;
      curve["start"] = x.start;
      curve["end"] = x.end;
      c.curves.append(curve);
    }
    out.clips.append(std::move(c));
  }
  out.main = s.result.combined ? out.clips : py::list(out.poses[0]);
  out.state = std::move(state);
  return out;
}

// The points of a projection as a (21, 2) float32 array, y times `y_sign`.
py::array_t<float> points(const std::array<glm::vec2, core::kJoints>& p, float y_sign) {
  py::array_t<float> out({py::ssize_t{core::kJoints}, py::ssize_t{2}});
  float* o = out.mutable_data();
  for (const glm::vec2& x : p) *o++ = x.x, *o++ = y_sign * x.y;
  return out;
}

engine::SearchRequest read_request(const py::dict& s) {
  using Request = engine::SearchRequest;
  Request r;
  // The ranges of `query`'s flags (app/query_command.cc); Request::check then holds the
  // bounds every front end shares.
  r.top = setting<int>(s, "top");
  check_range("top", r.top, 1, Request::kMaxTop);
  r.all_snapshots = setting<bool>(s, "all_snapshots");
  const py::object text = s["text"];
  r.text = text.is_none() ? "" : text.cast<std::string>();
  r.vary_actions = setting<int>(s, "vary_actions");
  check_range("vary_actions", r.vary_actions, 0, engine::kVaryPool);
  r.time_sigma = setting<double>(s, "time_sigma");
  if (!(r.time_sigma > 0)) throw core::UsageError("time_sigma", "must be above 0");
  r.curve_weight = setting<double>(s, "curve_weight");
  check_range("curve_weight", r.curve_weight, 0, 1);
  r.curve_window = setting<double>(s, "curve_window");
  check_range("curve_window", r.curve_window, Request::kMinCurveWindow, Request::kMaxCurveWindow);
  return r;
}

// queries[i]: a path (str) to a query file, or a JSON-like object; origins[i] names it
// in errors (a file names itself).
py::list search(const DatabasePtr& d, const py::list& queries, const std::vector<std::string>& origins,
                const py::dict& request_settings, const py::dict& engine_settings) {
  const engine::SearchRequest request = read_request(request_settings);
  const app::EngineArgs engine = engine_args(engine_settings, true);
  struct Item {
    std::optional<std::string> file;
    nlohmann::json json;
    std::string origin;
  };
  std::vector<Item> items(queries.size());
  for (size_t i = 0; i < items.size(); ++i) {
    const py::handle q = queries[i];
    items[i].origin = origins.at(i);
    if (py::isinstance<py::str>(q))
      items[i].file = q.cast<std::string>();
    else
      items[i].json = to_json(q);
  }
  std::vector<std::shared_ptr<SearchState>> states;
  states.reserve(items.size());
  {
    py::gil_scoped_release release;
    const std::shared_ptr<const engine::Collection> collection = d->collection(engine);
    for (Item& item : items) {
      auto s = std::make_shared<SearchState>();
      s->db = d;
      s->collection = collection;
      s->origin = item.file ? *item.file : item.origin;
      s->query = item.file ? engine::read_query(*item.file) : engine::parse_query(item.json, item.origin);
      s->request = request;
      s->request.check(s->query, s->origin);
      s->result = collection->search(s->query, s->request);
      d->db.check_file();
      states.push_back(std::move(s));
    }
  }
  py::list out;
  for (auto& s : states) out.append(make_result(std::move(s)));
  return out;
}

// For bench/python_search_bench.py: `repeat` searches of one query by the engine alone,
// in C++ (seconds each): Collection::search, and parse_query plus Collection::search.
py::dict bench_search(const DatabasePtr& d, const py::object& query, const py::dict& request_settings,
                      const py::dict& engine_settings, int repeat) {
  const engine::SearchRequest request = read_request(request_settings);
  const app::EngineArgs engine = engine_args(engine_settings, true);
  const nlohmann::json json = to_json(query);
  std::vector<double> search_s, parse_search_s;
  {
    py::gil_scoped_release release;
    const auto collection = d->collection(engine);
    const engine::Query q = engine::parse_query(json, "query");
    using clock = std::chrono::steady_clock;
    for (int i = 0; i < repeat; ++i) {
      const auto t0 = clock::now();
      const engine::SearchResult r = collection->search(q, request);
      const auto t1 = clock::now();
      const engine::Query parsed = engine::parse_query(json, "query");
      const engine::SearchResult r2 = collection->search(parsed, request);
      const auto t2 = clock::now();
      search_s.push_back(std::chrono::duration<double>(t1 - t0).count());
      parse_search_s.push_back(std::chrono::duration<double>(t2 - t1).count());
    }
  }
  py::dict out;
  out["search_s"] = search_s;
  out["parse_search_s"] = parse_search_s;
  return out;
}

// Optional doubles and strings as Python None.
template <typename T>
py::object optional(const std::optional<T>& v) {
  return v ? py::cast(*v) : py::none();
}

}  // namespace

void register_search(py::module_& m) {
  py::class_<Hit>(m, "Hit",
                  "A snapshot a key pose matched: the fields of a result of `query --json` (angles in degrees).")
      .def_readonly("rank", &Hit::rank, "1 for the best.")
      .def_readonly("clip", &Hit::clip, "The clip's name.")
      .def_readonly("clip_index", &Hit::clip_index, "The clip's index in Database.clips.")
      .def_readonly("description", &Hit::description)
      .def_property_readonly(
          "action", [](const Hit& h) { return optional(h.action); }, "The clip's action label, None when none applies.")
      .def_readonly("pose", &Hit::pose, "The key pose of the query it answers.")
      .def_readonly("snapshot", &Hit::snapshot, "Index into the database's snapshot arrays.")
      .def_readonly("frame", &Hit::frame, "Frame of the clip.")
      .def_readonly("time", &Hit::time, "Seconds from the clip's start.")
      .def_readonly("score", &Hit::score, "Similarity, higher is better (the matcher's, after re-ranking).")
      .def_property_readonly(
          "time_weight", [](const Hit& h) { return optional(h.time_weight); },
          "In a combined ranking, G of Equation 3.5 (how near its desired time); else None.")
      .def_property_readonly(
          "consensus", [](const Hit& h) { return optional(h.consensus); },
          "Degrees: its expected disagreement with the other results (consensus_deg), None when "
          "not re-ranked.")
      .def_property_readonly(
          "error_estimate", [](const Hit& h) { return optional(h.error_estimate); },
          "Estimated pose error in degrees (error_estimate_deg), None without an error model "
          "(DATABASE.calibration.json, written by `eval --calibrate`).")
      .def_property_readonly(
          "promoted", [](const Hit& h) { return optional(h.promoted); },
          "One key pose: True when action variety (vary_actions) moved it up to show another "
          "action; None in a combined ranking.")
      .def_readonly("yaw", &Hit::yaw, "Camera yaw, degrees in [0, 360).")
      .def_readonly("pitch", &Hit::pitch, "Camera pitch, degrees above the horizon.")
      .def_readonly("arms_swapped", &Hit::arms_swapped, "Matched with the sketch's arms' sides swapped.")
      .def_readonly("legs_swapped", &Hit::legs_swapped, "Matched with the sketch's legs' sides swapped.")
      .def_readonly("database", &Hit::database, "The database's place in the collection (0 for one database).")
      .def_property_readonly(
          "projection", [](const Hit& h) { return points(h.projection.joints, 1.0f); },
          "float32 array (21, 2): the matched snapshot through its camera, screen metres, x right, y up, pelvis at "
          "the origin (the JSON's joints2d, which rounds to 1e-4).")
      .def_property_readonly(
          "overlay", [](const Hit& h) { return points(h.projection.overlay, -1.0f); },
          "float32 array (21, 2): the same figure fitted over the sketch, canvas units, y down (the JSON's "
          "overlay).")
      .def("__repr__", [](const Hit& h) {
        return "<Hit " + std::to_string(h.rank) + ": " + h.clip + " frame " + std::to_string(h.frame) + ", score " +
               py::str(py::float_(h.score)).cast<std::string>() + ">";
      });

  py::class_<ClipResult>(m, "ClipResult",
                         "A clip of a combined ranking (several key poses or curves): the fields of a combined "
                         "result of `query --json`.")
      .def_readonly("rank", &ClipResult::rank)
      .def_readonly("clip", &ClipResult::clip)
      .def_readonly("clip_index", &ClipResult::clip_index)
      .def_readonly("description", &ClipResult::description)
      .def_property_readonly("action", [](const ClipResult& c) { return optional(c.action); })
      .def_readonly("database", &ClipResult::database)
      .def_readonly("score", &ClipResult::score, "F of Equation 3.6.")
      .def_readonly("pose_score", &ClipResult::pose_score, "M of Equation 3.5.")
      .def_property_readonly(
          "curve_score", [](const ClipResult& c) { return optional(c.curve_score); },
          "C of Equation 3.6; None without curves.")
      .def_readonly("poses", &ClipResult::poses, "One Hit per key pose: where it matched in the clip.")
      .def_readonly("curves", &ClipResult::curves, "One dict per curve: curve, joint, score, start, end (seconds).")
      .def("__repr__", [](const ClipResult& c) {
        return "<ClipResult " + std::to_string(c.rank) + ": " + c.clip + ", score " +
               py::str(py::float_(c.score)).cast<std::string>() + ">";
      });

  py::class_<Result>(m, "SearchResult",
                     "The answer to one query: a sequence of its ranking (Hit for one key pose, ClipResult for "
                     "several key poses or curves), best first.")
      .def("__len__", [](const Result& r) { return r.ranking().size(); })
      .def("__getitem__", [](const Result& r, const py::object& i) { return r.ranking()[i]; })
      .def("__iter__", [](const Result& r) { return r.ranking().attr("__iter__")(); })
      .def_property_readonly(
          "combined", [](const Result& r) { return r.state->result.combined; },
          "True for several key poses or any curve: the ranking is of clips.")
      .def_readonly("poses", &Result::poses, "[key pose]: that pose's own best snapshots (lists of Hit).")
      .def_readonly("clips", &Result::clips, "The combined ranking (ClipResult), empty for one key pose.")
      .def_property_readonly(
          "backend", [](const Result& r) { return r.state->collection->searcher(0).matcher().name(); },
          "The matcher that ran, e.g. \"cpu (avx2, 2 threads)\".")
      .def_property_readonly(
          "milliseconds",
          [](const Result& r) {
            const auto& x = r.state->result;
            return x.combined ? x.milliseconds : (x.poses.empty() ? 0.0 : x.poses[0].milliseconds);
          },
          "The engine's own time for this search (the JSON's milliseconds).")
      .def_property_readonly(
          "clips_searched", [](const Result& r) { return r.state->result.clips_searched; },
          "Clips the text filter let through (all without one).")
      .def(
          "to_json",
          [](const Result& r, bool projections) {
            const SearchState& s = *r.state;
            nlohmann::json out = {{"database", s.db->path}, {"sketch", s.origin}};
            out.update(app::search_json(*s.collection, s.query, s.request, s.result, projections));
            return to_python(out);
          },
          py::arg("projections") = false,
          "The JSON of `query --json` as a dict (\"database\" and \"sketch\" name the file and the query); with "
          "projections, also each result's joints2d and overlay and each pose's sketch and strokes, as the sketch "
          "pad's POST /api/query answers.")
      .def("__repr__", [](const Result& r) {
        const py::list& list = r.ranking();
        std::string first = list.empty() ? "no results" : "first " + py::repr(list[0]).cast<std::string>();
        return "<SearchResult: " + std::to_string(list.size()) + " results, " + first + ">";
      });

  m.def("_search", &search, py::arg("db"), py::arg("queries"), py::arg("origins"), py::arg("request"),
        py::arg("engine"));
  m.def("_bench_search", &bench_search, py::arg("db"), py::arg("query"), py::arg("request"), py::arg("engine"),
        py::arg("repeat"));
}

}  // namespace s2m::python
