#include "viewer/render_library.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <mutex>
#include <string>
#include <vector>

#include "core/error.h"

namespace s2m::viewer {

namespace {

std::filesystem::path program_folder() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

}  // namespace

const RenderFunctions& render_functions() {
  static const RenderFunctions* functions = nullptr;
  static std::string error;
  static std::once_flag once;
  std::call_once(once, [] {
    std::vector<std::string> candidates;
    if (const char* env = std::getenv("S2M_RENDER_LIBRARY"); env != nullptr && *env != '\0') candidates.push_back(env);
    const std::filesystem::path here = program_folder();
    if (!here.empty()) {
      candidates.push_back((here / "libs2m_render.so").string());
      candidates.push_back((here / ".." / "viewer" / "libs2m_render.so").string());
    }
    candidates.push_back(S2M_RENDER_LIBRARY);
    for (const std::string& path : candidates) {
      void* lib = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (lib == nullptr) {
        const char* why = ::dlerror();
        error += "\n  " + path + ": " + (why ? why : "cannot load");
        continue;
      }
      using Entry = const RenderFunctions* (*)();
      auto entry = reinterpret_cast<Entry>(::dlsym(lib, "s2m_render_functions"));
      if (entry == nullptr) {
        error += "\n  " + path + ": no s2m_render_functions";
        continue;
      }
      functions = entry();  // the library stays loaded for the life of the process
      return;
    }
  });
  if (functions == nullptr)
    throw core::InputError("libs2m_render.so", "cannot load the renderers (OpenCV); tried:" + error);
  return *functions;
}

}  // namespace s2m::viewer
