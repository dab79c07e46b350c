#include "indexer/assimp_library.h"

#include "core/shared_library.h"
#include "indexer/readers.h"
#include "indexer/text.h"

namespace s2m::indexer {

const AssimpFunctions& assimp_functions() {
  static const core::SharedLibrary lib{
      "libs2m_assimp.so", "S2M_ASSIMP_LIBRARY",   "indexer",
      S2M_ASSIMP_LIBRARY, "s2m_assimp_functions", "the FBX, glTF and Collada reader (assimp)"};
  return *static_cast<const AssimpFunctions*>(core::load_shared_library(lib));
}

std::vector<RawClip> read_assimp(const std::filesystem::path& path) { return assimp_functions().read(path); }

bool is_assimp_extension(const std::string& ext) {
  const std::string e = lower(ext);
  return e == ".fbx" || e == ".gltf" || e == ".glb" || e == ".dae";
}

}  // namespace s2m::indexer
