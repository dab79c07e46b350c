#pragma once
// Re-ranking one key pose's results by consensus, and an estimate of a result's pose
// error in degrees.
//
// A drawing fixes the 2D figure, not its depth: a limb drawn towards the camera and one
// drawn away from it score alike, so the first result is often one of several poses the
// drawing cannot tell apart, and not always the likeliest. The results near the top
// are samples of what the drawing could be. Minimum Bayes risk picks, among the first
// `candidates`, the result with the least expected 3D disagreement with the others,
//     risk(r) = sum_k w_k d(r, k) / sum_k w_k,   w_k = exp((score_k - score_1) / T),
// d being pose_distance (the pose error of eval/eval.h between two snapshots, with
// its best turn in closed form). The pose most of the plausible readings agree with
// is the safest answer: measured leave-one-subject-out on strokes, it lowers the first
// result's median pose error by about 1.5 degrees (docs/accuracy.md, what was tried).
//
// The risk of the chosen result, and how well the best result fits, predict its true
// pose error; ErrorModel maps them to degrees. The risk it reads is weighted with a
// flatter temperature than the ranking's (kSpreadTemperature): how much all the
// plausible readings disagree predicts the error better than how much the closest do
// (docs/accuracy.md: within 5 degrees for 62% of leave-out queries at the ranking's 0.002, 69%
// at 0.016). It is fitted per database on that
// database's own leave-out queries (`eval --calibrate`) and stored beside it.

#include <array>
#include <cmath>
#include <cstdint>
#include <glm/vec3.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/database.h"
#include "engine/match/matcher.h"

namespace s2m::engine {

inline constexpr double kSpreadTemperature = 0.016;  // the risk ErrorModel reads (format 2)

struct ConsensusOptions {
  int candidates = 16;         // results compared; 0 or 1: off (results keep the matcher's order)
  double temperature = 0.002;  // T, in score units (scores of close matches differ by 1e-3 to 1e-2; docs/accuracy.md)
  // Only results within this of the best score are re-ranked (the rest keep their
  // places after them): a match clearly better than the others stays first. The margin
  // is at most relative_margin * (1 - best score), so that a near-exact fit (a drawing
  // of a pose that is in the database, traced closely) keeps its place too.
  double margin = 0.0015;
  double relative_margin = 0.25;
  // Then places 2 to `diverse` go, one by one, to the candidate whose score less
  //     diversity * max(0, 1 - d / diversity_degrees)
  // is best, d its pose distance to the nearest result placed above it: near-copies of
  // a pose already shown give way to the drawing's other readings (other depths, other
  // actions). The first result stays. 0: off. Chosen on `eval --dump` of seeds 1 and 7:
  // across subjects the same action among the first 4 rises by 1-3 points (docs/accuracy.md).
  // The penalty is at most relative_diversity * (1 - the first's score), so that a
  // near-exact fit (a traced pose of a clip in the database) keeps its near copies,
  // among them usually its own clip, close behind it.
  double diversity = 0.02;
  double relative_diversity = 1.0;
  double diversity_degrees = 10;
  int diverse = 8;
};

// Mean angle in degrees between the compared bones' 3D directions of snapshots a and b,
// b turned about the vertical by the turn that maximises the sum of the bones' cosines
// (closed form), under the best of the four left/right labellings. An upper bound of
// pose_error (eval/eval.h), within a fraction of a degree of it on similar poses.
double pose_distance(const core::SnapshotDb& db, int32_t a, int32_t b);
// The same for two poses given as their joints (as SnapshotDb::joint gives them).
double pose_distance(const core::JointPositions& a, const core::JointPositions& b);

// Reorders the entries among the first `candidates` whose score is within the margin of
// the first's by ascending risk (the others follow in their order), then diversifies
// places 2 to `diverse` among the first `candidates`; returns the
// permutation applied (order[i] = old index of new entry i) and each new entry's risk
// in degrees (entries past `candidates` get -1). Entries with snapshot < 0 end the list.
// With spread_temperature > 0, `spread` holds each new entry's risk under that
// temperature instead of options.temperature (what ErrorModel reads); else it is empty.
struct ConsensusOrder {
  std::vector<size_t> order;
  std::vector<double> risk;
  std::vector<double> spread;
};
ConsensusOrder consensus_order(const core::SnapshotDb& db, const std::vector<int32_t>& snapshots,
                               const std::vector<float>& scores, const ConsensusOptions& options,
                               double spread_temperature = 0);
// The same for entries given by their scores (best first, no padding) and the poses of
// at least the first options.candidates of them: how several databases' merged
// results are re-ranked as one database's would be (engine/search/collection.h).
ConsensusOrder consensus_order(const std::vector<core::JointPositions>& poses, const std::vector<float>& scores,
                               const ConsensusOptions& options, double spread_temperature = 0);

// consensus_order applied to a matcher's results (every parallel array permuted alike);
// `risk` and `spread`, when given, receive ConsensusOrder::risk and ::spread.
void apply_consensus(const core::SnapshotDb& db, MatchResults& results, const ConsensusOptions& options,
                     std::vector<double>* risk = nullptr, double spread_temperature = 0,
                     std::vector<double>* spread = nullptr);

// Action variety (SearchRequest::vary_actions; off by default). A drawing is often
// several actions' pose at once (a raised knee: a kick, a step of a dance, a jump's
// take-off), and a library where one action has most of the clips fills the first
// results with it. With variety, places 2 to `places` each go to the first entry, in
// the ranking's order and among its first `pool`, whose action (engine/rank/action_labels.h,
// read from its clip's description) none of the entries above it has; when every
// action among them is shown, the next in order. Unlabelled entries are never sought
// and lose places to those sought. The first entry stays. Measured (docs/accuracy.md): across subjects, at
// characteristic poses, the same action among the first 4 rises from 59.0-61.8% to 70.2-70.8% (74.0-76.0% with a ground
// line), while the best of the first 8 keeps its pose error; in the method's in-database test the own clip among the
// first 4 falls from 85% to 78%, as it gives way to other actions.
inline constexpr int kVaryPool = 32;
// The permutation (order[i] = old index of new entry i) for entries with these labels
// (best first; -1: unlabelled).
std::vector<size_t> vary_actions_order(const std::vector<int>& labels, int places, int pool = kVaryPool);
// vary_actions_order applied to a matcher's per-clip results (every parallel array
// permuted alike); a result's label is clip_label[its snapshot's clip]
// (clip_action_labels, engine/rank/action_labels.h). `risk` and `spread`, when given and
// not shorter, are permuted with them.
void apply_action_variety(const core::SnapshotDb& db, const std::vector<int>& clip_label, MatchResults& results,
                          int places, std::vector<double>* risk = nullptr, std::vector<double>* spread = nullptr);

// log(estimated error) = c0 + c_risk * risk + c_fit * log(1 - best score), risk under
// `temperature` (the spread); least squares over calibration queries (log, because errors spread more the larger they
// are). `within_5` is the share of the calibration queries whose estimate came within 5
// degrees of the true error, measured by 5-fold cross-validation.
struct ErrorModel {
  double c0 = 0, c_risk = 0, c_fit = 0;
  double temperature = kSpreadTemperature;  // of the risk it reads; 0.004 in files of format 1
  int queries = 0;
  double within_5 = 0, median_abs = 0;
  // Spearman's correlation of the cross-validated estimates with the true errors: how
  // well the estimate orders results by how wrong they are (NaN: not measured).
  double rank_correlation = NAN;
  std::string fitted_on;     // what it was fitted on (the eval settings), for people
  uint64_t database_id = 0;  // the database it belongs to (database_fingerprint)
  double estimate(double risk, double best_score) const;
};

// A sample of the calibration: the first result's features (its risk under
// kSpreadTemperature) and its true pose error.
struct CalibrationSample {
  double risk = 0, best_score = 0, error = 0;
};
// Throws std::invalid_argument with fewer than 20 samples.
ErrorModel fit_error_model(const std::vector<CalibrationSample>& samples);

// Spearman's rank correlation of a and b (ties share their mean rank); NaN for fewer than
// two pairs or a constant side.
double rank_correlation(const std::vector<double>& a, const std::vector<double>& b);

// Identifies a database's snapshots (count, clips and a hash of the positions): a
// calibration is refused on another database.
uint64_t database_fingerprint(const core::SnapshotDb& db);

// The calibration file beside a database: `<database>.calibration.json`.
std::string calibration_path(const std::string& database);
void write_error_model(const std::string& path, const ErrorModel& model);
// nullopt when the file does not exist; throws core::InputError naming the file and the
// field when it is malformed, or when it belongs to another database.
std::optional<ErrorModel> read_error_model(const std::string& path, uint64_t database_id);

}  // namespace s2m::engine
