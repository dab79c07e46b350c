#include "engine/match/ann.h"

#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <flann/flann.hpp>
#include <fstream>
#include <thread>

#include "core/camera.h"
#include "engine/match/cpu/cpu_matcher.h"
#include "engine/match/pose_math.h"
#include "engine/match/scored.h"

namespace s2m::engine {

namespace {

using Dist = flann::L2<float>;
using FlannIndex = flann::NNIndex<Dist>;

constexpr char kTag[8] = {'S', '2', 'M', 'A', 'N', 'N', 0, 0};

uint32_t crc_of(const void* data, size_t bytes) {
  uint32_t crc = static_cast<uint32_t>(crc32(0L, Z_NULL, 0));
  const auto* p = static_cast<const Bytef*>(data);
  while (bytes > 0) {  // zlib takes uInt lengths
    const uInt chunk = static_cast<uInt>(std::min<size_t>(bytes, 1u << 30));
    crc = static_cast<uint32_t>(crc32(crc, p, chunk));
    p += chunk, bytes -= chunk;
  }
  return crc;
}

uint32_t positions_crc(const core::SnapshotDb& db) {
  return crc_of(db.positions.data(), db.positions.size() * sizeof(int16_t));
}

// The compared points of a pose (pelvis first, then kBoneJoint order) seen by `cam`,
// centred and scaled to unit size, into out[kAnnDims].
void describe(const float* pose, const core::CameraAxes& cam, float* out) {
  float cx = 0, cy = 0;
  for (int i = 0; i < kAnnPoints; ++i) {
    const float* p = pose + (i == 0 ? core::kPelvis : kBoneJoint[i - 1]) * 3;
    out[2 * i] = cam.ex.x * p[0] + cam.ex.y * p[1] + cam.ex.z * p[2];
    out[2 * i + 1] = cam.ey.x * p[0] + cam.ey.y * p[1] + cam.ey.z * p[2];
    cx += out[2 * i], cy += out[2 * i + 1];
  }
  cx /= kAnnPoints, cy /= kAnnPoints;
  float norm = 0;
  for (int i = 0; i < kAnnPoints; ++i) {
    out[2 * i] -= cx, out[2 * i + 1] -= cy;
    norm += out[2 * i] * out[2 * i] + out[2 * i + 1] * out[2 * i + 1];
  }
  const float s = norm > 0 ? 1.0f / std::sqrt(norm) : 0.0f;
  for (int d = 0; d < kAnnDims; ++d) out[d] *= s;
}

std::vector<core::CameraAxes> view_cameras(const AnnParams& p) {
  std::vector<core::CameraAxes> cams;
  for (int i = 0; i < p.yaws; ++i)
    for (int j = 0; j < p.pitches; ++j) {
      const float yaw = static_cast<float>(2 * M_PI * i / p.yaws);
      const float pitch = p.pitches == 1 ? 0.5f * (p.pitch_min + p.pitch_max)
                                         : p.pitch_min + (p.pitch_max - p.pitch_min) * j / (p.pitches - 1);
      cams.push_back(core::camera_axes(yaw, pitch));
    }
  return cams;
}

// First snapshot of each run, and db.size() at the end (AnnParams: run_metres, max_run).
std::vector<int32_t> make_runs(const core::SnapshotDb& db, const AnnParams& p) {
  std::vector<int32_t> starts;
  const float limit = p.run_metres * p.run_metres;
  size_t first = 0;
  for (size_t s = 0; s < db.size(); ++s) {
    bool join = s > 0 && db.clip[s] == db.clip[first] && static_cast<int>(s - first) < p.max_run;
    for (int j = 0; join && j < core::kJoints; ++j) {
      const glm::vec3 d = db.joint(s, j) - db.joint(first, j);
      join = glm::dot(d, d) <= limit;
    }
    if (!join) starts.push_back(static_cast<int32_t>(first = s));
  }
  starts.push_back(static_cast<int32_t>(db.size()));
  return starts;
}

// [run * views + view][kAnnDims] of each run's middle snapshot, on every core.
std::vector<float> describe_all(const core::SnapshotDb& db, const std::vector<int32_t>& runs, const AnnParams& p) {
  const std::vector<core::CameraAxes> cams = view_cameras(p);
  const size_t n = runs.size() - 1, v = cams.size();
  std::vector<float> out(n * v * kAnnDims);
  const size_t threads = std::max(1u, std::thread::hardware_concurrency());
  auto work = [&](size_t t) {
    for (size_t r = n * t / threads; r < n * (t + 1) / threads; ++r) {
      const size_t s = static_cast<size_t>(runs[r] + runs[r + 1]) / 2;
      for (size_t k = 0; k < v; ++k) describe(db.pose(s).data(), cams[k], out.data() + (r * v + k) * kAnnDims);
    }
  };
  std::vector<std::thread> pool;
  for (size_t t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& t : pool) t.join();
  return out;
}

flann::IndexParams flann_params(const AnnParams& p) {
  if (p.algorithm == AnnAlgorithm::kKMeans)
    return flann::KMeansIndexParams(p.branching, p.kmeans_iterations, flann::FLANN_CENTERS_KMEANSPP);
  return flann::KDTreeIndexParams(p.trees);
}

std::unique_ptr<FlannIndex> make_flann(const flann::Matrix<float>& data, const AnnParams& p) {
  if (p.algorithm == AnnAlgorithm::kKMeans) return std::make_unique<flann::KMeansIndex<Dist>>(data, flann_params(p));
  return std::make_unique<flann::KDTreeIndex<Dist>>(data, flann_params(p));
}

struct Header {
  char tag[8];
  uint32_t version;
  uint32_t positions_crc;
  uint64_t snapshots;
  uint32_t algorithm, yaws, pitches;
  float pitch_min, pitch_max;
  uint32_t trees, branching, kmeans_iterations;
  float run_metres;
  uint32_t max_run;
  uint32_t pad;
  uint64_t payload_bytes;
  uint32_t payload_crc;
  uint32_t pad2;
};
static_assert(sizeof(Header) == 88);

}  // namespace

const char* to_string(AnnAlgorithm a) { return a == AnnAlgorithm::kKMeans ? "kmeans" : "kdtree"; }

struct AnnIndex::Impl {
  AnnParams params;
  size_t snapshots = 0;
  uint32_t positions_crc = 0;
  std::vector<int32_t> runs;       // first snapshot of each run, then db.size()
  std::vector<float> descriptors;  // [run * views + view][kAnnDims]
  flann::Matrix<float> matrix;
  std::unique_ptr<FlannIndex> flann;
};

AnnIndex::AnnIndex(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
AnnIndex::~AnnIndex() = default;
AnnIndex::AnnIndex(AnnIndex&&) noexcept = default;
AnnIndex& AnnIndex::operator=(AnnIndex&&) noexcept = default;
const AnnParams& AnnIndex::params() const { return impl_->params; }
size_t AnnIndex::snapshots() const { return impl_->snapshots; }
size_t AnnIndex::runs() const { return impl_->runs.size() - 1; }
size_t AnnIndex::memory_bytes() const { return impl_->descriptors.size() * sizeof(float) + impl_->flann->usedMemory(); }

AnnIndex AnnIndex::build(const core::SnapshotDb& db, const AnnParams& params) {
  if (db.size() == 0) throw core::InputError("", "an ANN index needs at least one snapshot");
  auto impl = std::make_unique<Impl>();
  impl->params = params;
  impl->snapshots = db.size();
  impl->positions_crc = positions_crc(db);
  impl->runs = make_runs(db, params);
  impl->descriptors = describe_all(db, impl->runs, params);
  impl->matrix = flann::Matrix<float>(impl->descriptors.data(), (impl->runs.size() - 1) * params.views(), kAnnDims);
  impl->flann = make_flann(impl->matrix, params);
  flann::seed_random(1);  // the same database gives the same index
  impl->flann->buildIndex();
  return AnnIndex(std::move(impl));
}

void AnnIndex::save(const std::filesystem::path& path) const {
  // FLANN writes to a FILE*: into memory first, so the payload's checksum goes first.
  char* buf = nullptr;
  size_t len = 0;
  FILE* mem = open_memstream(&buf, &len);
  if (!mem) throw core::InputError(path.string(), "cannot allocate the index's buffer");
  impl_->flann->saveIndex(mem);
  std::fclose(mem);
  std::unique_ptr<char, decltype(&std::free)> owned(buf, &std::free);
  const AnnParams& p = impl_->params;
  Header h{};
  std::memcpy(h.tag, kTag, 8);
  h.version = kAnnVersion;
  h.positions_crc = impl_->positions_crc;
  h.snapshots = impl_->snapshots;
  h.algorithm = static_cast<uint32_t>(p.algorithm);
  h.yaws = static_cast<uint32_t>(p.yaws), h.pitches = static_cast<uint32_t>(p.pitches);
  h.pitch_min = p.pitch_min, h.pitch_max = p.pitch_max;
  h.trees = static_cast<uint32_t>(p.trees), h.branching = static_cast<uint32_t>(p.branching);
  h.kmeans_iterations = static_cast<uint32_t>(p.kmeans_iterations);
  h.run_metres = p.run_metres, h.max_run = static_cast<uint32_t>(p.max_run);
  h.payload_bytes = len;
  h.payload_crc = crc_of(buf, len);
  const std::filesystem::path tmp = path.string() + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(&h), sizeof h);
    out.write(buf, static_cast<std::streamsize>(len));
    out.flush();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw core::InputError(path.string(), "cannot write the ANN index");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw core::InputError(path.string(), "cannot rename the ANN index into place: " + ec.message());
}

AnnIndex AnnIndex::load(const std::filesystem::path& path, const core::SnapshotDb& db) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw core::InputError(file, "cannot open the ANN index (build it with `index --ann` or `augment --ann`)");
  Header h{};
  in.read(reinterpret_cast<char*>(&h), sizeof h);
  if (in.gcount() != static_cast<std::streamsize>(sizeof h)) throw core::InputError(file, "truncated ANN index header");
  if (std::memcmp(h.tag, kTag, 8) != 0) throw core::InputError(file, "not an ANN index (wrong magic tag)");
  if (h.version != kAnnVersion)
    throw core::InputError(file, "ANN index format version " + std::to_string(h.version) +
                                     " is not supported (this build reads " + std::to_string(kAnnVersion) + ")");
  if (h.snapshots != db.size())
    throw core::InputError(file, "the ANN index was built for a database of " + std::to_string(h.snapshots) +
                                     " snapshots, this one has " + std::to_string(db.size()) +
                                     ": it is stale or another database's; rebuild it with --ann");
  const uint32_t crc = positions_crc(db);
  if (h.positions_crc != crc) {
    char msg[200];
    std::snprintf(msg, sizeof msg,
                  "the ANN index was built for other snapshots (positions checksum %08x, this database's is %08x): it "
                  "is stale or another database's; rebuild it with --ann",
                  h.positions_crc, crc);
    throw core::InputError(file, msg);
  }
  AnnParams p;
  if (h.algorithm != 1 && h.algorithm != 2)
    throw core::InputError(file, "unknown ANN algorithm " + std::to_string(h.algorithm));
  p.algorithm = static_cast<AnnAlgorithm>(h.algorithm);
  if (h.yaws < 1 || h.yaws > 360 || h.pitches < 1 || h.pitches > 90 || !std::isfinite(h.pitch_min) ||
      !std::isfinite(h.pitch_max) || !(h.run_metres >= 0 && h.run_metres < 10) || h.max_run < 1 || h.max_run > 4096 ||
      h.trees < 1 || h.trees > 64 || h.branching < 2 || h.branching > 4096)
    throw core::InputError(file, "ANN index parameters out of range");
  p.yaws = static_cast<int>(h.yaws), p.pitches = static_cast<int>(h.pitches);
  p.pitch_min = h.pitch_min, p.pitch_max = h.pitch_max;
  p.trees = static_cast<int>(h.trees), p.branching = static_cast<int>(h.branching);
  p.kmeans_iterations = static_cast<int>(h.kmeans_iterations);
  p.run_metres = h.run_metres, p.max_run = static_cast<int>(h.max_run);
  std::error_code ec;
  const uint64_t size = std::filesystem::file_size(path, ec);
  if (ec || size != sizeof h + h.payload_bytes)
    throw core::InputError(file, "truncated ANN index: " + std::to_string(size) + " bytes, the header says " +
                                     std::to_string(sizeof h + h.payload_bytes));
  std::vector<char> payload(h.payload_bytes);
  in.read(payload.data(), static_cast<std::streamsize>(payload.size()));
  if (crc_of(payload.data(), payload.size()) != h.payload_crc)
    throw core::InputError(file, "the ANN index is corrupted (checksum mismatch)");

  auto impl = std::make_unique<Impl>();
  impl->params = p;
  impl->snapshots = db.size();
  impl->positions_crc = crc;
  impl->runs = make_runs(db, p);
  impl->descriptors = describe_all(db, impl->runs, p);
  impl->matrix = flann::Matrix<float>(impl->descriptors.data(), (impl->runs.size() - 1) * p.views(), kAnnDims);
  impl->flann = make_flann(impl->matrix, p);
  FILE* mem = fmemopen(payload.data(), payload.size(), "rb");
  if (!mem) throw core::InputError(file, "cannot read the ANN index");
  try {
    impl->flann->loadIndex(mem);
  } catch (const std::exception& e) {
    std::fclose(mem);
    throw core::InputError(file, std::string("the ANN index cannot be read: ") + e.what());
  }
  std::fclose(mem);
  if (impl->flann->size() != (impl->runs.size() - 1) * static_cast<size_t>(p.views()) ||
      impl->flann->veclen() != kAnnDims)
    throw core::InputError(file, "the ANN index does not match its header");
  return AnnIndex(std::move(impl));
}

std::vector<int32_t> AnnIndex::candidates(const Sketch2D& sketch, const AnnSearch& search, std::string* why) const {
  for (int i = 0; i < kAnnPoints; ++i)
    if (!sketch.present[i == 0 ? core::kPelvis : kBoneJoint[i - 1]]) {
      if (why)
        *why = std::string("the ANN index needs every compared joint; ") +
               std::string(core::kJointName[i == 0 ? core::kPelvis : kBoneJoint[i - 1]]) + " was not drawn";
      return {};
    }
  const PreparedSketch prepared = prepare_sketch(sketch, Cost::kPoints);
  // One query per labelling: prepared.dir[c] is already centred and of unit size with
  // the pelvis's own term, which is minus the sum of the others.
  std::vector<float> queries(4 * kAnnDims);
  for (int c = 0; c < 4; ++c) {
    float* q = queries.data() + c * kAnnDims;
    glm::vec2 pelvis(0.0f);
    for (int b = 0; b < kBones; ++b) {
      q[2 + 2 * b] = prepared.dir[c][b].x, q[3 + 2 * b] = prepared.dir[c][b].y;
      pelvis -= prepared.dir[c][b];
    }
    q[0] = pelvis.x, q[1] = pelvis.y;
  }
  const size_t knn =
      static_cast<size_t>(std::max(1, std::min<int>(search.neighbours, static_cast<int>(impl_->flann->size()))));
  std::vector<size_t> ids(4 * knn);
  std::vector<float> dists(4 * knn);
  flann::SearchParams sp(search.checks);
  auto run = [&](int c) {
    flann::Matrix<float> q(queries.data() + c * kAnnDims, 1, kAnnDims);
    flann::Matrix<size_t> i(ids.data() + c * knn, 1, knn);
    flann::Matrix<float> d(dists.data() + c * knn, 1, knn);
    impl_->flann->knnSearch(q, i, d, knn, sp);
  };
  // Two labellings per thread on two cores: FLANN's searches are read-only.
  std::thread other([&] { run(2), run(3); });
  run(0), run(1);
  other.join();
  const size_t views = static_cast<size_t>(impl_->params.views());
  std::vector<size_t> runs;
  runs.reserve(ids.size());
  for (size_t k = 0; k < ids.size(); ++k)
    if (ids[k] < impl_->flann->size()) runs.push_back(ids[k] / views);
  std::sort(runs.begin(), runs.end());
  runs.erase(std::unique(runs.begin(), runs.end()), runs.end());
  std::vector<int32_t> out;
  for (size_t r : runs)
    for (int32_t s = impl_->runs[r]; s < impl_->runs[r + 1]; ++s) out.push_back(s);
  return out;
}

std::filesystem::path ann_path(const std::filesystem::path& database) { return database.string() + ".ann"; }

namespace {

class AnnMatcher final : public Matcher {
 public:
  AnnMatcher(const core::SnapshotDb& db, size_t clip_count, std::shared_ptr<const AnnIndex> index,
             const AnnSearch& search, std::unique_ptr<Matcher> exhaustive)
      : db_(db),
        clip_count_(clip_count),
        index_(std::move(index)),
        search_(search),
        exhaustive_(std::move(exhaustive)) {}

  MatchResults match(const Sketch2D& sketch, int k, const MatchOptions& options) const override {
    std::vector<int32_t> ids;
    core::SnapshotDb sub;
    ScoredSnapshots scored;
    if (!score_candidates(sketch, options, ids, sub, scored)) return exhaustive_->match(sketch, k, options);
    // Candidates are ascending, so ties still go to the lower snapshot index.
    MatchResults r = select_top_k(scored, sub, clip_count_, k, options.per_clip);
    for (int32_t& s : r.snapshot)
      if (s >= 0) s = ids[static_cast<size_t>(s)];
    return r;
  }

  ScoredSnapshots score_all(const Sketch2D& sketch, const MatchOptions& options) const override {
    std::vector<int32_t> ids;
    core::SnapshotDb sub;
    ScoredSnapshots scored;
    if (!score_candidates(sketch, options, ids, sub, scored)) return exhaustive_->score_all(sketch, options);
    ScoredSnapshots out;
    out.score.assign(db_.size(), 0.0f);
    out.yaw.assign(db_.size(), 0.0f);
    out.pitch.assign(db_.size(), 0.0f);
    out.labelling.assign(db_.size(), 0);
    for (size_t i = 0; i < ids.size(); ++i) {
      const size_t s = static_cast<size_t>(ids[i]);
      out.score[s] = scored.score[i], out.yaw[s] = scored.yaw[i], out.pitch[s] = scored.pitch[i];
      out.labelling[s] = scored.labelling[i];
    }
    return out;
  }

  std::string name() const override {
    return std::string("ann (FLANN ") + to_string(index_->params().algorithm) + ", " +
           std::to_string(index_->params().views()) + " views) + cpu";
  }

 private:
  // The candidates' exact scores; false when the index cannot describe the sketch.
  bool score_candidates(const Sketch2D& sketch, const MatchOptions& options, std::vector<int32_t>& ids,
                        core::SnapshotDb& sub, ScoredSnapshots& scored) const {
    ids = index_->candidates(sketch, search_);
    if (ids.empty()) return false;
    const size_t per = core::kStoredPerSnapshot;
    sub.positions.resize(ids.size() * per);
    const int16_t* from = db_.positions.data();
    for (size_t i = 0; i < ids.size(); ++i) {
      const size_t s = static_cast<size_t>(ids[i]);
      std::copy(from + s * per, from + (s + 1) * per, sub.positions.data() + i * per);
      sub.clip.push_back(db_.clip[s]);
      sub.frame.push_back(db_.frame[s]);
      sub.time.push_back(db_.time[s]);
    }
    scored = make_cpu_matcher(sub, clip_count_)->score_all(sketch, options);
    return true;
  }

  const core::SnapshotDb& db_;
  size_t clip_count_;
  std::shared_ptr<const AnnIndex> index_;
  AnnSearch search_;
  std::unique_ptr<Matcher> exhaustive_;
};

}  // namespace

std::unique_ptr<Matcher> make_ann_matcher(const core::SnapshotDb& db, size_t clip_count,
                                          std::shared_ptr<const AnnIndex> index, const AnnSearch& search,
                                          std::unique_ptr<Matcher> exhaustive) {
  return std::make_unique<AnnMatcher>(db, clip_count, std::move(index), search, std::move(exhaustive));
}

}  // namespace s2m::engine
