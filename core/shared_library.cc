#include "core/shared_library.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <vector>

#include "core/error.h"

namespace s2m::core {

namespace {

std::filesystem::path program_folder() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

struct Loaded {
  const void* table = nullptr;
  std::string error;  // the paths tried and why each failed, when none loaded
};

Loaded load(const SharedLibrary& lib) {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv(lib.env.c_str()); env != nullptr && *env != '\0') {
    candidates.push_back(env);  // the file asked for, and no other
  } else {
    const std::filesystem::path here = program_folder();
    if (!here.empty()) {
      candidates.push_back((here / lib.file).string());
      candidates.push_back((here / ".." / lib.subfolder / lib.file).string());
    }
    candidates.push_back(lib.build_path);
  }
  Loaded out;
  for (const std::string& path : candidates) {
    void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      const char* why = ::dlerror();
      out.error += "\n  " + path + ": " + (why ? why : "cannot load");
      continue;
    }
    using Entry = const void* (*)();
    auto entry = reinterpret_cast<Entry>(::dlsym(handle, lib.entry.c_str()));
    if (entry == nullptr) {
      out.error += "\n  " + path + ": no " + lib.entry;
      continue;
    }
    out.table = entry();  // the library stays loaded for the life of the process
    return out;
  }
  return out;
}

}  // namespace

const void* load_shared_library(const SharedLibrary& lib) {
  static std::mutex mutex;
  static std::map<std::string, Loaded> loaded;  // by file: each is tried once
  std::lock_guard<std::mutex> lock(mutex);
  auto it = loaded.find(lib.file);
  if (it == loaded.end()) it = loaded.emplace(lib.file, load(lib)).first;
  if (it->second.table == nullptr)
    throw InputError(lib.file, "cannot load " + lib.what + "; tried:" + it->second.error);
  return it->second.table;
}

}  // namespace s2m::core
