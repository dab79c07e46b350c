#pragma once
// What the fuzz targets and their seeds are made from: data/sample of the source tree
// (S2M_SOURCE_DIR), read once.

#include <filesystem>
#include <string>
#include <string_view>

#include "core/database.h"
#include "indexer/raw_clip.h"

namespace s2m::fuzz {

std::filesystem::path sample_dir();
std::string read_bytes(const std::filesystem::path& path);

// An AMC text cut after its first `frames` frames.
std::string first_frames(std::string_view amc, int frames);

const indexer::RawSkeleton& sample_skeleton();  // data/sample/sample.asf
const indexer::RawClip& short_walk();           // the first 4 frames of walk.amc
const core::Database& sample_database();        // data/sample indexed with the defaults

}  // namespace s2m::fuzz
