// The scale corpus (indexer/augment.h) and the ANN candidate stage (engine/match/ann.h): the
// augmented copies are what they say, the candidates find the exhaustive top 10, and
// an index that belongs to other snapshots is refused.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <set>

#include "engine/match/ann.h"
#include "engine/match/cpu/cpu_matcher.h"
#include "engine/search/search.h"
#include "eval/eval.h"
#include "indexer/augment.h"
#include "tests/test_util.h"

namespace s2m {
namespace {

using testing::TempDir;

// The sample (8 clips) copied 6 times: 48 clips, enough that the top 10 is a choice.
const core::Database& augmented_sample() {
  static const core::Database db = [] {
    indexer::AugmentOptions o;
    o.factor = 6;
    return indexer::augment(testing::sample_database(), o, "sample").database;
  }();
  return db;
}

TEST(AugmentTest, CopiesAreMirroredTimeWarpedAndRetargeted) {
  const core::Database& base = testing::sample_database();
  indexer::AugmentOptions o;
  o.factor = 3;
  o.noise_degrees = 0;  // exact copies, so the transformations can be checked
  const indexer::AugmentResult r = indexer::augment(base, o, "sample");
  const core::Database& db = r.database;
  const size_t n = base.motion.clips.size();
  ASSERT_EQ(db.motion.clips.size(), 3 * n);
  core::validate(db, "augmented");
  for (size_t c = 0; c < n; ++c) {
    // Copy 0 is the clip itself, snapshots and all.
    const core::ClipInfo& orig = base.motion.clips[c];
    const core::ClipInfo& same = db.motion.clips[c];
    EXPECT_EQ(same.name, orig.name);
    ASSERT_EQ(same.snapshot_count, orig.snapshot_count);
    for (int k = 0; k < orig.snapshot_count * core::kStoredPerSnapshot; ++k)
      ASSERT_EQ(db.snapshots.positions[same.first_snapshot * core::kStoredPerSnapshot + k],
                base.snapshots.positions[orig.first_snapshot * core::kStoredPerSnapshot + k]);
    // Copy 1 is mirrored at speed 1 on its own bones: each frame's joints are the
    // original's reflected in x with left and right exchanged.
    const core::ClipInfo& mir = db.motion.clips[n + c];
    EXPECT_EQ(mir.name, orig.name + "~1");
    EXPECT_NE(mir.description.find("mirrored"), std::string::npos) << mir.description;
    ASSERT_EQ(mir.frame_count, orig.frame_count);
    for (int f = 0; f < orig.frame_count; f += 7) {
      const core::JointPositions a = base.motion.frame_joints(static_cast<int32_t>(c), f);
      const core::JointPositions b = db.motion.frame_joints(static_cast<int32_t>(n + c), f);
      for (int j = 0; j < core::kJoints; ++j) {
        const glm::vec3 want = a[core::kMirror[j]] * glm::vec3(-1, 1, 1);
        EXPECT_NEAR(glm::distance(b[j], want), 0.0f, 1e-4f) << orig.name << " frame " << f << " joint " << j;
      }
    }
    // Copy 2 plays at 0.8 times the speed on another subject's bones.
    const indexer::Variant v = indexer::augment_variant(base.motion, static_cast<int>(c), 2, o);
    const core::ClipInfo& slow = db.motion.clips[2 * n + c];
    EXPECT_DOUBLE_EQ(v.speed, 0.8);
    ASSERT_GE(v.bones_of, 0);
    EXPECT_NE(base.motion.clips[static_cast<size_t>(v.bones_of)].name, orig.name);
    EXPECT_EQ(slow.frame_count, static_cast<int>(std::lround((orig.frame_count - 1) / 0.8)) + 1);
    for (int j = 0; j < core::kJoints; ++j)
      EXPECT_EQ(db.motion.rest_offsets[(2 * n + c) * core::kJoints + j],
                base.motion.rest_offsets[static_cast<size_t>(v.bones_of) * core::kJoints + j]);
  }
  EXPECT_GT(db.snapshots.size(), 2 * base.snapshots.size());
}

TEST(AugmentTest, RejectsBadOptions) {
  indexer::AugmentOptions o;
  o.factor = 0;
  try {
    indexer::augment(testing::sample_database(), o, "x.db");
    FAIL() << "factor 0 accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.db: --factor must be at least 1"), std::string::npos) << e.what();
  }
  o.factor = 2;
  o.noise_degrees = -1;
  EXPECT_THROW(indexer::augment(testing::sample_database(), o, "x.db"), core::InputError);
}

// The clips of a result list.
std::set<int32_t> clips_of(const core::SnapshotDb& db, const engine::MatchResults& r) {
  std::set<int32_t> out;
  for (size_t i = 0; i < r.size(); ++i)
    if (r.snapshot[i] >= 0) out.insert(db.clip[static_cast<size_t>(r.snapshot[i])]);
  return out;
}

engine::AnnParams small_params() {
  engine::AnnParams p;
  p.yaws = 8, p.pitches = 2;
  return p;
}

TEST(AnnTest, CandidatesHoldTheExhaustiveTopTenAndKeepTheirExactScores) {
  const core::Database& db = augmented_sample();
  const size_t clips = db.motion.clips.size();
  auto index = std::make_shared<const engine::AnnIndex>(engine::AnnIndex::build(db.snapshots, small_params()));
  engine::AnnSearch search;
  search.neighbours = 300;  // per labelling: a small share of the database, so the test is a test
  search.checks = 1200;
  const auto exhaustive = engine::make_cpu_matcher(db.snapshots, clips);
  const auto ann = engine::make_ann_matcher(db.snapshots, clips, index, search, engine::make_cpu_matcher(db.snapshots, clips));
  const uint64_t seed = 7;
  const int queries = 30;
  std::printf("ANN recall on the sample x 6 (%zu snapshots, %zu clips), seed %llu\n", db.snapshots.size(), clips,
              static_cast<unsigned long long>(seed));
  engine::MatchOptions mo;
  double recall = 0;
  size_t candidates = 0;
  for (int q = 0; q < queries; ++q) {
    const engine::EvalQuery eq = engine::make_eval_query(db.snapshots, seed, q, 0.02, -1, 0);
    candidates += index->candidates(eq.sketch, search).size();
    const engine::MatchResults want = exhaustive->match(eq.sketch, 10, mo);
    const engine::MatchResults got = ann->match(eq.sketch, 10, mo);
    const std::set<int32_t> a = clips_of(db.snapshots, want), b = clips_of(db.snapshots, got);
    int found = 0;
    for (int32_t c : a) found += b.count(c) ? 1 : 0;
    recall += static_cast<double>(found) / a.size();
    // Every score is the exhaustive search's own score of that snapshot.
    const engine::ScoredSnapshots all = exhaustive->score_all(eq.sketch, mo);
    for (size_t i = 0; i < got.size() && got.snapshot[i] >= 0; ++i)
      EXPECT_NEAR(got.score[i], all.score[static_cast<size_t>(got.snapshot[i])], 1e-6f) << "query " << q;
    // A subset rescored exactly never beats the exhaustive best.
    EXPECT_LE(got.score[0], want.score[0]) << "query " << q;
  }
  recall /= queries;
  const double share = static_cast<double>(candidates) / queries / db.snapshots.size();
  std::printf("recall of the exhaustive top 10 clips %.3f, candidates %.1f%% of the snapshots\n", recall, 100 * share);
  EXPECT_LT(share, 0.3);
  EXPECT_GE(recall, 0.8);  // measured 0.867 at seed 7 (docs/speed-and-scale.md)
}

TEST(AnnTest, PartialSketchFallsBackToTheExhaustiveSearch) {
  const core::Database& db = augmented_sample();
  const size_t clips = db.motion.clips.size();
  auto index = std::make_shared<const engine::AnnIndex>(engine::AnnIndex::build(db.snapshots, small_params()));
  engine::EvalQuery eq = engine::make_eval_query(db.snapshots, 3, 0, 0.02, -1, 0);
  eq.sketch.present[core::kLeftHand] = false;
  std::string why;
  EXPECT_TRUE(index->candidates(eq.sketch, {}, &why).empty());
  EXPECT_NE(why.find("left_hand was not drawn"), std::string::npos) << why;
  const auto exhaustive = engine::make_cpu_matcher(db.snapshots, clips);
  const auto ann = engine::make_ann_matcher(db.snapshots, clips, index, {}, engine::make_cpu_matcher(db.snapshots, clips));
  const engine::MatchResults a = exhaustive->match(eq.sketch, 10, {}), b = ann->match(eq.sketch, 10, {});
  EXPECT_EQ(a.snapshot, b.snapshot);
}

// Expects load() to throw an InputError whose message holds `what`.
void expect_refused(const std::filesystem::path& file, const core::SnapshotDb& db, const std::string& what) {
  try {
    engine::AnnIndex::load(file, db);
    FAIL() << "accepted; expected: " << what;
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
}

TEST(AnnTest, SavedIndexLoadsAndAStaleOrForeignOneIsRefused) {
  const core::Database& db = testing::sample_database();
  TempDir dir;
  const std::filesystem::path file = dir / "sample.s2m.ann";
  const engine::AnnIndex built = engine::AnnIndex::build(db.snapshots, small_params());
  built.save(file);
  const engine::AnnIndex loaded = engine::AnnIndex::load(file, db.snapshots);
  const engine::EvalQuery eq = engine::make_eval_query(db.snapshots, 5, 1, 0.02, -1, 0);
  EXPECT_EQ(built.candidates(eq.sketch, {}), loaded.candidates(eq.sketch, {}));

  // Stale: one coordinate of one snapshot changed since.
  core::SnapshotDb changed = db.snapshots;
  changed.positions[100] += 80;  // 1 cm
  expect_refused(file, changed, "built for other snapshots");
  // Foreign: another database, of another size.
  expect_refused(file, augmented_sample().snapshots, "built for a database of");
  // Missing, not an index, truncated, corrupted.
  expect_refused(dir / "none.ann", db.snapshots, "cannot open");
  testing::write_text(dir / "text.ann", std::string(200, 'x'));
  expect_refused(dir / "text.ann", db.snapshots, "not an ANN index");
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  testing::write_text(dir / "short.ann", bytes.substr(0, bytes.size() - 10));
  expect_refused(dir / "short.ann", db.snapshots, "truncated");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x20;
  testing::write_text(dir / "flipped.ann", flipped);
  expect_refused(dir / "flipped.ann", db.snapshots, "corrupted");
  std::string version = bytes;
  version[8] = 9;
  testing::write_text(dir / "version.ann", version);
  expect_refused(dir / "version.ann", db.snapshots, "format version 9");
}

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

TEST(AnnTest, QueryWithAnnEndToEnd) {
  TempDir dir;
  const std::filesystem::path db = dir / "sample.s2m";
  const testing::CommandResult index =
      testing::run_app("index " + q(testing::source_dir() / "data" / "sample") + " -o " + q(db) + " -q --ann --ann-yaws 6 --ann-pitches 1");
  ASSERT_EQ(index.exit_code, 0) << index.output;
  EXPECT_NE(index.output.find("built the ANN index"), std::string::npos) << index.output;
  ASSERT_TRUE(std::filesystem::exists(dir / "sample.s2m.ann"));
  const std::string sketch = q(testing::source_dir() / "data" / "sketches" / "wave.json");
  const testing::CommandResult exact = testing::run_app("query " + q(db) + " " + sketch + " --backend cpu --json -k 3");
  const testing::CommandResult ann = testing::run_app("query " + q(db) + " " + sketch + " --backend cpu --json -k 3 --ann");
  ASSERT_EQ(ann.exit_code, 0) << ann.output;
  EXPECT_NE(ann.output.find("\"clip\": \"wave\""), std::string::npos) << ann.output;
  // The sample is small enough that the candidates hold its whole top 3, exactly scored.
  const nlohmann::json a = nlohmann::json::parse(exact.output)["poses"][0]["results"];
  const nlohmann::json b = nlohmann::json::parse(ann.output)["poses"][0]["results"];
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a[i]["snapshot"], b[i]["snapshot"]) << i;
    EXPECT_EQ(a[i]["score"], b[i]["score"]) << i;
  }

  // augment --ann writes its own index; one database's index is refused for another.
  const std::filesystem::path big = dir / "big.s2m";
  const testing::CommandResult aug = testing::run_app("augment " + q(db) + " --factor 2 -o " + q(big) + " --ann --ann-yaws 4 --ann-pitches 1");
  ASSERT_EQ(aug.exit_code, 0) << aug.output;
  const testing::CommandResult foreign =
      testing::run_app("query " + q(big) + " " + sketch + " --backend cpu --ann-index " + q(dir / "sample.s2m.ann"));
  EXPECT_EQ(foreign.exit_code, 1) << foreign.output;
  EXPECT_NE(foreign.output.find("sample.s2m.ann: the ANN index was built for a database of"), std::string::npos)
      << foreign.output;
  const testing::CommandResult none = testing::run_app("eval " + q(dir / "none.s2m") + " --ann --queries 5");
  EXPECT_EQ(none.exit_code, 1) << none.output;
  const testing::CommandResult ev = testing::run_app("eval " + q(big) + " --ann --backend cpu --queries 10 --jitter 0.02");
  EXPECT_EQ(ev.exit_code, 0) << ev.output;
}

}  // namespace
}  // namespace s2m
