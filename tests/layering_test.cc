// The libraries' arrows go one way (docs/architecture.md): every #include of the source
// tree is checked against the layers, so a file that reaches up (the runtime into the
// accuracy test, matching into ranking) fails here, naming the file and the line.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace s2m::testing {
namespace {

namespace fs = std::filesystem;

// Each folder and the folders its files may include (besides its own).
const std::map<std::string, std::vector<std::string>>& allowed() {
  static const std::map<std::string, std::vector<std::string>> a = {
      {"core", {}},
      {"indexer", {"core"}},
      {"viewer", {"core"}},
      {"engine/sketch", {"core"}},
      {"engine/match", {"core", "engine/sketch"}},
      {"engine/rank", {"core", "engine/sketch", "engine/match"}},
      {"engine/search", {"core", "engine/sketch", "engine/match", "engine/rank"}},
      {"eval", {"core", "engine/sketch", "engine/match", "engine/rank", "engine/search"}},
  };
  return a;
}

// The layer a path of the tree belongs to ("engine/match/cpu/kernel.h" -> "engine/match"), or "".
std::string layer_of(const std::string& path) {
  std::string best;
  for (const auto& [layer, _] : allowed())
    if (path.rfind(layer + "/", 0) == 0 && layer.size() > best.size()) best = layer;
  return best;
}

TEST(LayeringTest, EveryIncludeGoesDownTheLayers) {
  const fs::path root = source_dir();
  const std::regex include(R"re(^\s*#\s*include\s+"([^"]+)")re");
  int files = 0, includes = 0;
  std::string wrong;
  for (const auto& [layer, may] : allowed()) {
    for (const auto& entry : fs::recursive_directory_iterator(root / layer)) {
      const std::string ext = entry.path().extension().string();
      if (!entry.is_regular_file() || (ext != ".h" && ext != ".cc" && ext != ".inc")) continue;
      const std::string file = fs::relative(entry.path(), root).string();
      if (layer_of(file) != layer) continue;  // a deeper layer's own folder
      ++files;
      std::ifstream in(entry.path());
      int line_number = 0;
      for (std::string line; std::getline(in, line);) {
        ++line_number;
        std::smatch m;
        if (!std::regex_search(line, m, include)) continue;
        const std::string target = m[1].str();
        const std::string to = layer_of(target);
        // Only the tree's own headers; generated ones (vulkan_shaders) live in the build.
        if (to.empty()) {
          if (target.find('/') != std::string::npos && fs::exists(root / target))
            wrong += file + ":" + std::to_string(line_number) + " includes " + target + ", outside every layer\n";
          continue;
        }
        ++includes;
        if (to != layer && std::find(may.begin(), may.end(), to) == may.end())
          wrong += file + ":" + std::to_string(line_number) + " (" + layer + ") includes " + target + " (" + to + ")\n";
      }
    }
  }
  EXPECT_EQ(wrong, "");
  EXPECT_GT(files, 100) << "the source tree was not found under " << root;
  EXPECT_GT(includes, 200);
}

}  // namespace
}  // namespace s2m::testing
