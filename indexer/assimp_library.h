#pragma once
// The FBX, glTF and Collada reader (assimp_reader.cc, on assimp) lives in its own shared
// library, libs2m_assimp.so, which the program loads the first time it reads a file of
// those formats: linked in, assimp and what it pulls in (draco, minizip) were about 300
// of the 720 page faults of every command's start, `--version` included (docs/speed-and-scale.md). readers.h
// read_assimp goes through it. Tests link the library directly.

#include <filesystem>
#include <vector>

#include "indexer/raw_clip.h"

namespace s2m::indexer {

struct AssimpFunctions {
  // readers.h read_assimp, as the library implements it.
  std::vector<RawClip> (*read)(const std::filesystem::path& path);
};

// The library's table, loaded on first use (core/shared_library.h: $S2M_ASSIMP_LIBRARY,
// else beside the program or in the build tree). Throws InputError naming
// libs2m_assimp.so and every path tried when it cannot be loaded.
const AssimpFunctions& assimp_functions();

}  // namespace s2m::indexer
