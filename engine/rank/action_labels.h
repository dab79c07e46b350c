#pragma once
// Action labels of clips, read from their descriptions, and each action's
// characteristic frames: what `eval` measures action retrieval with.
//
// Rules (first match wins; case-insensitive; a keyword matches at the start of a word,
// so "walk" matches "walking" and "sidewalk" does not):
//
//   label  keywords
//   dance  danc salsa lambada charleston macarena ballet pirouette
//   kick   kick mawashigeri yokogeri maegeri                (karate kicks by name)
//   punch  punch box jab oiduki oizuki                      (boxing; karate lunge punch)
//   jump   jump hop leap
//   run    run jog sprint
//   walk   walk
//   sit    sit squat                                        (sit/squat)
//   golf   golf swing
//   throw  throw pitch toss
//
// Dance comes first because dance descriptions list steps ("small jetes, pirouette",
// "dancing bear"); walk before golf so "walk forward, arms swinging" is a walk. A clip
// whose description matches no rule (or is empty) is unlabelled and left out of the
// action measures.
//
// Characteristic frames (world joint positions by forward kinematics, y up; "horizontal"
// is the xz plane): a per-frame measure m, and the frames that hold the largest m
// within kPeakWindow seconds either side and reach at least kPeakShare of the way from
// the clip's least m to its largest (so every kick of a kicking clip, every stride of a
// walk):
//   kick   the higher foot's height above the lower foot
//   jump   the pelvis's height
//   punch  the largest horizontal distance of a hand from the collar
//   throw  the same as punch (the release)
//   walk   horizontal distance between the feet (the widest stride)
//   run    the same as walk
//   sit    minus the pelvis's height above the lower foot (the lowest pelvis)
//   golf   the higher hand's height above the collar (top of the swing)
//   dance  none: a random frame stands for a dance

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/database.h"

namespace s2m::engine {

inline constexpr double kPeakWindow = 0.5;  // seconds
inline constexpr double kPeakShare = 0.8;

// The labels in rule order.
const std::vector<std::string>& action_labels();

// Index into action_labels() of the first rule that matches `description`, or -1.
int action_label(std::string_view description);

// action_label of every clip's description, [clip].
std::vector<int> clip_action_labels(const core::MotionDb& motion);

// The characteristic frames of clip `clip` for label `label` (an index into
// action_labels()), ascending; empty for a label without a measure (dance).
std::vector<int32_t> characteristic_frames(const core::MotionDb& motion, int32_t clip, int label);

}  // namespace s2m::engine
