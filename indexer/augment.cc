#include "indexer/augment.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <glm/gtc/quaternion.hpp>
#include <mutex>
#include <random>
#include <thread>

#include "core/memory.h"
#include "core/pose.h"
#include "indexer/builder.h"
#include "indexer/resample.h"

namespace s2m::indexer {

namespace {

using core::kJoints;

constexpr double kSpeeds[] = {1.0, 0.8, 1.25, 0.9, 1.12};

uint64_t mix(uint64_t seed, uint64_t a, uint64_t b) {
  // splitmix64 of the three, so neighbouring clips and copies draw unrelated streams.
  uint64_t z = seed * 0x9E3779B97F4A7C15ull ^ (a + 0x632BE59BD9B4E019ull) * 0xBF58476D1CE4E5B9ull ^
               (b + 0x85157AF5ull) * 0x94D049BB133111EBull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::string subject_of(const std::string& name) { return name.substr(0, name.find('_')); }

// Reflection x -> -x of a rotation: conjugating by diag(-1, 1, 1) negates y and z.
glm::quat mirror(const glm::quat& q) { return glm::quat(q.w, q.x, -q.y, -q.z); }

// Frames of copy `copy` of a clip of n frames under variant v: the original keeps its n,
// a time-warped copy plays the same span at v.speed.
int copy_frames(int n, const Variant& v, int copy) {
  return copy == 0 ? n : std::max(1, static_cast<int>(std::lround((n - 1) / v.speed)) + 1);
}

// One copy of one clip: the standard clip it becomes.
StandardClip make_copy(const core::Database& base, int clip, const Variant& v, uint64_t seed, int copy) {
  const core::MotionDb& m = base.motion;
  const core::ClipInfo& info = m.clips[static_cast<size_t>(clip)];
  const glm::quat* rot = m.rotations.data() + info.first_frame * kJoints;
  const glm::vec3* root = m.root_positions.data() + info.first_frame;
  const glm::vec3* rest = m.rest_offsets.data() + static_cast<size_t>(clip) * kJoints;
  const glm::vec3* bones = v.bones_of >= 0 ? m.rest_offsets.data() + static_cast<size_t>(v.bones_of) * kJoints : rest;

  StandardClip out;
  out.info = info;
  if (copy == 0) {  // the clip exactly as it is
    std::copy(rest, rest + kJoints, out.rest_offsets.begin());
    std::copy(m.mean_pose.begin() + clip * kJoints, m.mean_pose.begin() + (clip + 1) * kJoints, out.mean_pose.begin());
    out.rotations.assign(rot, rot + static_cast<size_t>(info.frame_count) * kJoints);
    out.root_positions.assign(root, root + info.frame_count);
    return out;
  }
  out.info.name = info.name + "~" + std::to_string(copy);
  std::string what;
  if (v.mirrored) what += "mirrored, ";
  if (v.speed != 1.0) what += "speed " + std::to_string(v.speed).substr(0, 4) + ", ";
  if (v.bones_of >= 0) what += "bones of " + m.clips[static_cast<size_t>(v.bones_of)].name + ", ";
  what += "noise " + std::to_string(v.noise_degrees).substr(0, 4) + " deg";
  out.info.description = (info.description.empty() ? "" : info.description + " ") + "[synthetic: " + what + "]";

  // The root's path scales with the legs: hip to foot in the rest pose.
  auto leg = [](const glm::vec3* r) {
    return glm::length(r[core::kLeftKnee]) + glm::length(r[core::kLeftFoot]) + 1e-6f;
  };
  const float root_scale = leg(bones) / leg(rest);
  for (int j = 0; j < kJoints; ++j) {
    const int src = v.mirrored ? core::kMirror[j] : j;
    glm::vec3 o = bones[src];
    if (v.mirrored) o.x = -o.x;
    out.rest_offsets[j] = o;
  }

  const int n = info.frame_count;
  const int frames = copy_frames(n, v, copy);
  out.info.frame_count = frames;
  out.rotations.resize(static_cast<size_t>(frames) * kJoints);
  out.root_positions.resize(static_cast<size_t>(frames));
  std::mt19937_64 rng(mix(seed, static_cast<uint64_t>(clip), static_cast<uint64_t>(copy)));
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  const float sigma = static_cast<float>(v.noise_degrees * M_PI / 180.0);
  for (int f = 0; f < frames; ++f) {
    // Time warp: frame f plays source time f * speed (in frames), between two frames.
    const double t = std::min(f * v.speed, static_cast<double>(n - 1));
    const int a = static_cast<int>(t), b = std::min(a + 1, n - 1);
    const float w = static_cast<float>(t - a);
    glm::vec3 r = glm::mix(root[a], root[b], w);
    if (v.mirrored) r.x = -r.x;
    out.root_positions[static_cast<size_t>(f)] = r * root_scale;
    for (int j = 0; j < kJoints; ++j) {
      const int src = v.mirrored ? core::kMirror[j] : j;
      glm::quat q = glm::slerp(rot[a * kJoints + src], rot[b * kJoints + src], w);
      if (v.mirrored) q = mirror(q);
      if (sigma > 0) {
        // A small rotation about a random axis, its angle normal with deviation sigma.
        glm::vec3 axis(gauss(rng), gauss(rng), gauss(rng));
        const float len = glm::length(axis);
        if (len > 1e-6f) q = glm::angleAxis(sigma * gauss(rng), axis / len) * q;
      }
      q = glm::normalize(q);
      if (q.w < 0) q = -q;
      out.rotations[static_cast<size_t>(f) * kJoints + j] = q;
    }
  }
  std::vector<glm::quat> samples(static_cast<size_t>(frames));
  for (int j = 0; j < kJoints; ++j) {
    for (int f = 0; f < frames; ++f) samples[static_cast<size_t>(f)] = out.rotations[static_cast<size_t>(f) * kJoints + j];
    out.mean_pose[j] = core::average_rotation(samples);
  }
  return out;
}

}  // namespace

Variant augment_variant(const core::MotionDb& motion, int clip, int copy, const AugmentOptions& options) {
  Variant v;
  if (copy == 0) return v;
  v.mirrored = copy % 2 == 1;
  v.speed = kSpeeds[(copy / 2) % 5];
  v.noise_degrees = options.noise_degrees;
  if (copy >= 2) {
    const std::string own = subject_of(motion.clips[static_cast<size_t>(clip)].name);
    std::mt19937_64 rng(mix(options.seed ^ 0x5EEDull, static_cast<uint64_t>(clip), static_cast<uint64_t>(copy)));
    const int n = static_cast<int>(motion.clips.size());
    // A random start, then the first clip of another subject from there.
    const int start = static_cast<int>(rng() % static_cast<uint64_t>(n));
    for (int i = 0; i < n; ++i) {
      const int c = (start + i) % n;
      if (subject_of(motion.clips[static_cast<size_t>(c)].name) != own) {
        v.bones_of = c;
        break;
      }
    }
  }
  return v;
}

AugmentResult augment(const core::Database& base, const AugmentOptions& options, const std::string& file) {
  if (options.factor < 1) throw core::InputError(file, "--factor must be at least 1, not " + std::to_string(options.factor));
  if (!(options.noise_degrees >= 0) || !std::isfinite(options.noise_degrees))
    throw core::InputError(file, "--noise must be a finite number of degrees >= 0");
  if (base.motion.clips.empty()) throw core::InputError(file, "the database has no clips to augment");
  const auto start = std::chrono::steady_clock::now();
  const int clips = static_cast<int>(base.motion.clips.size());
  const int64_t tasks = static_cast<int64_t>(clips) * options.factor;  // task = copy * clips + clip

  AugmentResult result;
  core::Database& db = result.database;
  db.params = base.params;
  db.generator = base.generator + " + augment x" + std::to_string(options.factor);

  struct Slot {
    StandardClip clip;
    std::vector<int> kept;
    std::vector<int16_t> stored;  // kept's positions as the database stores them
  };
  // Each task's variant, drawn once: the reserve below and the workers read it.
  std::vector<Variant> variants(static_cast<size_t>(tasks));
  for (int64_t task = 0; task < tasks; ++task)
    variants[static_cast<size_t>(task)] =
        augment_variant(base.motion, static_cast<int>(task % clips), static_cast<int>(task / clips), options);
  // The output's final frame count is known before any copy is made, and its snapshot
  // count is about the base's share of snapshots a frame: reserved, the arrays are not
  // grown by doubling (at x3 of every CMU frame, 22% of the samples were those copies,
  // and the peak held both the old and the grown array), and the two large ones are
  // advised to huge pages (core/memory.h).
  {
    int64_t frames = 0, snapshots = 0;
    for (int64_t task = 0; task < tasks; ++task) {
      const int copy = static_cast<int>(task / clips), clip = static_cast<int>(task % clips);
      const core::ClipInfo& info = base.motion.clips[static_cast<size_t>(clip)];
      const int n = copy_frames(info.frame_count, variants[static_cast<size_t>(task)], copy);
      frames += n;
      // The resampling keeps about the original's share, rounded up, and a few more.
      snapshots += copy == 0
                       ? info.snapshot_count
                       : (static_cast<int64_t>(info.snapshot_count) * n + info.frame_count - 1) / info.frame_count + 2;
    }
    db.motion.clips.reserve(static_cast<size_t>(tasks));
    db.motion.rest_offsets.reserve(static_cast<size_t>(tasks) * kJoints);
    db.motion.mean_pose.reserve(static_cast<size_t>(tasks) * kJoints);
    db.motion.rotations.reserve(static_cast<size_t>(frames) * kJoints);
    db.motion.root_positions.reserve(static_cast<size_t>(frames));
    db.snapshots.positions.reserve(static_cast<size_t>(snapshots) * core::kStoredPerSnapshot);
    db.snapshots.clip.reserve(static_cast<size_t>(snapshots));
    db.snapshots.frame.reserve(static_cast<size_t>(snapshots));
    db.snapshots.time.reserve(static_cast<size_t>(snapshots));
    core::advise_huge_pages(db.motion.rotations.data(), static_cast<size_t>(frames) * kJoints * sizeof(glm::quat));
    core::advise_huge_pages(db.snapshots.positions.data(),
                            static_cast<size_t>(snapshots) * core::kStoredPerSnapshot * sizeof(int16_t));
  }
  const int threads = options.jobs > 0 ? options.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // Batches keep the memory to the output plus one batch of copies.
  const int64_t batch = 64;
  std::vector<Slot> slots(static_cast<size_t>(batch));
  for (int64_t first = 0; first < tasks; first += batch) {
    const int64_t count = std::min(batch, tasks - first);
    std::atomic<int64_t> next{0};
    std::mutex error_mutex;
    std::exception_ptr error;  // the first a worker threw, thrown again once all have stopped
    auto worker = [&] {
      try {
        for (int64_t i; (i = next.fetch_add(1)) < count;) {
          const int64_t task = first + i;
          const int copy = static_cast<int>(task / clips), clip = static_cast<int>(task % clips);
          Slot& s = slots[static_cast<size_t>(i)];
          s.clip = make_copy(base, clip, variants[static_cast<size_t>(task)], options.seed, copy);
          if (copy == 0) {  // the original keeps its snapshots exactly
            const core::ClipInfo& info = base.motion.clips[static_cast<size_t>(clip)];
            s.clip.info.name = info.name;
            s.clip.info.description = info.description;
            s.kept.clear();
            for (int k = 0; k < info.snapshot_count; ++k)
              s.kept.push_back(base.snapshots.frame[static_cast<size_t>(info.first_snapshot + k)]);
          } else {
            s.kept = resample(s.clip, db.params);
          }
          s.stored = stored_positions(s.clip, s.kept);
        }
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = count;
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();
    if (error) std::rethrow_exception(error);
    for (int64_t i = 0; i < count; ++i) {
      Slot& s = slots[static_cast<size_t>(i)];
      StandardClip& c = s.clip;
      core::ClipInfo info = c.info;
      info.first_frame = db.motion.total_frames();
      info.first_snapshot = static_cast<int32_t>(db.snapshots.size());
      info.snapshot_count = static_cast<int32_t>(s.kept.size());
      db.motion.clips.push_back(info);
      db.motion.rest_offsets.insert(db.motion.rest_offsets.end(), c.rest_offsets.begin(), c.rest_offsets.end());
      db.motion.mean_pose.insert(db.motion.mean_pose.end(), c.mean_pose.begin(), c.mean_pose.end());
      db.motion.rotations.insert(db.motion.rotations.end(), c.rotations.begin(), c.rotations.end());
      db.motion.root_positions.insert(db.motion.root_positions.end(), c.root_positions.begin(), c.root_positions.end());
      db.snapshots.positions.insert(db.snapshots.positions.end(), s.stored.begin(), s.stored.end());
      for (int f : s.kept) {
        db.snapshots.clip.push_back(static_cast<int32_t>(db.motion.clips.size() - 1));
        db.snapshots.frame.push_back(f);
        db.snapshots.time.push_back(core::snapshot_time(f, c.info.fps));
      }
      result.frames += c.info.frame_count;
      c = StandardClip{};
    }
  }
  if (db.snapshots.size() > static_cast<size_t>(INT32_MAX))
    throw core::InputError(file, "the augmented database would hold more than 2^31 snapshots");
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace s2m::indexer
