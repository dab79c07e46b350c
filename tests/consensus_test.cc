// Consensus re-ranking and the error model (engine/rank/consensus.h).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <random>

#include "core/error.h"
#include "engine/rank/action_labels.h"
#include "engine/rank/consensus.h"
#include "engine/search/collection.h"
#include "eval/eval.h"
#include "tests/test_util.h"

namespace s2m::engine {
namespace {

const core::Database& sample() { return testing::sample_database(); }

TEST(ConsensusTest, PoseDistanceIsZeroOnItselfAndBoundsThePoseErrorFromAbove) {
  const core::SnapshotDb& db = sample().snapshots;
  std::mt19937 rng(5);
  std::uniform_int_distribution<int32_t> pick(0, static_cast<int32_t>(db.size()) - 1);
  EXPECT_NEAR(pose_distance(db, 7, 7), 0.0, 0.05);  // acos near 1 in float
  double worst_gap = 0;
  for (int i = 0; i < 60; ++i) {
    const int32_t a = pick(rng), b = pick(rng);
    const double fast = pose_distance(db, a, b), exact = pose_error(db, a, b);
    // pose_error searches the turn to 0.05 degrees in float; the closed form's turn is one of them.
    EXPECT_GE(fast, exact - 0.05) << a << " " << b;
    EXPECT_NEAR(pose_distance(db, b, a), fast, 0.5) << a << " " << b;
    worst_gap = std::max(worst_gap, fast - exact);
  }
  // Within a few degrees: the turn that maximises the cosines is near the one that
  // minimises the mean angle.
  EXPECT_LT(worst_gap, 6.0);
}

// Every other snapshot of `db` with its pose distance from `from`, nearest first.
std::vector<std::pair<double, int32_t>> nearest_first(const core::SnapshotDb& db, int32_t from) {
  std::vector<std::pair<double, int32_t>> out;
  for (int32_t s = 0; s < static_cast<int32_t>(db.size()); ++s)
    if (s != from) out.push_back({pose_distance(db, from, s), s});
  std::sort(out.begin(), out.end());
  return out;
}

TEST(ConsensusTest, TheResultTheOthersAgreeWithComesFirst) {
  const core::SnapshotDb& db = sample().snapshots;
  // A snapshot, the two nearest it, and the one farthest from it, all scored alike, the
  // odd one first.
  const int32_t b = 0;
  const std::vector<std::pair<double, int32_t>> by_distance = nearest_first(db, b);
  const int32_t odd = by_distance.back().second;
  ASSERT_GT(by_distance.back().first, 3 * by_distance[1].first);
  const std::vector<int32_t> snaps = {odd, b, by_distance[0].second, by_distance[1].second, -1};
  const std::vector<float> scores = {0.99f, 0.99f, 0.99f, 0.99f, 0.f};
  ConsensusOptions plain;  // consensus alone (diversity: the next test)
  plain.diversity = 0;
  const ConsensusOrder o = consensus_order(db, snaps, scores, plain);
  ASSERT_EQ(o.order.size(), snaps.size());
  EXPECT_NE(o.order[0], 0u);
  EXPECT_EQ(o.order[3], 0u);  // the odd pose last
  EXPECT_EQ(o.order[4], 4u);  // padding untouched
  for (size_t i = 1; i < 4; ++i) EXPECT_LE(o.risk[i - 1], o.risk[i]);
  EXPECT_EQ(o.risk[4], -1);

  // A much better score outweighs agreement: the temperature decides how much.
  const std::vector<float> sharp = {0.999f, 0.95f, 0.95f, 0.95f, 0.f};
  EXPECT_EQ(consensus_order(db, snaps, sharp, ConsensusOptions{}).order[0], 0u);
  // A near-exact fit keeps its place: the margin is at most a quarter of its misfit
  // (here 0.25 * 0.0002), so the others, 0.0003 behind, are not re-ranked past it; the
  // same gap behind a rougher fit (misfit 0.01) is within the margin.
  const std::vector<float> exact = {0.9998f, 0.9995f, 0.9995f, 0.9995f, 0.f};
  EXPECT_EQ(consensus_order(db, snaps, exact, ConsensusOptions{}).order[0], 0u);
  const std::vector<float> rough = {0.9900f, 0.9897f, 0.9897f, 0.9897f, 0.f};
  EXPECT_NE(consensus_order(db, snaps, rough, ConsensusOptions{}).order[0], 0u);
  // Off: the matcher's order.
  ConsensusOptions off;
  off.candidates = 0;
  EXPECT_EQ(consensus_order(db, snaps, scores, off).order[0], 0u);

  MatchResults r;
  r.snapshot = snaps;
  r.score = scores;
  r.yaw = {0.1f, 0.2f, 0.3f, 0.4f, 0.f};
  r.pitch = {1, 2, 3, 4, 0};
  r.labelling = {0, 1, 2, 3, 0};
  apply_consensus(db, r, plain);
  for (size_t i = 0; i < snaps.size(); ++i) {
    EXPECT_EQ(r.snapshot[i], snaps[o.order[i]]);
    EXPECT_EQ(r.labelling[i], static_cast<uint8_t>(o.order[i] == 4 ? 0 : o.order[i]));
  }
}

TEST(ConsensusTest, NearCopiesOfAResultShownGiveWayToOtherReadings) {
  const core::SnapshotDb& db = sample().snapshots;
  // A snapshot first, two near copies of it next, and a different pose last, a little
  // behind them: diversity moves the different pose up to second place.
  const int32_t b = 0;
  const std::vector<std::pair<double, int32_t>> by_distance = nearest_first(db, b);
  const int32_t near1 = by_distance[0].second, near2 = by_distance[1].second, odd = by_distance.back().second;
  ASSERT_LT(by_distance[1].first, 5.0);
  for (int32_t s : {b, near1, near2}) ASSERT_GT(pose_distance(db, odd, s), 10.0);
  const std::vector<int32_t> snaps = {b, near1, near2, odd, -1};
  const std::vector<float> scores = {0.990f, 0.9895f, 0.989f, 0.988f, 0.f};
  ConsensusOptions o;
  o.candidates = 0;  // diversity alone needs the consensus stage on
  EXPECT_EQ(consensus_order(db, snaps, scores, o).order, (std::vector<size_t>{0, 1, 2, 3, 4}));
  o = ConsensusOptions{};
  o.margin = 0;  // no consensus re-ranking: the first stays b
  const ConsensusOrder d = consensus_order(db, snaps, scores, o);
  EXPECT_EQ(d.order[0], 0u);
  EXPECT_EQ(d.order[1], 3u);  // the different pose, second
  EXPECT_EQ(d.order[4], 4u);  // padding untouched
  // Each entry keeps its own risk.
  const ConsensusOrder c = consensus_order(db, snaps, scores, [] {
    ConsensusOptions p;
    p.margin = 0;
    p.diversity = 0;
    return p;
  }());
  EXPECT_EQ(c.order, (std::vector<size_t>{0, 1, 2, 3, 4}));
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(d.risk[i], c.risk[d.order[i]]) << i;
  // A candidate far enough ahead keeps its place: the penalty is at most `diversity`.
  const std::vector<float> apart = {0.990f, 0.989f, 0.9885f, 0.95f, 0.f};
  EXPECT_EQ(consensus_order(db, snaps, apart, o).order[1], 1u);
}

TEST(ConsensusTest, TheErrorModelRecoversAKnownLawAndSaysHowWellItFits) {
  std::vector<CalibrationSample> samples;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> risk(2, 30), fit(0.9, 0.9999);
  for (int i = 0; i < 200; ++i) {
    CalibrationSample s;
    s.risk = risk(rng);
    s.best_score = fit(rng);
    s.error = std::exp(1.5 + 0.04 * s.risk + 0.2 * std::log(1 - s.best_score));
    samples.push_back(s);
  }
  const ErrorModel m = fit_error_model(samples);
  EXPECT_NEAR(m.c0, 1.5, 1e-6);
  EXPECT_NEAR(m.c_risk, 0.04, 1e-8);
  EXPECT_NEAR(m.c_fit, 0.2, 1e-7);
  EXPECT_EQ(m.queries, 200);
  EXPECT_DOUBLE_EQ(m.within_5, 1.0);
  EXPECT_NEAR(m.estimate(10, 0.99), std::exp(1.5 + 0.4 + 0.2 * std::log(0.01)), 1e-6);
  // Noise the model cannot explain shows in its own figures.
  std::normal_distribution<double> noise(0, 8);
  for (CalibrationSample& s : samples) s.error = std::max(0.5, s.error + noise(rng));
  EXPECT_LT(fit_error_model(samples).within_5, 0.8);
  samples.resize(19);
  EXPECT_THROW(fit_error_model(samples), std::invalid_argument);
}

TEST(ConsensusTest, AnErrorModelFileIsCheckedAgainstItsDatabase) {
  testing::TempDir dir;
  const std::string path = (dir / "db.s2m.calibration.json").string();
  EXPECT_EQ(calibration_path((dir / "db.s2m").string()), path);
  EXPECT_FALSE(read_error_model(path, 1).has_value());
  const uint64_t id = database_fingerprint(sample().snapshots);
  ErrorModel m;
  m.c0 = 2.5;
  m.c_risk = 0.03;
  m.c_fit = 0.1;
  m.queries = 400;
  m.within_5 = 0.7;
  m.median_abs = 3.2;
  m.database_id = id;
  m.fitted_on = "test";
  write_error_model(path, m);
  const std::optional<ErrorModel> back = read_error_model(path, id);
  ASSERT_TRUE(back.has_value());
  EXPECT_DOUBLE_EQ(back->c0, 2.5);
  EXPECT_DOUBLE_EQ(back->c_risk, 0.03);
  EXPECT_DOUBLE_EQ(back->c_fit, 0.1);
  EXPECT_EQ(back->queries, 400);
  EXPECT_EQ(back->fitted_on, "test");
  EXPECT_DOUBLE_EQ(back->temperature, kSpreadTemperature);
  auto message = [&](uint64_t with_id) {
    try {
      read_error_model(path, with_id);
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(id + 1).find("another database"), std::string::npos) << message(id + 1);
  // A file of format 1 read its risk under the temperature of its day.
  testing::write_text(path, "{\"format\": \"sketch2mocap error model 1\", \"database_id\": \"" + std::to_string(id) +
                                "\", \"c0\": 2, \"c_risk\": 0.03, \"c_fit\": 0.1, \"queries\": 400, \"within_5\": 0.7, "
                                "\"median_abs\": 3}");
  EXPECT_DOUBLE_EQ(read_error_model(path, id)->temperature, 0.004);
  testing::write_text(path, "{\"format\": \"sketch2mocap error model 2\", \"database_id\": \"" + std::to_string(id) +
                                "\", \"c0\": 2, \"c_risk\": 0.03, \"c_fit\": 0.1, \"queries\": 400, \"within_5\": 0.7, "
                                "\"median_abs\": 3}");
  EXPECT_NE(message(id).find("\"temperature\""), std::string::npos) << message(id);
  testing::write_text(path, "{\"format\": \"sketch2mocap error model 1\", \"database_id\": \"" + std::to_string(id) +
                                "\", \"c0\": \"x\"}");
  EXPECT_NE(message(id).find("\"c0\""), std::string::npos) << message(id);
  testing::write_text(path, "{\"format\": \"something else\"}");
  EXPECT_NE(message(id).find("format"), std::string::npos) << message(id);
  testing::write_text(path, "{ not json");
  EXPECT_NE(message(id).find(path), std::string::npos) << message(id);
}

TEST(ConsensusTest, TheSearcherReRanksOnePoseAndEstimatesItsError) {
  SearcherOptions o;
  o.backend = Backend::kCpu;
  o.max_results = 20;
  ErrorModel m;
  m.c0 = 2.0;
  m.c_risk = 0.02;
  m.c_fit = 0.1;
  o.error_model = m;
  const Collection s(sample(), "test", o);
  Query q;
  q.poses.push_back({});
  q.poses[0].skeleton = make_eval_query(sample().snapshots, 11, 5, 0.03, -1, 0.1).sketch;
  SearchRequest req;
  req.top = 5;
  const SearchResult r = s.search(q, req);
  ASSERT_EQ(r.poses[0].hits.size(), 5u);
  // The same as the matcher's first 16, re-ranked, cut to 5.
  MatchResults want =
      s.searcher(0).matcher().match(q.poses[0].skeleton, 16, s.searcher(0).match_options(SearchRequest{}));
  std::vector<double> risk, spread;
  apply_consensus(sample().snapshots, want, o.consensus, &risk, m.temperature, &spread);
  ASSERT_EQ(spread.size(), want.size());
  for (size_t i = 0; i < 5; ++i) {
    const SnapshotHit& h = r.poses[0].hits[i];
    EXPECT_EQ(h.snapshot, want.snapshot[i]);
    EXPECT_DOUBLE_EQ(h.risk_deg, risk[i]);
    // The estimate reads the risk under the model's own, flatter temperature.
    EXPECT_DOUBLE_EQ(h.error_estimate_deg, m.estimate(spread[i], h.score));
  }
  EXPECT_NE(spread[0], risk[0]);
}

TEST(ActionVarietyTest, PlacesAfterTheFirstGoToActionsNotYetShown) {
  // Labels best first; -1: unlabelled.
  const std::vector<int> labels = {0, 0, 0, 1, 0, 2, -1};
  EXPECT_EQ(vary_actions_order(labels, 4), (std::vector<size_t>{0, 3, 5, 1, 2, 4, 6}));
  // Only the first places are varied; the rest keep their order.
  EXPECT_EQ(vary_actions_order(labels, 2), (std::vector<size_t>{0, 3, 1, 2, 4, 5, 6}));
  // Off.
  EXPECT_EQ(vary_actions_order(labels, 0), (std::vector<size_t>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(vary_actions_order(labels, 1), (std::vector<size_t>{0, 1, 2, 3, 4, 5, 6}));
  // Unlabelled results are never sought, and an unlabelled first result shows no action.
  EXPECT_EQ(vary_actions_order({-1, -1, 0, -1}, 3), (std::vector<size_t>{0, 2, 1, 3}));
  // Every action already shown: the next in order.
  EXPECT_EQ(vary_actions_order({3, 3, 3}, 3), (std::vector<size_t>{0, 1, 2}));
  EXPECT_TRUE(vary_actions_order({}, 4).empty());
}

TEST(ActionVarietyTest, OnlyTheFirstPoolResultsAreSought) {
  std::vector<int> labels(40, 0);
  labels[35] = 1;  // past the first kVaryPool
  std::vector<size_t> same(40);
  std::iota(same.begin(), same.end(), size_t{0});
  EXPECT_EQ(vary_actions_order(labels, 4), same);
  labels[20] = 1;
  const std::vector<size_t> o = vary_actions_order(labels, 4);
  EXPECT_EQ(o[0], 0u);
  EXPECT_EQ(o[1], 20u);
  EXPECT_EQ(o[2], 1u);
}

TEST(ActionVarietyTest, TheSearcherShowsOtherActionsAndKeepsTheFirst) {
  const core::Database& db = sample();
  const std::vector<int> clip_label = clip_action_labels(db.motion);
  ASSERT_EQ(clip_label.size(), db.motion.clips.size());
  int labelled = 0;
  for (int l : clip_label) labelled += l >= 0;
  ASSERT_GE(labelled, 4) << "the sample's descriptions name their actions";
  SearcherOptions o;
  o.backend = Backend::kCpu;
  o.max_results = 32;
  const Collection s(db, "test", o);
  int varied = 0;
  for (int i = 0; i < 12; ++i) {
    Query q;
    q.poses.push_back({});
    q.poses[0].skeleton = make_eval_query(db.snapshots, 5, i, 0.03, -1, 0.1).sketch;
    SearchRequest plain;
    plain.top = 6;
    SearchRequest vary = plain;
    vary.vary_actions = 4;
    const SearchResult a = s.search(q, plain), b = s.search(q, vary);
    ASSERT_EQ(a.poses[0].hits.size(), b.poses[0].hits.size());
    EXPECT_EQ(a.poses[0].hits[0].snapshot, b.poses[0].hits[0].snapshot) << "query " << i << ": the first stays";
    // The varied first 4 hold as many distinct actions as the first 4 of the plain
    // order, or more, and as many as the clips allow.
    auto distinct = [&](const SearchResult& r) {
      std::vector<int> seen;
      for (size_t k = 0; k < 4 && k < r.poses[0].hits.size(); ++k) {
        const int l = clip_label[static_cast<size_t>(r.poses[0].hits[k].clip)];
        if (l >= 0 && std::find(seen.begin(), seen.end(), l) == seen.end()) seen.push_back(l);
      }
      return seen.size();
    };
    EXPECT_GE(distinct(b), distinct(a)) << "query " << i;
    EXPECT_GE(distinct(b), 3u) << "query " << i << ": the sample's 8 clips hold 6 actions";
    varied += distinct(b) > distinct(a);
    // The same hits with their own risk, in another order.
    SearchRequest all = plain;
    all.top = 32;
    const SearchResult c = s.search(q, all);
    for (const SnapshotHit& h : b.poses[0].hits) {
      const auto g = std::find_if(c.poses[0].hits.begin(), c.poses[0].hits.end(),
                                  [&](const SnapshotHit& x) { return x.snapshot == h.snapshot; });
      ASSERT_NE(g, c.poses[0].hits.end())
          << "query " << i << ": snapshot " << h.snapshot << " is not among the first 32";
      EXPECT_DOUBLE_EQ(g->risk_deg, h.risk_deg);
    }
  }
  EXPECT_GT(varied, 0) << "variety never changed the first 4";
}

}  // namespace
}  // namespace s2m::engine

namespace s2m::engine {
namespace {

std::string quoted(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

TEST(ConsensusCliTest, EvalCalibratesAndQueryShowsTheEstimateOrSaysWhatIsWrong) {
  testing::TempDir dir;
  const std::filesystem::path db = dir / "s.s2m", other = dir / "other.s2m";
  const std::string sample = quoted(testing::source_dir() / "data" / "sample");
  const std::string walk = quoted(testing::source_dir() / "data" / "sketches" / "walk.json");
  ASSERT_EQ(testing::run_app("index " + sample + " -o " + quoted(db) + " -q").exit_code, 0);
  // Without a model: no estimate.
  testing::CommandResult r = testing::run_app("query " + quoted(db) + " " + walk + " --backend cpu --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"error_estimate_deg\": null"), std::string::npos) << r.output;
  // Calibration needs leave-out queries.
  r = testing::run_app("eval " + quoted(db) + " --queries 20 --calibrate");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("--leave-out"), std::string::npos) << r.output;
  r = testing::run_app("eval " + quoted(db) +
                       " --leave-out each --input strokes --queries 40 --seed 1 --cost points --backend cpu --calibrate");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("error model written to"), std::string::npos) << r.output;
  r = testing::run_app("query " + quoted(db) + " " + walk + " --backend cpu");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("~error"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(" deg "), std::string::npos) << r.output;
  // `none` turns it off; a missing file given by name, or another database's, is an error naming the file.
  r = testing::run_app("query " + quoted(db) + " " + walk + " --backend cpu --json --calibration none");
  EXPECT_NE(r.output.find("\"error_estimate_deg\": null"), std::string::npos) << r.output;
  const std::filesystem::path missing = dir / "missing.json";
  r = testing::run_app("query " + quoted(db) + " " + walk + " --calibration " + quoted(missing));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find(missing.string()), std::string::npos) << r.output;
  // Another database: three of the sample's clips.
  const std::filesystem::path part = dir / "part";
  std::filesystem::create_directories(part);
  for (const char* f : {"sample.asf", "walk.amc", "run.amc", "kick.amc"})
    std::filesystem::copy_file(testing::source_dir() / "data" / "sample" / f, part / f);
  ASSERT_EQ(testing::run_app("index " + quoted(part) + " -o " + quoted(other) + " -q").exit_code, 0);
  r = testing::run_app("query " + quoted(other) + " " + walk + " --calibration " +
                       quoted(std::filesystem::path(db.string() + ".calibration.json")));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("another database"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace s2m::engine

namespace s2m::engine {
namespace {

// Every result shown carries an estimate (issue 26: those past the consensus candidates
// and those action variety moved up too), and variety's promotions say so.
TEST(ConsensusTest, EveryResultShownHasAnEstimateAndPromotionsAreMarked) {
  const core::Database& db = testing::sample_database();
  SearcherOptions o;
  o.backend = Backend::kCpu;
  o.max_results = 32;
  o.consensus.candidates = 4;  // the sample's 8 clips: half of them past the candidates
  ErrorModel m;
  m.c0 = 2.0, m.c_risk = 0.02, m.c_fit = 0.1;
  o.error_model = m;
  const Collection s(db, "test", o);
  int past_candidates = 0, promoted = 0;
  for (int i = 0; i < 8; ++i) {
    Query q;
    q.poses.push_back({});
    q.poses[0].skeleton = make_eval_query(db.snapshots, 9, i, 0.03, -1, 0.1).sketch;
    SearchRequest plain;
    plain.top = 32;
    SearchRequest vary = plain;
    vary.vary_actions = 4;
    const std::vector<SnapshotHit> a = s.search(q, plain).poses[0].hits, b = s.search(q, vary).poses[0].hits;
    // The candidates by score, as the search ranked them, and their weights at the model's temperature.
    int searched = 0;
    std::vector<TextWord> words;
    const MatchResults r = s.searcher(0).best_of_pose(q, plain, 32, {}, searched, words);
    std::vector<core::JointPositions> candidates;
    std::vector<double> w;
    for (size_t k = 0; k < 4 && k < r.size() && r.snapshot[k] >= 0; ++k) {
      candidates.push_back(db.snapshots.joints(static_cast<size_t>(r.snapshot[k])));
      w.push_back(std::exp((static_cast<double>(r.score[k]) - r.score[0]) / m.temperature));
    }
    for (const std::vector<SnapshotHit>* hits : {&a, &b})
      for (size_t k = 0; k < hits->size(); ++k) {
        const SnapshotHit& h = (*hits)[k];
        ASSERT_GE(h.spread_deg, 0) << "query " << i << " rank " << k + 1;
        EXPECT_DOUBLE_EQ(h.error_estimate_deg, m.estimate(h.spread_deg, h.score));
        if (h.risk_deg >= 0) continue;  // a candidate: consensus_test's other tests
        ++past_candidates;
        double sum = 0, wsum = 0;
        const core::JointPositions p = db.snapshots.joints(static_cast<size_t>(h.snapshot));
        for (size_t c = 0; c < candidates.size(); ++c) sum += w[c] * pose_distance(p, candidates[c]), wsum += w[c];
        EXPECT_NEAR(h.spread_deg, sum / wsum, 1e-9) << "query " << i << " rank " << k + 1;
      }
    for (const SnapshotHit& h : a) EXPECT_FALSE(h.promoted);
    // Promoted: further down without variety than with it.
    for (size_t k = 0; k < b.size(); ++k) {
      size_t before = a.size();
      for (size_t j = 0; j < a.size(); ++j)
        if (a[j].snapshot == b[k].snapshot) before = j;
      EXPECT_EQ(b[k].promoted, before > k) << "query " << i << " rank " << k + 1;
      promoted += b[k].promoted;
    }
  }
  EXPECT_GT(past_candidates, 0) << "no result past the candidates: the test shows nothing";
  EXPECT_GT(promoted, 0) << "variety promoted nothing: the test shows nothing";
}

}  // namespace
}  // namespace s2m::engine

namespace s2m::engine {
namespace {

TEST(ConsensusTest, RankCorrelationIsSpearmans) {
  EXPECT_DOUBLE_EQ(rank_correlation({1, 2, 3, 4}, {10, 20, 30, 40}), 1.0);
  EXPECT_DOUBLE_EQ(rank_correlation({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0);
  EXPECT_DOUBLE_EQ(rank_correlation({1, 2, 3, 4}, {1, 4, 9, 16000}), 1.0);  // ranks, not values
  // Ties share their mean rank: ranks (1.5, 1.5, 3, 4) against (1, 2, 3, 4).
  const double tied = rank_correlation({5, 5, 6, 7}, {1, 2, 3, 4});
  EXPECT_NEAR(tied, 4.5 / std::sqrt(4.5 * 5.0), 1e-12);
  EXPECT_TRUE(std::isnan(rank_correlation({1}, {2})));
  EXPECT_TRUE(std::isnan(rank_correlation({3, 3, 3}, {1, 2, 3})));
}

}  // namespace
}  // namespace s2m::engine
