#pragma once
// Indexing a collection: finds the motion files under the given paths, reads and
// converts them on all cores, and assembles one database. A file that cannot be read
// is reported with its reason and the rest are indexed.

#include <array>
#include <atomic>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/database.h"
#include "indexer/builder.h"

namespace s2m::indexer {

// One motion file and the skeleton it needs (empty for BVH).
struct MotionFile {
  std::filesystem::path motion;
  std::filesystem::path skeleton;
};

struct IndexOptions {
  BuildOptions build;
  core::ResampleParams resample;
  double amc_fps = 120.0;                           // AMC files carry no rate
  int jobs = 0;                                     // worker threads; 0 = all cores
  std::filesystem::path skeleton;                   // ASF for AMC files whose folder has none to pair with
  std::map<std::string, std::string> descriptions;  // clip name -> description; wins over found files
  // Describe clips from the description files (kDescriptionFiles) found next to each
  // motion file or in any folder above it (DescriptionFinder).
  bool find_descriptions = true;
  bool explain = false;  // keep every clip's StandardClip::explain in IndexResult::explained
};

// The files a folder may describe its clips in, in order of precedence.
inline constexpr const char* kDescriptionFiles[] = {"descriptions.txt", "cmu-mocap-index.txt"};

struct Rejected {
  std::string file;
  std::string reason;  // the reader's message, which names file and line
};

struct Progress {
  int files_done = 0;
  int files_total = 0;
  int64_t frames_done = 0;
};

struct IndexResult {
  core::Database database;
  std::vector<Rejected> rejected;
  int64_t frames_read = 0;
  double seconds = 0;               // wall time of reading, converting and resampling
  std::map<std::string, int> maps;  // how each clip's name map was found (ChosenMap::how) -> clips
  struct Note {
    std::string clip;  // the clip's final name
    std::string file;
    std::string text;
  };
  std::vector<Note> notes;  // StandardClip::notes of every clip, in clip order
  struct Explained {
    std::string clip;
    std::string file;
    std::string map_how;
    std::array<std::string, core::kJoints> joints;  // StandardClip::explain
  };
  std::vector<Explained> explained;  // every clip's, in clip order, when IndexOptions::explain
};

// Expands files and folders (recursively) into motion files, pairing each AMC with the
// ASF of its folder: the only ASF there, else "<subject>.asf" for "<subject>_<trial>.amc",
// else options.skeleton. Files that cannot be paired go to `rejected`. Sorted by path.
std::vector<MotionFile> find_motion_files(const std::vector<std::filesystem::path>& paths, const IndexOptions& options,
                                          std::vector<Rejected>& rejected);

// Reads "<clip><TAB><description>" lines (CMU's cmu-mocap-index.txt is such a file);
// lines without a tab are ignored.
std::map<std::string, std::string> read_descriptions(const std::filesystem::path& path);

// Finds descriptions of clips in the description files of folders: the folder of a
// motion file first, then each folder above it up to the root of the filesystem (the
// path made absolute first), so CMU's cmu-mocap-index.txt in the folder above cmu/
// describes every trial under it. The nearest folder that describes a clip wins;
// within a folder, descriptions.txt wins over cmu-mocap-index.txt. Each folder is
// read once.
class DescriptionFinder {
 public:
  // The description of clip `name` read from `motion`, or empty.
  std::string find(const std::filesystem::path& motion, const std::string& name);

 private:
  const std::map<std::string, std::string>& folder(const std::filesystem::path& dir);
  std::map<std::filesystem::path, std::map<std::string, std::string>> folders_;
};

// Indexes `files`; `progress` (may be empty) is called from worker threads, serialised.
IndexResult index_files(const std::vector<MotionFile>& files, const IndexOptions& options,
                        const std::function<void(const Progress&)>& progress);

}  // namespace s2m::indexer
