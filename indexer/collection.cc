#include "indexer/collection.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <memory>
#include <memory_resource>
#include <mutex>
#include <set>
#include <span>
#include <thread>
#include <type_traits>

#include "core/error.h"
#include "core/memory.h"
#include "indexer/readers.h"
#include "indexer/resample.h"
#include "indexer/text.h"

namespace s2m::indexer {

namespace fs = std::filesystem;

namespace {

// `v`'s elements copied into `arena`, and `v` freed: its memory is malloc's again.
template <typename T>
std::span<const T> keep_in(std::pmr::memory_resource& arena, std::vector<T>& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  if (v.empty()) return {};
  T* p = static_cast<T*>(arena.allocate(v.size() * sizeof(T), alignof(T)));
  std::memcpy(static_cast<void*>(p), v.data(), v.size() * sizeof(T));
  const std::span<const T> kept(p, v.size());
  std::vector<T>().swap(v);
  return kept;
}

std::string extension(const fs::path& p) { return lower(p.extension().string()); }

// The ASF to pair with an AMC file, or an empty path.
fs::path pair_skeleton(const fs::path& amc, const IndexOptions& options) {
  std::vector<fs::path> asfs;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(amc.parent_path().empty() ? fs::path(".") : amc.parent_path(), ec))
    if (e.is_regular_file(ec) && extension(e.path()) == ".asf") asfs.push_back(e.path());
  if (asfs.size() == 1) return asfs.front();
  const std::string stem = amc.stem().string();
  const std::string subject = stem.substr(0, stem.find('_'));
  for (const fs::path& a : asfs)
    if (lower(a.stem().string()) == lower(subject)) return a;
  return options.skeleton;
}

}  // namespace

std::vector<MotionFile> find_motion_files(const std::vector<fs::path>& paths, const IndexOptions& options,
                                          std::vector<Rejected>& rejected) {
  std::vector<fs::path> found;
  for (const fs::path& p : paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      for (auto it = fs::recursive_directory_iterator(p, fs::directory_options::skip_permission_denied, ec);
           it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (ec) break;
        if (!it->is_regular_file(ec)) continue;
        const std::string ext = extension(it->path());
        if (ext == ".amc" || ext == ".bvh" || is_assimp_extension(ext)) found.push_back(it->path());
      }
    } else if (fs::is_regular_file(p, ec)) {
      const std::string ext = extension(p);
      if (ext == ".amc" || ext == ".bvh" || is_assimp_extension(ext)) {
        found.push_back(p);
      } else if (ext != ".asf") {
        rejected.push_back(
            {p.string(), p.string() + ": not a motion file (expected .amc, .bvh, .fbx, .gltf, .glb or .dae)"});
      }
    } else {
      rejected.push_back({p.string(), p.string() + ": no such file or folder"});
    }
  }
  std::sort(found.begin(), found.end());
  found.erase(std::unique(found.begin(), found.end()), found.end());
  std::vector<MotionFile> out;
  for (const fs::path& f : found) {
    if (extension(f) == ".bvh" || is_assimp_extension(extension(f))) {
      out.push_back({f, {}});
      continue;
    }
    fs::path asf = pair_skeleton(f, options);
    if (asf.empty()) {
      rejected.push_back({f.string(), f.string() + ": no ASF skeleton to pair with (put one in its folder, named " +
                                          f.stem().string().substr(0, f.stem().string().find('_')) +
                                          ".asf, or pass --skeleton)"});
      continue;
    }
    out.push_back({f, asf});
  }
  return out;
}

std::map<std::string, std::string> read_descriptions(const fs::path& path) {
  std::map<std::string, std::string> out;
  const std::string text = read_file(path);
  LineCursor cur(text, path.string());
  std::string_view line;
  while (cur.next(line)) {
    // "<clip><TAB><description>"; lines without a tab (titles, subject headings) are not entries.
    const size_t tab = line.find('\t');
    if (tab == std::string_view::npos || tab == 0) continue;
    std::string_view name = line.substr(0, tab), rest = line.substr(tab + 1);
    while (!name.empty() && is_blank(name.back())) name.remove_suffix(1);
    while (!rest.empty() && is_blank(rest.front())) rest.remove_prefix(1);
    if (name.empty() || rest.empty() || name.find(' ') != std::string_view::npos) continue;
    out[std::string(name)] = std::string(rest);
  }
  return out;
}

const std::map<std::string, std::string>& DescriptionFinder::folder(const fs::path& dir) {
  if (auto it = folders_.find(dir); it != folders_.end()) return it->second;
  std::map<std::string, std::string> entries;
  for (const char* name : kDescriptionFiles)
    if (std::error_code ec; fs::is_regular_file(dir / name, ec))
      for (auto& [k, v] : read_descriptions(dir / name)) entries.emplace(k, v);
  return folders_[dir] = std::move(entries);
}

std::string DescriptionFinder::find(const fs::path& motion, const std::string& name) {
  std::error_code ec;
  fs::path dir = fs::absolute(motion, ec).lexically_normal().parent_path();
  for (;;) {
    const auto& entries = folder(dir);
    if (auto it = entries.find(name); it != entries.end()) return it->second;
    if (dir == dir.root_path() || dir.parent_path() == dir || dir.empty()) return {};
    dir = dir.parent_path();
  }
}

IndexResult index_files(const std::vector<MotionFile>& files, const IndexOptions& options,
                        const std::function<void(const Progress&)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  struct Slot {
    bool ok = false;
    StandardClip clip;  // without its per-frame arrays, which move to the worker's arena:
    std::span<const glm::quat> rotations;
    std::span<const glm::vec3> root_positions;
    std::vector<int> kept;
    std::span<const int16_t> stored;  // kept's positions as the database stores them
    std::string error;
    std::vector<Slot> more;  // the file's further clips (an FBX's other takes), in file order
  };
  std::vector<Slot> slots(files.size());

  // Skeletons are shared by many motions: parse each once.
  std::mutex skeleton_mutex;
  std::map<fs::path, std::shared_ptr<const RawSkeleton>> skeletons;
  std::map<fs::path, std::string> skeleton_errors;
  auto skeleton_for = [&](const fs::path& asf) -> std::shared_ptr<const RawSkeleton> {
    std::lock_guard<std::mutex> lock(skeleton_mutex);
    if (auto it = skeletons.find(asf); it != skeletons.end()) return it->second;
    if (auto it = skeleton_errors.find(asf); it != skeleton_errors.end()) throw core::InputError("", it->second);
    try {
      auto sk = std::make_shared<const RawSkeleton>(read_asf(asf));
      skeletons[asf] = sk;
      return sk;
    } catch (const core::InputError& e) {
      skeleton_errors[asf] = e.what();
      throw core::InputError("", e.what());
    }
  };

  // Largest files first, so that no thread is left with a long file while the others
  // have finished (the clips keep the files' order: each has its slot).
  std::vector<size_t> by_size(files.size());
  {
    std::vector<uintmax_t> bytes(files.size());
    for (size_t i = 0; i < files.size(); ++i) {
      std::error_code ec;
      bytes[i] = fs::file_size(files[i].motion, ec);
      if (ec) bytes[i] = 0;
      by_size[i] = i;
    }
    std::stable_sort(by_size.begin(), by_size.end(), [&](size_t a, size_t b) { return bytes[a] > bytes[b]; });
  }
  int jobs = options.jobs > 0 ? options.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  jobs = std::min<int>(jobs, std::max<size_t>(1, files.size()));
  // Each worker keeps its finished clips' per-frame arrays in an arena of huge pages
  // (core/memory.h) until the database is assembled. Kept in their own vectors, they took
  // a fresh 4 KiB page every 4 KiB: 16,000 of the process's 24,600 page faults on the CMU
  // sample. Freed as soon as its clip is done, a vector is malloc's again for the next.
  std::vector<std::unique_ptr<std::pmr::monotonic_buffer_resource>> arenas;
  for (int t = 0; t < jobs; ++t)
    arenas.push_back(
        std::make_unique<std::pmr::monotonic_buffer_resource>(size_t{8} << 20, core::huge_page_resource()));
  auto finish = [&](Slot& slot, std::pmr::memory_resource& arena) {
    slot.kept = resample(slot.clip, options.resample);
    std::vector<int16_t> stored = stored_positions(slot.clip, slot.kept);
    slot.stored = keep_in(arena, stored);
    slot.rotations = keep_in(arena, slot.clip.rotations);
    slot.root_positions = keep_in(arena, slot.clip.root_positions);
    slot.ok = true;
  };
  std::atomic<size_t> next{0};
  std::mutex progress_mutex;
  Progress prog;
  prog.files_total = static_cast<int>(files.size());
  auto worker = [&](int w) {
    std::pmr::memory_resource& arena = *arenas[static_cast<size_t>(w)];
    for (size_t n = next++; n < files.size(); n = next++) {
      const size_t i = by_size[n];
      Slot& slot = slots[i];
      const MotionFile& mf = files[i];
      int64_t frames = 0;
      try {
        RawClip raw;
        if (is_assimp_extension(extension(mf.motion))) {
          std::vector<RawClip> takes = read_assimp(mf.motion);
          for (size_t t = 1; t < takes.size(); ++t) {
            Slot& more = slot.more.emplace_back();
            frames += takes[t].frame_count;
            more.clip = build_standard_clip(takes[t], options.build);
            finish(more, arena);
          }
          raw = std::move(takes[0]);
        } else if (mf.skeleton.empty()) {
          raw = read_bvh(mf.motion);
        } else {
          auto sk = skeleton_for(mf.skeleton);
          raw = read_amc(mf.motion, *sk, mf.skeleton.string(), options.amc_fps);
        }
        frames += raw.frame_count;
        slot.clip = build_standard_clip(raw, options.build);
        finish(slot, arena);
      } catch (const core::InputError& e) {
        slot.error = e.what();
      } catch (const std::exception& e) {
        slot.error = mf.motion.string() + ": " + e.what();
      }
      std::lock_guard<std::mutex> lock(progress_mutex);
      ++prog.files_done;
      prog.frames_done += frames;
      if (progress) progress(prog);
    }
  };
  std::vector<std::thread> threads;
  for (int t = 1; t < jobs; ++t) threads.emplace_back(worker, t);
  worker(0);
  for (std::thread& t : threads) t.join();

  IndexResult result;
  core::Database& db = result.database;
  db.params = options.resample;
  db.generator = "sketch2mocap 0.1.0";
  std::set<std::string> used_names;
  DescriptionFinder finder;
  // Every clip in file order, with the file it came from.
  std::vector<std::pair<Slot*, size_t>> order;
  for (size_t i = 0; i < files.size(); ++i) {
    order.push_back({&slots[i], i});
    if (slots[i].ok)
      for (Slot& m : slots[i].more) order.push_back({&m, i});
  }
  // Reserve the final sizes: growing 50 MB arrays by doubling costs more than the rest.
  size_t frames = 0, snapshots = 0, clips = 0;
  for (const auto& [slotp, i] : order)
    if (slotp->ok) frames += slotp->rotations.size() / core::kJoints, snapshots += slotp->kept.size(), ++clips;
  db.motion.clips.reserve(clips);
  db.motion.rest_offsets.reserve(clips * core::kJoints);
  db.motion.mean_pose.reserve(clips * core::kJoints);
  db.motion.rotations.reserve(frames * core::kJoints);
  db.motion.root_positions.reserve(frames);
  db.snapshots.positions.reserve(snapshots * core::kStoredPerSnapshot);
  db.snapshots.clip.reserve(snapshots);
  db.snapshots.frame.reserve(snapshots);
  db.snapshots.time.reserve(snapshots);
  // The two large arrays are filled once, in order: huge pages save most of their faults.
  core::advise_huge_pages(db.motion.rotations.data(), frames * core::kJoints * sizeof(glm::quat));
  core::advise_huge_pages(db.snapshots.positions.data(), snapshots * core::kStoredPerSnapshot * sizeof(int16_t));
  for (const auto& [slotp, i] : order) {
    Slot& slot = *slotp;
    if (!slot.ok) {
      result.rejected.push_back({files[i].motion.string(), slot.error});
      continue;
    }
    StandardClip& c = slot.clip;
    ++result.maps[c.map_how];
    const int32_t clip_index = static_cast<int32_t>(db.motion.clips.size());
    core::ClipInfo info = c.info;
    const std::string source_name = info.name;
    // Clip names are how users pick clips, so they must be unique: the same trial as
    // AMC and as BVH becomes "131_01" and "131_01.bvh".
    if (!used_names.insert(info.name).second) {
      std::string name = info.name + files[i].motion.extension().string();
      for (int n = 2; !used_names.insert(name).second; ++n) name = info.name + "#" + std::to_string(n);
      info.name = name;
    }
    // By the final name first, then by the file's own (the BVH copy "131_01.bvh" of 131_01 is 131_01 there).
    for (const std::string& n : {info.name, source_name})
      if (auto it = options.descriptions.find(n); info.description.empty() && it != options.descriptions.end())
        info.description = it->second;
    if (info.description.empty() && options.find_descriptions)
      info.description = finder.find(files[i].motion, source_name);
    info.first_frame = db.motion.total_frames();
    info.first_snapshot = static_cast<int32_t>(db.snapshots.size());
    info.snapshot_count = static_cast<int32_t>(slot.kept.size());
    db.motion.clips.push_back(info);
    db.motion.rest_offsets.insert(db.motion.rest_offsets.end(), c.rest_offsets.begin(), c.rest_offsets.end());
    db.motion.mean_pose.insert(db.motion.mean_pose.end(), c.mean_pose.begin(), c.mean_pose.end());
    db.motion.rotations.insert(db.motion.rotations.end(), slot.rotations.begin(), slot.rotations.end());
    db.motion.root_positions.insert(db.motion.root_positions.end(), slot.root_positions.begin(),
                                    slot.root_positions.end());
    db.snapshots.positions.insert(db.snapshots.positions.end(), slot.stored.begin(), slot.stored.end());
    for (int f : slot.kept) {
      db.snapshots.clip.push_back(clip_index);
      db.snapshots.frame.push_back(f);
      db.snapshots.time.push_back(core::snapshot_time(f, c.info.fps));
    }
    result.frames_read += c.info.frame_count;
    for (const std::string& n : c.notes) result.notes.push_back({info.name, files[i].motion.string(), n});
    if (options.explain) result.explained.push_back({info.name, files[i].motion.string(), c.map_how, c.explain});
    c = StandardClip{};  // free the clip's arrays as we go
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace s2m::indexer
