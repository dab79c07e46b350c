#include "eval/eval_protocol.h"

#include <set>

#include <algorithm>
#include <cmath>
#include <optional>
#include <regex>
#include <stdexcept>

#include "engine/rank/action_labels.h"

namespace s2m::engine {

const char* to_string(EvalInput i) {
  return i == EvalInput::kStrokes ? "strokes" : i == EvalInput::kImage ? "image" : "joints";
}
const char* to_string(EvalPoses p) { return p == EvalPoses::kCharacteristic ? "characteristic" : "random"; }

ClipSubjects clip_subjects(const core::MotionDb& motion, const std::string& regex) {
  std::optional<std::regex> re;
  if (!regex.empty()) {
    try {
      re.emplace(regex);
    } catch (const std::regex_error& e) {
      throw std::invalid_argument("subject pattern \"" + regex + "\" is not a regular expression: " + e.what());
    }
    if (re->mark_count() < 1)
      throw std::invalid_argument("subject pattern \"" + regex +
                                  "\" has no capture group: the subject is the first group, e.g. ^([0-9]+)_");
  }
  std::vector<std::string> of(motion.clips.size());
  for (size_t c = 0; c < motion.clips.size(); ++c) {
    const std::string& name = motion.clips[c].name;
    if (!re) {
      of[c] = name.substr(0, name.find('_'));
      continue;
    }
    std::smatch m;
    if (!std::regex_search(name, m, *re) || !m[1].matched || m[1].length() == 0)
      throw std::invalid_argument("clip " + name + " does not match the subject pattern \"" + regex +
                                  "\" (its first capture group names the subject)");
    of[c] = m[1].str();
  }
  ClipSubjects s;
  s.names = of;
  std::sort(s.names.begin(), s.names.end());
  s.names.erase(std::unique(s.names.begin(), s.names.end()), s.names.end());
  for (const std::string& x : of)
    s.of_clip.push_back(static_cast<int32_t>(std::lower_bound(s.names.begin(), s.names.end(), x) - s.names.begin()));
  return s;
}

uint64_t eval_seed(uint64_t seed, uint64_t index, uint64_t stream) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + index * 0xD1B54A32D192ED03ull + stream * 0x8CB92BA72F3D8DD7ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

namespace {

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& x : v) out += (out.empty() ? "" : ", ") + x;
  return out;
}

}  // namespace

EvalProtocol::EvalProtocol(const core::Database& db, const EvalOptions& o) : db_(db), o_(o) {
  const core::MotionDb& m = db.motion;
  label_ = clip_action_labels(m);
  {
    const ClipSubjects who = clip_subjects(m, o.leave_out.active() ? o.subject_regex : std::string());
    std::vector<std::set<int32_t>> by_label(action_labels().size());
    for (size_t c = 0; c < m.clips.size(); ++c)
      if (label_[c] >= 0) by_label[static_cast<size_t>(label_[c])].insert(who.of_clip[c]);
    for (const auto& s : by_label) label_subjects_.push_back(static_cast<int>(s.size()));
  }
  std::vector<uint8_t> queried(m.clips.size(), 1);
  if (o.leave_out.active()) {
    subjects_ = clip_subjects(m, o.subject_regex);
    if (subjects_.names.size() < 2)
      throw std::invalid_argument("leaving subjects out needs at least two subjects; the database has " +
                                  join(subjects_.names));
    if (o.leave_out.each) {
      for (size_t s = 0; s < subjects_.names.size(); ++s) {
        std::vector<uint8_t> mask(m.clips.size(), 0);
        for (size_t c = 0; c < m.clips.size(); ++c) mask[c] = subjects_.of_clip[c] == static_cast<int32_t>(s);
        masks_.push_back(std::move(mask));
      }
    } else {
      std::vector<uint8_t> mask(m.clips.size(), 0);
      for (const std::string& name : o.leave_out.subjects) {
        const auto it = std::lower_bound(subjects_.names.begin(), subjects_.names.end(), name);
        if (it == subjects_.names.end() || *it != name)
          throw std::invalid_argument("leave out subject \"" + name + "\": no clip of the database has it; its " +
                                      std::to_string(subjects_.names.size()) + " subjects are " +
                                      join(subjects_.names));
        for (size_t c = 0; c < m.clips.size(); ++c)
          mask[c] |= subjects_.of_clip[c] == static_cast<int32_t>(it - subjects_.names.begin());
      }
      if (std::find(mask.begin(), mask.end(), 0) == mask.end())
        throw std::invalid_argument("every subject is left out: nothing would be searched");
      queried = mask;
      masks_.push_back(std::move(mask));
    }
  }
  int64_t frames = 0;
  for (size_t c = 0; c < m.clips.size(); ++c) {
    if (!queried[c]) continue;
    clips_.push_back(static_cast<int32_t>(c));
    frame_end_.push_back(frames += m.clips[c].frame_count);
    if (label_[c] >= 0) labelled_.push_back(static_cast<int32_t>(c));
  }
  // Per mask (none when nothing is left out), the share of searched clips per label.
  const size_t n_masks = std::max<size_t>(masks_.size(), 1);
  for (size_t k = 0; k < n_masks; ++k) {
    std::vector<double> share(action_labels().size(), 0.0);
    int searched = 0;
    for (size_t c = 0; c < m.clips.size(); ++c) {
      if (!masks_.empty() && masks_[k][c]) continue;
      ++searched;
      if (label_[c] >= 0) share[static_cast<size_t>(label_[c])] += 1;
    }
    for (double& x : share) x /= std::max(searched, 1);
    chance_.push_back(std::move(share));
  }
}

void EvalProtocol::prepare_characteristic() {
  if (labelled_.empty())
    throw std::invalid_argument(
        "characteristic poses need clips with an action label among those queried, and no queried clip's "
        "description matches a label rule (" +
        join(action_labels()) + ")");
  if (!peaks_.empty()) return;
  peaks_.resize(db_.motion.clips.size());
  for (int32_t c : labelled_) peaks_[static_cast<size_t>(c)] = characteristic_frames(db_.motion, c, label_[c]);
}

TestPose EvalProtocol::pose(EvalPoses kind, int index) const {
  TestPose t;
  if (kind == EvalPoses::kRandom && !leave_out()) {
    // The method's test: the snapshot, camera and order of draws of make_eval_query.
    const EvalQuery q = make_eval_query(db_.snapshots, o_.seed, index, 0, -1, 0);
    t.snapshot = q.snapshot;
    t.clip = db_.snapshots.clip[static_cast<size_t>(q.snapshot)];
    t.frame = db_.snapshots.frame[static_cast<size_t>(q.snapshot)];
    t.yaw = q.yaw;
    t.pitch = q.pitch;
    t.pose = db_.snapshots.joints(q.snapshot);
    return t;
  }
  std::mt19937_64 rng(eval_seed(o_.seed, static_cast<uint64_t>(index), 1 + static_cast<uint64_t>(kind)));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (kind == EvalPoses::kRandom) {
    // A frame drawn evenly from every frame of the queried clips.
    const int64_t f = std::min<int64_t>(static_cast<int64_t>(u(rng) * frame_end_.back()), frame_end_.back() - 1);
    const size_t k =
        static_cast<size_t>(std::upper_bound(frame_end_.begin(), frame_end_.end(), f) - frame_end_.begin());
    t.clip = clips_[k];
    t.frame = static_cast<int32_t>(f - (frame_end_[k] - db_.motion.clips[static_cast<size_t>(t.clip)].frame_count));
  } else {
    // A labelled clip drawn evenly, then one of its characteristic frames (any frame for a dance).
    t.clip = labelled_[std::min(static_cast<size_t>(u(rng) * labelled_.size()), labelled_.size() - 1)];
    const std::vector<int32_t>& peaks = peaks_[static_cast<size_t>(t.clip)];
    const int32_t n =
        peaks.empty() ? db_.motion.clips[static_cast<size_t>(t.clip)].frame_count : static_cast<int32_t>(peaks.size());
    const int32_t i = std::min(static_cast<int32_t>(u(rng) * n), n - 1);
    t.frame = peaks.empty() ? i : peaks[static_cast<size_t>(i)];
  }
  t.yaw = static_cast<float>(u(rng) * 2 * M_PI);
  t.pitch = static_cast<float>(u(rng) * M_PI / 4);
  const core::JointPositions world = db_.motion.frame_joints(t.clip, t.frame);
  for (int j = 0; j < core::kJoints; ++j) t.pose[j] = world[j] - world[core::kPelvis];
  if (leave_out()) {
    t.mask = o_.leave_out.each ? subjects_.of_clip[static_cast<size_t>(t.clip)] : 0;
    t.excluded = &masks_[static_cast<size_t>(t.mask)];
  }
  return t;
}

}  // namespace s2m::engine
