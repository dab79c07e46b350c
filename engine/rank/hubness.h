#pragma once
// Hub suppression for pose matching. A "hub" is a snapshot whose projected figure fits
// many different drawings (a neutral stance seen from the side, a pose with the limbs
// close to the body): it lands near the top of every ranking and pushes the pose that
// was drawn down. Cross-domain similarity local scaling (CSLS, Conneau et al. 2018)
// corrects for it: a snapshot's score is compared with its typical similarity, the mean
// of its K best scores over a set of reference drawings,
//     adjusted(q, x) = score(q, x) - w * typical(x),
// with w = 1/2 the CSLS rule (2 cos - r_x - r_q, halved, r_q being the same for every
// snapshot of one query). The reference drawings are the database's own poses: random
// snapshots seen from random cameras (as eval draws them, without jitter), each
// compared with every snapshot of the other clips, so that a clip is not called a hub
// for matching itself.

#include <cstdint>
#include <vector>

#include "core/database.h"
#include "engine/match/matcher.h"

namespace s2m::engine {

struct HubnessOptions {
  int references = 256;  // reference drawings
  int neighbours = 16;   // K: the best scores averaged per snapshot
  uint64_t seed = 1;
};

// typical[snapshot]: the mean of its `neighbours` best scores over the references (0
// when fewer references reached it). References are drawn only from clips with
// excluded_clip[clip] == 0 (all when null), so that a left-out subject never shapes it.
std::vector<float> typical_similarity(const core::Database& db, const Matcher& matcher, const MatchOptions& options,
                                      const HubnessOptions& hub, const std::vector<uint8_t>* excluded_clip = nullptr);

// score[s] -= weight * typical[s] for every snapshot.
void suppress_hubs(ScoredSnapshots& scored, const std::vector<float>& typical, float weight);

}  // namespace s2m::engine
