#include "engine/rank/consensus.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "core/error.h"
#include "core/json_text.h"
#include "engine/match/pose_math.h"

namespace s2m::engine {

namespace {

// v[i] = old v[order[i]] for the first order.size() entries; nothing when v is shorter
// (an array the caller did not fill).
template <class V>
void permute_front(V& v, const std::vector<size_t>& order) {
  if (v.size() < order.size()) return;
  const V copy = v;
  for (size_t i = 0; i < order.size(); ++i) v[i] = copy[order[i]];
}

std::array<glm::vec3, kBones> bone_directions(const core::JointPositions& pose, int labelling) {
  std::array<glm::vec3, kBones> d;
  for (int k = 0; k < kBones; ++k) {
    const glm::vec3 v = pose[static_cast<size_t>(relabel(kBoneJoint[k], labelling))] -
                        pose[static_cast<size_t>(relabel(kBoneParent[k], labelling))];
    const float len = glm::length(v);
    d[k] = len > 0 ? v / len : glm::vec3(0);
  }
  return d;
}

// The order of consensus_order from the first n entries' pairwise distances d[i * n + j].
ConsensusOrder order_by_consensus(const std::vector<double>& d, size_t n, size_t entries,
                                  const std::vector<float>& scores, const ConsensusOptions& options,
                                  double spread_temperature) {
  ConsensusOrder out;
  out.order.resize(entries);
  std::iota(out.order.begin(), out.order.end(), size_t{0});
  out.risk.assign(entries, -1.0);
  if (spread_temperature > 0) out.spread.assign(entries, -1.0);
  if (n < 2) return out;
  // Each entry's expected distance to the others, weighted by exp((score - best) / t).
  auto risks = [&](double t) {
    std::vector<double> w(n), risk(n, 0.0);
    for (size_t k = 0; k < n; ++k) w[k] = std::exp((static_cast<double>(scores[k]) - scores[0]) / t);
    const double wsum = std::accumulate(w.begin(), w.end(), 0.0);
    for (size_t r = 0; r < n; ++r) {
      for (size_t k = 0; k < n; ++k) risk[r] += w[k] * d[r * n + k];
      risk[r] /= wsum;
    }
    return risk;
  };
  const std::vector<double> risk = risks(options.temperature);
  // Those within the margin (a prefix: scores are in descending order) by risk; stable,
  // so that equal risks keep the matcher's order.
  const double margin = std::min(options.margin, options.relative_margin * (1.0 - static_cast<double>(scores[0])));
  size_t close = 1;
  while (close < n && scores[close] >= scores[0] - margin) ++close;
  std::stable_sort(out.order.begin(), out.order.begin() + static_cast<std::ptrdiff_t>(close),
                   [&](size_t x, size_t y) { return risk[x] < risk[y]; });
  const double diversity =
      std::min(options.diversity, options.relative_diversity * (1.0 - static_cast<double>(scores[out.order[0]])));
  if (diversity > 0 && options.diversity_degrees > 0) {
    const size_t places = std::min(n, static_cast<size_t>(std::max(options.diverse, 0)));
    for (size_t place = 1; place < places; ++place) {
      size_t best = place;
      double best_value = -INFINITY;
      for (size_t c = place; c < n; ++c) {
        double nearest = INFINITY;
        for (size_t p = 0; p < place; ++p) nearest = std::min(nearest, d[out.order[c] * n + out.order[p]]);
        const double value = static_cast<double>(scores[out.order[c]]) -
                             diversity * std::max(0.0, 1.0 - nearest / options.diversity_degrees);
        if (value > best_value) best = c, best_value = value;  // ties: the earlier place
      }
      std::rotate(out.order.begin() + static_cast<std::ptrdiff_t>(place),
                  out.order.begin() + static_cast<std::ptrdiff_t>(best),
                  out.order.begin() + static_cast<std::ptrdiff_t>(best) + 1);
    }
  }
  for (size_t i = 0; i < n; ++i) out.risk[i] = risk[out.order[i]];
  if (spread_temperature > 0) {
    const std::vector<double> spread = risks(spread_temperature);
    for (size_t i = 0; i < n; ++i) out.spread[i] = spread[out.order[i]];
  }
  return out;
}

}  // namespace

double pose_distance(const core::JointPositions& a, const core::JointPositions& b) {
  const std::array<glm::vec3, kBones> u = bone_directions(a, 0);
  double best = INFINITY;
  for (int labelling = 0; labelling < 4; ++labelling) {
    const std::array<glm::vec3, kBones> v = bone_directions(b, labelling);
    // cos t_k(yaw) = a_k + b_k cos(yaw) + c_k sin(yaw) (engine/match/pose_math.h); the sum is
    // largest at yaw = atan2(sum c, sum b).
    std::array<TurnCosine, kBones> t;
    double sb = 0, sc = 0;
    for (int k = 0; k < kBones; ++k) {
      t[k] = turn_cosine(u[k], v[k]);
      sb += t[k].b;
      sc += t[k].c;
    }
    const double yaw = std::atan2(sc, sb), cy = std::cos(yaw), sy = std::sin(yaw);
    double sum = 0;
    for (int k = 0; k < kBones; ++k) sum += std::acos(std::clamp(t[k].a + t[k].b * cy + t[k].c * sy, -1.0, 1.0));
    best = std::min(best, sum / kBones);
  }
  return best * 180 / M_PI;
}

double pose_distance(const core::SnapshotDb& db, int32_t a, int32_t b) {
  return pose_distance(db.joints(a), db.joints(b));
}

ConsensusOrder consensus_order(const core::SnapshotDb& db, const std::vector<int32_t>& snapshots,
                               const std::vector<float>& scores, const ConsensusOptions& options,
                               double spread_temperature) {
  size_t n = 0;
  while (n < snapshots.size() && n < static_cast<size_t>(std::max(options.candidates, 0)) && snapshots[n] >= 0) ++n;
  std::vector<core::JointPositions> poses;
  for (size_t i = 0; i < n; ++i) poses.push_back(db.joints(snapshots[i]));
  std::vector<double> d(n * n, 0.0);
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) d[i * n + j] = d[j * n + i] = pose_distance(poses[i], poses[j]);
  return order_by_consensus(d, n, snapshots.size(), scores, options, spread_temperature);
}

ConsensusOrder consensus_order(const std::vector<core::JointPositions>& poses, const std::vector<float>& scores,
                               const ConsensusOptions& options, double spread_temperature) {
  const size_t n = std::min({poses.size(), scores.size(), static_cast<size_t>(std::max(options.candidates, 0))});
  std::vector<double> d(n * n, 0.0);
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) d[i * n + j] = d[j * n + i] = pose_distance(poses[i], poses[j]);
  return order_by_consensus(d, n, scores.size(), scores, options, spread_temperature);
}

double ErrorModel::estimate(double risk, double best_score) const {
  const double fit = std::log(std::max(1e-6, 1.0 - best_score));
  return std::exp(c0 + c_risk * risk + c_fit * fit);
}

namespace {

// Least squares of log(error) on (1, risk, log(1 - score)) over `rows` of `samples`.
ErrorModel least_squares(const std::vector<CalibrationSample>& samples, const std::vector<size_t>& rows) {
  glm::dmat3 ata(0.0);
  glm::dvec3 aty(0.0);
  for (size_t r : rows) {
    const CalibrationSample& s = samples[r];
    const glm::dvec3 x(1.0, s.risk, std::log(std::max(1e-6, 1.0 - s.best_score)));
    ata += glm::outerProduct(x, x);
    aty += x * std::log(std::max(0.1, s.error));
  }
  if (std::abs(glm::determinant(ata)) < 1e-12)
    throw std::invalid_argument("the calibration queries do not vary enough to fit an error model");
  const glm::dvec3 c = glm::inverse(ata) * aty;
  ErrorModel m;
  m.c0 = c.x;
  m.c_risk = c.y;
  m.c_fit = c.z;
  return m;
}

}  // namespace

namespace {

// Ranks (1-based, ties sharing their mean rank) of `v`.
std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<size_t> order(v.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]]) ++j;
    for (size_t k = i; k <= j; ++k) r[order[k]] = 0.5 * static_cast<double>(i + j) + 1;
    i = j + 1;
  }
  return r;
}

}  // namespace

double rank_correlation(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size() || a.size() < 2) return NAN;
  const std::vector<double> ra = ranks(a), rb = ranks(b);
  const double n = static_cast<double>(a.size()), mean = (n + 1) / 2;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < ra.size(); ++i) {
    sab += (ra[i] - mean) * (rb[i] - mean);
    saa += (ra[i] - mean) * (ra[i] - mean);
    sbb += (rb[i] - mean) * (rb[i] - mean);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : NAN;
}

ErrorModel fit_error_model(const std::vector<CalibrationSample>& samples) {
  constexpr size_t kFolds = 5;
  if (samples.size() < 20)
    throw std::invalid_argument("an error model needs at least 20 calibration queries, got " +
                                std::to_string(samples.size()));
  std::vector<double> miss, estimate(samples.size()), truth(samples.size());
  int within = 0;
  for (size_t f = 0; f < kFolds; ++f) {
    std::vector<size_t> train, test;
    for (size_t i = 0; i < samples.size(); ++i) (i % kFolds == f ? test : train).push_back(i);
    const ErrorModel m = least_squares(samples, train);
    for (size_t i : test) {
      estimate[i] = m.estimate(samples[i].risk, samples[i].best_score);
      truth[i] = samples[i].error;
      const double e = std::abs(estimate[i] - samples[i].error);
      miss.push_back(e);
      within += e <= 5.0;
    }
  }
  std::vector<size_t> all(samples.size());
  std::iota(all.begin(), all.end(), size_t{0});
  ErrorModel m = least_squares(samples, all);
  m.queries = static_cast<int>(samples.size());
  m.within_5 = static_cast<double>(within) / static_cast<double>(samples.size());
  m.rank_correlation = rank_correlation(estimate, truth);
  std::nth_element(miss.begin(), miss.begin() + static_cast<std::ptrdiff_t>(miss.size() / 2), miss.end());
  m.median_abs = miss[miss.size() / 2];
  return m;
}

uint64_t database_fingerprint(const core::SnapshotDb& db) {
  // FNV-1a over the counts and about 4,096 positions spread over the whole array: it
  // tells databases apart at no cost to start-up; it is not an integrity check (the
  // database's own checksums are).
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](uint64_t v) {
    for (int i = 0; i < 8; ++i) h = (h ^ ((v >> (8 * i)) & 0xff)) * 1099511628211ull;
  };
  mix(db.size());
  mix(db.positions.size());
  const size_t step = std::max<size_t>(1, db.positions.size() / 4096);
  const int16_t* p = db.positions.data();
  for (size_t i = 0; i < db.positions.size(); i += step) {
    mix(static_cast<uint16_t>(p[i]));
    mix(static_cast<uint64_t>(db.clip[i / core::kStoredPerSnapshot]));
  }
  return h;
}

void apply_consensus(const core::SnapshotDb& db, MatchResults& r, const ConsensusOptions& options,
                     std::vector<double>* risk, double spread_temperature, std::vector<double>* spread) {
  const ConsensusOrder o = consensus_order(db, r.snapshot, r.score, options, spread_temperature);
  permute_front(r.snapshot, o.order);
  permute_front(r.score, o.order);
  permute_front(r.yaw, o.order);
  permute_front(r.pitch, o.order);
  permute_front(r.labelling, o.order);
  if (risk) *risk = o.risk;
  if (spread) *spread = o.spread;
}

std::vector<size_t> vary_actions_order(const std::vector<int>& labels, int places, int pool) {
  const size_t n = labels.size();
  std::vector<size_t> order;
  order.reserve(n);
  std::vector<char> taken(n, 0);
  std::vector<int> shown;
  const size_t in_pool = std::min(n, static_cast<size_t>(std::max(pool, 0)));
  for (size_t slot = 0; slot < n; ++slot) {
    size_t pick = n;
    if (slot > 0 && slot < static_cast<size_t>(places))
      for (size_t k = 0; k < in_pool && pick == n; ++k)
        if (!taken[k] && labels[k] >= 0 && std::find(shown.begin(), shown.end(), labels[k]) == shown.end()) pick = k;
    if (pick == n)
      for (size_t k = 0; k < n && pick == n; ++k)
        if (!taken[k]) pick = k;
    taken[pick] = 1;
    shown.push_back(labels[pick]);
    order.push_back(pick);
  }
  return order;
}

void apply_action_variety(const core::SnapshotDb& db, const std::vector<int>& clip_label, MatchResults& r, int places,
                          std::vector<double>* risk, std::vector<double>* spread) {
  if (places < 2) return;
  size_t n = 0;  // entries up to the padding
  while (n < r.size() && r.snapshot[n] >= 0) ++n;
  std::vector<int> labels(n);
  for (size_t i = 0; i < n; ++i)
    labels[i] = clip_label.at(static_cast<size_t>(db.clip[static_cast<size_t>(r.snapshot[i])]));
  const std::vector<size_t> order = vary_actions_order(labels, places);
  permute_front(r.snapshot, order);
  permute_front(r.score, order);
  permute_front(r.yaw, order);
  permute_front(r.pitch, order);
  permute_front(r.labelling, order);
  if (risk) permute_front(*risk, order);
  if (spread) permute_front(*spread, order);
}

std::string calibration_path(const std::string& database) { return database + ".calibration.json"; }

void write_error_model(const std::string& path, const ErrorModel& m) {
  nlohmann::json j = {{"format", "sketch2mocap error model 2"},
                      {"temperature", m.temperature},
                      {"database_id", std::to_string(m.database_id)},
                      {"c0", m.c0},
                      {"c_risk", m.c_risk},
                      {"c_fit", m.c_fit},
                      {"queries", m.queries},
                      {"within_5", m.within_5},
                      {"median_abs", m.median_abs},
                      {"rank_correlation", std::isnan(m.rank_correlation) ? nlohmann::json(nullptr)
                                                                          : nlohmann::json(m.rank_correlation)},
                      {"fitted_on", m.fitted_on}};
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    out << j.dump(2) << "\n";
    if (!out.flush()) throw core::InputError(path, "cannot write the error model");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw core::InputError(path, "cannot rename " + tmp + " into place: " + ec.message());
}

std::optional<ErrorModel> read_error_model(const std::string& path, uint64_t database_id) {
  std::ifstream in(path);
  if (!in) {
    if (!std::filesystem::exists(path)) return std::nullopt;
    throw core::InputError(path, "cannot read the error model");
  }
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = core::parse_json(text.str(), path);
  auto field = [&](const char* name) -> const nlohmann::json& {
    if (!j.is_object() || !j.contains(name))
      throw core::InputError(path, std::string("missing field \"") + name + "\"");
    return j.at(name);
  };
  auto number = [&](const char* name) {
    const nlohmann::json& v = field(name);
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      throw core::InputError(path, std::string("field \"") + name + "\" must be a finite number");
    return v.get<double>();
  };
  // Format 1 read the risk under the ranking's temperature of its day, 0.004.
  const nlohmann::json& format = field("format");
  const bool first = format == "sketch2mocap error model 1";
  if (!first && format != "sketch2mocap error model 2")
    throw core::InputError(
        path, "field \"format\": not a sketch2mocap error model (expected \"sketch2mocap error model 2\")");
  const nlohmann::json& id = field("database_id");
  if (!id.is_string() || id.get<std::string>() != std::to_string(database_id))
    throw core::InputError(path,
                           "the error model was fitted on another database (field \"database_id\"); run "
                           "`sketch2mocap eval DATABASE --calibrate` again");
  ErrorModel m;
  m.database_id = database_id;
  m.c0 = number("c0");
  m.c_risk = number("c_risk");
  m.c_fit = number("c_fit");
  m.temperature = first ? 0.004 : number("temperature");
  if (!(m.temperature > 0)) throw core::InputError(path, "field \"temperature\" must be positive");
  m.queries = static_cast<int>(number("queries"));
  m.within_5 = number("within_5");
  m.median_abs = number("median_abs");
  // Written since the estimate's ranking was measured; older files lack it.
  if (j.contains("rank_correlation") && j["rank_correlation"].is_number())
    m.rank_correlation = j["rank_correlation"].get<double>();
  if (j.contains("fitted_on") && j["fitted_on"].is_string()) m.fitted_on = j["fitted_on"].get<std::string>();
  return m;
}

}  // namespace s2m::engine
