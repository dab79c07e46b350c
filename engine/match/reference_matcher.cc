#include "engine/match/reference_matcher.h"

#include "engine/match/pose_math.h"
#include "engine/match/scored.h"

namespace s2m::engine {

namespace {

class ReferenceMatcher final : public Matcher {
 public:
  ReferenceMatcher(const core::SnapshotDb& db, size_t clip_count) : db_(db), clip_count_(clip_count) {}

  MatchResults match(const Sketch2D& sketch, int k, const MatchOptions& options) const override {
    return select_top_k(score_all(sketch, options), db_, clip_count_, k, options.per_clip, options.excluded_clips);
  }

  ScoredSnapshots score_all(const Sketch2D& sketch, const MatchOptions& options) const override {
    const PreparedSketch prepared = prepare_sketch(sketch, options.cost);
    const CameraSearch& search = options.search;
    ScoredSnapshots out;
    out.resize(db_.size());
    std::array<glm::vec2, core::kJoints> screen;
    std::array<glm::vec2, kBones> bones;
    for (size_t s = 0; s < db_.size(); ++s) {
      const core::SnapshotPose pose = db_.pose(s);
      const float* p = pose.data();
      float best = -INFINITY, best_yaw = 0, best_pitch = 0;
      int best_combo = 0;
      for (int labelling = 0; labelling < 4; ++labelling) {
        float c_best = -INFINITY, c_yaw = 0, c_pitch = 0;
        for (int it = 0; it < search.iterations; ++it) {
          const float centre_yaw = c_yaw, centre_pitch = c_pitch;
          for (int i = 0; i < 5; ++i) {
            for (int j = 0; j < 5; ++j) {
              const float yaw = grid_yaw(search, it, i, centre_yaw);
              const float pitch = grid_pitch(search, it, j, centre_pitch);
              const Camera cam = camera_axes(yaw, pitch);
              for (int q = 0; q < core::kJoints; ++q) {
                const glm::vec3 P(p[q * 3], p[q * 3 + 1], p[q * 3 + 2]);
                screen[q] = glm::vec2(glm::dot(cam.ex, P), glm::dot(cam.ey, P));
              }
              for (int b = 0; b < kBones; ++b) bones[b] = screen[kBoneJoint[b]] - screen[kBoneParent[b]];
              const float score = score_projected(prepared, labelling, bones);
              if (score > c_best) {
                c_best = score;
                c_yaw = yaw;
                c_pitch = pitch;
              }
            }
          }
        }
        if (c_best > best) {
          best = c_best;
          best_yaw = c_yaw;
          best_pitch = c_pitch;
          best_combo = labelling;
        }
      }
      out.score[s] = best;
      out.yaw[s] = best_yaw;
      out.pitch[s] = best_pitch;
      out.labelling[s] = static_cast<uint8_t>(best_combo);
    }
    return out;
  }

  std::string name() const override { return "reference"; }

 private:
  const core::SnapshotDb& db_;
  size_t clip_count_;
};

}  // namespace

std::unique_ptr<Matcher> make_reference_matcher(const core::SnapshotDb& db, size_t clip_count) {
  return std::make_unique<ReferenceMatcher>(db, clip_count);
}

}  // namespace s2m::engine
