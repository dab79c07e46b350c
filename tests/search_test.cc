// The one search (engine/search/search.h): what every front end relies on.

#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <set>

#include "engine/match/pose_math.h"
#include "engine/match/vulkan/vulkan_matcher.h"
#include "engine/rank/action_labels.h"
#include "engine/search/collection.h"
#include "eval/eval.h"
#include "indexer/collection.h"
#include "tests/test_util.h"

namespace s2m::engine {
namespace {

const core::Database& sample() { return testing::sample_database(); }

SearcherOptions cpu_options() {
  SearcherOptions o;
  o.backend = Backend::kCpu;
  o.max_results = 20;
  o.consensus.candidates = 0;  // the matcher's own order; consensus_test.cc tests the re-ranking
  return o;
}

// A query of one exact pose of the sample, seen from a known camera.
Query exact_query(int index) {
  Query q;
  q.poses.push_back({});
  q.poses[0].skeleton = make_eval_query(sample().snapshots, 11, index, 0.0, -1, 0.0).sketch;
  return q;
}

TEST(SearchTest, OnePoseIsTheMatchersOwnRankingWithProjections) {
  const Collection s(sample(), "test", cpu_options());
  const Query q = exact_query(3);
  SearchRequest req;
  req.top = 5;
  const SearchResult r = s.search(q, req);
  ASSERT_FALSE(r.combined);
  ASSERT_EQ(r.poses.size(), 1u);
  const MatchResults want =
      s.searcher(0).matcher().match(q.poses[0].skeleton, 5, s.searcher(0).match_options(SearchRequest{}));
  ASSERT_EQ(r.poses[0].hits.size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    const SnapshotHit& h = r.poses[0].hits[i];
    EXPECT_EQ(h.snapshot, want.snapshot[i]);
    EXPECT_EQ(h.score, want.score[i]);
    EXPECT_EQ(h.clip, sample().snapshots.clip[static_cast<size_t>(h.snapshot)]);
    EXPECT_GE(h.yaw, 0.0f);
    EXPECT_LT(h.yaw, static_cast<float>(2 * M_PI));
  }
  // An exact query's top match, fitted over the sketch, lies on the drawn joints.
  const SnapshotHit& top = r.poses[0].hits[0];
  ASSERT_GT(top.score, 0.999f);
  const Sketch2D& sk = q.poses[0].skeleton;
  float height = 0;
  for (int j = 0; j < core::kJoints; ++j) height = std::max(height, std::abs(sk.joints[j].y - sk.joints[0].y));
  for (int j = 0; j < core::kJoints; ++j) {
    const int k = relabel(j, top.labelling);
    if (!sk.present[k]) continue;
    EXPECT_LT(glm::distance(top.projection.overlay[j], sk.joints[k]), 0.05f * height) << core::kJointName[j];
  }
}

TEST(SearchTest, SeveralPosesAreScoredOnceAndEachListedAsOnItsOwn) {
  const Collection s(sample(), "test", cpu_options());
  Query q = exact_query(5);
  q.poses.push_back(exact_query(9).poses[0]);
  SearchRequest req;
  req.top = 4;
  const SearchResult r = s.search(q, req);
  ASSERT_TRUE(r.combined);
  ASSERT_EQ(r.poses.size(), 2u);
  for (size_t p = 0; p < 2; ++p) {
    const MatchResults want =
        s.searcher(0).matcher().match(q.poses[p].skeleton, 4, s.searcher(0).match_options(SearchRequest{}));
    ASSERT_EQ(r.poses[p].hits.size(), 4u);
    for (size_t i = 0; i < 4; ++i) EXPECT_EQ(r.poses[p].hits[i].snapshot, want.snapshot[i]) << "pose " << p;
  }
  ASSERT_EQ(r.clips.size(), 4u);
  for (size_t i = 1; i < r.clips.size(); ++i) EXPECT_GE(r.clips[i - 1].match.score, r.clips[i].match.score);
  for (const RankedClip& c : r.clips) EXPECT_EQ(c.projections.size(), 2u);
}

// A word also finds the clips whose action label it names (engine/rank/action_labels.h): the
// sample's punch is "guard, left jab, right cross", its squat a sit; and the answer says
// what each word left by description and by label.
TEST(SearchTest, TextAlsoFindsClipsByTheirActionLabel) {
  const Collection s(sample(), "test", cpu_options());
  const Query q = exact_query(2);
  SearchRequest req;
  req.top = 8;
  auto clips = [&](const SearchResult& r) {
    std::set<std::string> names;
    for (const SnapshotHit& h : r.poses[0].hits) names.insert(sample().motion.clips[static_cast<size_t>(h.clip)].name);
    return names;
  };
  req.text = "Punches";
  SearchResult r = s.search(q, req);
  EXPECT_EQ(clips(r), (std::set<std::string>{"punch"}));
  ASSERT_EQ(r.text_words.size(), 1u);
  EXPECT_EQ(r.text_words[0].word, "punches");
  EXPECT_EQ(r.text_words[0].described, 0);
  EXPECT_EQ(r.text_words[0].labelled, 1);
  req.text = "sitting";  // the sit and the squat, both labelled sit; neither says "sitting"
  r = s.search(q, req);
  EXPECT_EQ(clips(r), (std::set<std::string>{"sit", "squat"}));
  EXPECT_EQ(r.text_words[0].described, 0);
  EXPECT_EQ(r.text_words[0].labelled, 2);
  req.text = "jab";  // by description only
  r = s.search(q, req);
  EXPECT_EQ(clips(r), (std::set<std::string>{"punch"}));
  EXPECT_EQ(r.text_words[0].described, 1);
  EXPECT_EQ(r.text_words[0].labelled, 0);
  req.text = "kick right";  // every word, each by either
  r = s.search(q, req);
  EXPECT_EQ(clips(r), (std::set<std::string>{"kick"}));
  ASSERT_EQ(r.text_words.size(), 2u);
  EXPECT_EQ(r.text_words[1].word, "right");
  EXPECT_EQ(r.text_words[1].described, 3);  // kick, punch and wave say "right"
  for (const char* w : {"dance", "dancing", "dancer", "danced"}) EXPECT_TRUE(word_names_label(w, 0)) << w;
  for (const char* w : {"kicks", "kicking", "kicked"}) EXPECT_TRUE(word_names_label(w, 1)) << w;
  for (const char* w : {"runway", "situation", "walkthrough", "dancehall"}) {
    int label = -1;
    for (size_t l = 0; l < action_labels().size(); ++l)
      if (std::string(w).rfind(action_labels()[l], 0) == 0 ||
          std::string(w).rfind(action_labels()[l].substr(0, 4), 0) == 0)
        label = static_cast<int>(l);
    EXPECT_FALSE(word_names_label(w, label)) << w;
  }
  EXPECT_FALSE(word_names_label("kick-off", 1));
  EXPECT_FALSE(word_names_label("ki", 1));
  EXPECT_FALSE(word_names_label("kick", -1));
}

TEST(SearchTest, TextKeepsOnlyClipsWhoseDescriptionHasEveryWord) {
  const Collection s(sample(), "test", cpu_options());
  const Query q = exact_query(2);
  SearchRequest req;
  req.top = 8;
  req.text = "ARMS";  // walk ("arms swinging") and squat ("arms forward")
  const SearchResult r = s.search(q, req);
  EXPECT_EQ(r.clips_searched, 2);
  std::set<std::string> names;
  for (const SnapshotHit& h : r.poses[0].hits) names.insert(sample().motion.clips[static_cast<size_t>(h.clip)].name);
  EXPECT_EQ(names, (std::set<std::string>{"walk", "squat"}));
  req.text = "arms swinging";  // every word: walk only
  EXPECT_EQ(s.search(q, req).clips_searched, 1);
  req.text = "moonwalk";
  const SearchResult none = s.search(q, req);
  EXPECT_EQ(none.clips_searched, 0);
  EXPECT_TRUE(none.poses[0].hits.empty());
  // The combined ranking honours it too.
  Query two = q;
  two.poses.push_back(exact_query(4).poses[0]);
  req.text = "jump";
  const SearchResult c = s.search(two, req);
  ASSERT_EQ(c.clips.size(), 1u);
  EXPECT_EQ(sample().motion.clips[static_cast<size_t>(c.clips[0].match.clip)].name, "jump");
}

TEST(SearchTest, RefusesWhatItCannotAnswer) {
  const Collection s(sample(), "test", cpu_options());
  Query two = exact_query(1);
  two.poses.push_back(two.poses[0]);
  SearchRequest req;
  req.all_snapshots = true;
  EXPECT_THROW(s.search(two, req), core::InputError);  // SearchRequest::check
  req.all_snapshots = false;
  req.top = 21;  // past max_results
  EXPECT_THROW(s.search(two, req), std::invalid_argument);
}

TEST(SearchTest, AutoFallsBackToTheCpuPastTheGpuResultLimit) {
  SearcherOptions o;
  o.backend = Backend::kAuto;
  o.max_results = kVulkanMaxResults + 1;
  std::string note;
  const Collection s(sample(), "test", o, [&](const std::string& n) { note = n; });
  EXPECT_EQ(s.searcher(0).matcher().name().rfind("cpu", 0), 0u) << s.searcher(0).matcher().name();
  EXPECT_NE(note.find("at most 1024 results"), std::string::npos) << note;
  o.backend = Backend::kVulkan;
  EXPECT_THROW(Searcher(sample(), o), std::runtime_error);
}

// `auto` takes a GPU, but not a Vulkan implementation on the processor (lavapipe, as on
// CI), where the CPU backend is far faster; it says which it took and why.
TEST(SearchTest, AutoPrefersTheCpuBackendToAVulkanDeviceOnTheProcessor) {
  VulkanDevice device;
  try {
    device = vulkan_device();
  } catch (const std::exception& e) {
    GTEST_SKIP() << "no usable Vulkan device: " << e.what();
  }
  SearcherOptions o;
  o.backend = Backend::kAuto;
  std::string note;
  const Collection s(sample(), "test", o, [&](const std::string& n) { note = n; });
  if (device.cpu) {
    EXPECT_EQ(s.searcher(0).matcher().name().rfind("cpu", 0), 0u) << s.searcher(0).matcher().name();
    EXPECT_NE(note.find(device.name + " runs on the processor"), std::string::npos) << note;
    EXPECT_NE(note.find("--backend vulkan"), std::string::npos) << note;
  } else {
    EXPECT_EQ(s.searcher(0).matcher().name().find("cpu"), std::string::npos) << s.searcher(0).matcher().name();
    EXPECT_TRUE(note.empty()) << note;
  }
  // Asked for by name, the same device is used.
  o.backend = Backend::kVulkan;
  const Collection v(sample(), "test", o);
  EXPECT_NE(v.searcher(0).matcher().name().find(device.name), std::string::npos) << v.searcher(0).matcher().name();
}

TEST(SearchTest, CoverageSaysHowMuchOfTheFigureWasDrawn) {
  Sketch2D spine;
  for (int j : {core::kPelvis, core::kLowerSpine, core::kUpperSpine, core::kCollar}) spine.present[j] = true;
  const Coverage c = coverage(spine);
  EXPECT_EQ(c.drawn, 4);
  EXPECT_EQ(c.compared, 19);
  EXPECT_EQ(c.parts, std::vector<std::string>{"spine"});
  spine.present[core::kRightHand] = true;
  spine.present[core::kRightHandDummy] = true;  // never compared
  const Coverage d = coverage(spine);
  EXPECT_EQ(d.drawn, 5);
  EXPECT_EQ(d.parts, (std::vector<std::string>{"spine", "right_arm"}));
  const Coverage full = coverage(exact_query(0).poses[0].skeleton);
  EXPECT_EQ(full.drawn, full.compared);
  EXPECT_DOUBLE_EQ(full.share(), 1.0);
}

}  // namespace
}  // namespace s2m::engine
