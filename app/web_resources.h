#pragma once
// The sketch pad's page (web/), embedded at build time by cmake/embed_files.cmake into
// libs2m_serve.so (app/serve_library.h), so `serve` needs no files on disk.

#include <span>
#include <string_view>

namespace s2m::app {

struct EmbeddedFile {
  std::string_view path;   // relative to web/, e.g. "app.js"
  std::string_view bytes;  // the file's contents
};

// Every file of web/, in the order CMake globbed them.
std::span<const EmbeddedFile> web_resources();

}  // namespace s2m::app
