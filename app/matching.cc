#include "app/matching.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "engine/pose_math.h"

namespace s2m::app {

void add_engine_flags(CLI::App* cmd, EngineArgs& e, bool with_cost) {
  cmd->add_option("--backend", e.backend,
                  "cpu (all cores), vulkan (compute shaders), auto (Vulkan if a device works, else the CPU) "
                  "or reference (the literal, single-threaded Algorithm 3)")
      ->check(CLI::IsMember({"cpu", "vulkan", "auto", "reference"}))
      ->capture_default_str();
  if (with_cost)
    cmd->add_option("--cost", e.cost,
                    "vector (default: drawn vs projected bone vectors, scale-free) or angle (the method's Equation "
                    "3.2 with the Table 4.1 weights)")
        ->check(CLI::IsMember({"vector", "angle"}))
        ->capture_default_str();
  cmd->add_option("--iterations", e.iterations,
                  "Camera search iterations: 5 x 5 yaw/pitch grids, each 3 times finer than the last "
                  "(5: yaw to 0.9 degrees)")
      ->check(CLI::Range(1, 12))
      ->capture_default_str();
  cmd->add_option("--shrink", e.shrink, "How much finer each camera-search iteration's grid is than the last")
      ->check(CLI::Range(1.5, 5.0))
      ->capture_default_str();
  cmd->add_option("--pitch-range", e.pitch_range, "Camera pitches searched, degrees above the horizon: MIN,MAX")
      ->delimiter(',')
      ->expected(2)
      ->capture_default_str();
}

engine::CameraSearch camera_search(const EngineArgs& e) {
  engine::CameraSearch s;
  s.iterations = e.iterations;
  s.shrink = e.shrink;
  s.pitch_min = e.pitch_range.at(0);
  s.pitch_max = e.pitch_range.at(1);
  if (!(s.pitch_min < s.pitch_max) || s.pitch_min < -89 || s.pitch_max > 89)
    throw std::invalid_argument("--pitch-range needs MIN < MAX within -89..89 degrees");
  return s;
}

engine::MatchOptions match_options(const EngineArgs& e, bool all_snapshots) {
  engine::MatchOptions opt;
  engine::parse_cost(e.cost, opt.cost);
  opt.search = camera_search(e);
  opt.per_clip = !all_snapshots;
  return opt;
}

std::unique_ptr<engine::Matcher> open_matcher(const core::Database& db, const EngineArgs& e, bool quiet, int k) {
  engine::Backend backend;
  engine::parse_backend(e.backend, backend);
  std::string note;
  if (backend == engine::Backend::kAuto && k > kVulkanMaxResults) {
    backend = engine::Backend::kCpu;
    note = "the Vulkan backend returns at most " + std::to_string(kVulkanMaxResults) + " results (asked for " +
           std::to_string(k) + "), using the CPU backend";
  }
  auto m = engine::make_matcher(db.snapshots, db.motion, backend, &note);
  if (!note.empty() && !quiet) std::fprintf(stderr, "note: %s\n", note.c_str());
  return m;
}

nlohmann::json match_poses(const core::Database& db, const engine::Matcher& matcher, const engine::Query& query,
                           const engine::MatchOptions& options, int top) {
  nlohmann::json poses = nlohmann::json::array();
  for (size_t p = 0; p < query.poses.size(); ++p) {
    const auto start = std::chrono::steady_clock::now();
    const engine::MatchResults r = matcher.match(query.poses[p].skeleton, top, options);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    nlohmann::json results = nlohmann::json::array();
    for (size_t i = 0; i < r.size() && r.snapshot[i] >= 0; ++i) {
      const size_t s = static_cast<size_t>(r.snapshot[i]);
      const core::ClipInfo& clip = db.motion.clips[static_cast<size_t>(db.snapshots.clip[s])];
      results.push_back({{"rank", i + 1},
                         {"clip", clip.name},
                         {"description", clip.description},
                         {"snapshot", r.snapshot[i]},
                         {"frame", db.snapshots.frame[s]},
                         {"time", db.snapshots.time[s]},
                         {"score", r.score[i]},
                         {"yaw", r.yaw[i]},
                         {"pitch", r.pitch[i]},
                         {"arms_swapped", (r.swapped[i] & 1) != 0},
                         {"legs_swapped", (r.swapped[i] & 2) != 0}});
    }
    poses.push_back({{"pose", p}, {"milliseconds", ms}, {"results", results}});
  }
  return poses;
}

namespace {
std::string joint_name(int j) { return j >= 0 ? std::string(core::kJointName[static_cast<size_t>(j)]) : "-"; }
}  // namespace

nlohmann::json combined_results(const core::Database& db, const std::vector<engine::ClipMatch>& ranked, bool any_curve,
                                int top) {
  const size_t shown = std::min(ranked.size(), static_cast<size_t>(std::max(top, 0)));
  nlohmann::json results = nlohmann::json::array();
  for (size_t i = 0; i < shown; ++i) {
    const engine::ClipMatch& m = ranked[i];
    const core::ClipInfo& clip = db.motion.clips[static_cast<size_t>(m.clip)];
    nlohmann::json poses = nlohmann::json::array(), curves = nlohmann::json::array();
    for (size_t j = 0; j < m.poses.size(); ++j) {
      const engine::PoseHit& h = m.poses[j];
      const size_t s = static_cast<size_t>(h.snapshot);
      poses.push_back({{"pose", j},
                       {"snapshot", h.snapshot},
                       {"frame", db.snapshots.frame[s]},
                       {"time", db.snapshots.time[s]},
                       {"score", h.score},
                       {"time_weight", h.weight},
                       {"yaw", engine::yaw_degrees(h.yaw)},
                       {"pitch", h.pitch * 180.0 / M_PI},
                       {"arms_swapped", (h.swapped & 1) != 0},
                       {"legs_swapped", (h.swapped & 2) != 0}});
    }
    for (size_t c = 0; c < m.curves.size(); ++c) {
      const engine::CurveHit& h = m.curves[c];
      curves.push_back(
          {{"curve", c}, {"joint", joint_name(h.joint)}, {"score", h.score}, {"start", h.start}, {"end", h.end}});
    }
    results.push_back({{"rank", i + 1},
                       {"clip", clip.name},
                       {"description", clip.description},
                       {"score", m.score},
                       {"pose_score", m.pose_score},
                       {"curve_score", any_curve ? nlohmann::json(m.curve_score) : nlohmann::json(nullptr)},
                       {"poses", poses},
                       {"curves", curves}});
  }
  return results;
}

nlohmann::json curve_list(const engine::Query& query) {
  nlohmann::json out = nlohmann::json::array();
  for (const engine::Curve& c : query.curves)
    out.push_back({{"kind", engine::to_string(c.kind)},
                   {"joint", joint_name(c.joint)},
                   {"joint_inferred", c.joint_inferred},
                   {"pose", c.pose},
                   {"points", c.points.size()}});
  return out;
}

}  // namespace s2m::app
