#pragma once
// Inside the accuracy test (eval/eval.h): which poses a run queries, and what is
// searched for each. evaluate() (eval_measure.cc) is its only user.
//
// In-database random poses are make_eval_query's snapshots and cameras, so that test
// stays the method's. Otherwise a query's pose is a frame (forward kinematics of the
// motion database): random poses draw a frame evenly from every frame of the queried
// clips (all clips, or the left-out subjects' clips); characteristic poses draw a
// labelled queried clip evenly, then one of its characteristic frames
// (engine/rank/action_labels.h; any frame for a dance). Cameras: yaw 0-360, pitch 0-45
// degrees. Under leave-out the query's mask is its own subject's clips (each) or every
// listed subject's.

#include <cstdint>
#include <string>
#include <vector>

#include "core/database.h"
#include "eval/eval.h"

namespace s2m::engine {

// A seed of its own for each (run seed, query, stream): splitmix64 of the three.
uint64_t eval_seed(uint64_t seed, uint64_t index, uint64_t stream);

// A pose to draw: the truth a query is measured against.
struct TestPose {
  int32_t clip = -1, frame = 0;
  int32_t snapshot = -1;  // in-database random poses: the snapshot drawn (make_eval_query)
  float yaw = 0, pitch = 0;
  core::JointPositions pose{};                     // pelvis at the origin
  const std::vector<uint8_t>* excluded = nullptr;  // clips not searched; null: none
  int mask = 0;                                    // which mask: for EvalProtocol::chance
};

// What a run searches and draws its queries from.
class EvalProtocol {
 public:
  // Throws std::invalid_argument for leave-out options the database cannot serve.
  EvalProtocol(const core::Database& db, const EvalOptions& options);

  // Characteristic poses need labelled clips among those queried: throws
  // std::invalid_argument when there is none; finds their frames once.
  void prepare_characteristic();

  bool leave_out() const { return !masks_.empty(); }
  // The clip's action label (index into action_labels()), -1: unlabelled.
  int label(int32_t clip) const { return label_[static_cast<size_t>(clip)]; }
  const std::vector<int>& labels() const { return label_; }  // [clip], as label()
  // How many subjects have a clip with `label` (by the run's subject naming, CMU's by
  // default): under leave-one-subject-out, an action one subject holds cannot be found.
  int label_subjects(int label) const { return label_subjects_[static_cast<size_t>(label)]; }
  // The share of the clips searched under mask `mask` (TestPose::mask) that have `label`.
  double chance(int mask, int label) const { return chance_[static_cast<size_t>(mask)][static_cast<size_t>(label)]; }

  // Query `index` of the pose kind: the same for every noise level and cost.
  TestPose pose(EvalPoses kind, int index) const;

 private:
  const core::Database& db_;
  const EvalOptions& o_;
  ClipSubjects subjects_;
  std::vector<int> label_;                   // [clip]: index into action_labels(), -1: unlabelled
  std::vector<int> label_subjects_;          // [label]: subjects with a clip of it
  std::vector<std::vector<uint8_t>> masks_;  // excluded clips: one per subject (each), or the one list
  std::vector<int32_t> clips_, labelled_;    // queried clips, and those of them with a label
  std::vector<int64_t> frame_end_;           // [queried clip]: frames of clips_[0..k]
  std::vector<std::vector<double>> chance_;  // [mask][label]
  std::vector<std::vector<int32_t>> peaks_;  // [clip]: characteristic frames
};

}  // namespace s2m::engine
