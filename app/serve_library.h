#pragma once
// `serve`, the sketch pad's HTTP server (serve_run.cc, app/sketch_pad.h, app/server_api.h
// and the embedded page), lives in its own shared library, libs2m_serve.so, which the
// program loads when `serve` starts: linked in, cpp-httplib and what it needs (OpenSSL,
// brotli) were about 250 of the page faults of every command's start (docs/speed-and-scale.md). Tests, benchmarks and
// the fuzz targets link the library directly.

#include <string>
#include <vector>

#include "app/matching.h"

namespace s2m::app {

struct ServeArgs {
  std::vector<std::string> databases;
  std::string host = "127.0.0.1";
  int port = 8080;
  // Connections served at once: each, idle or slow, holds one (Debian's cpp-httplib has no
  // deadline for a whole request, only per read), so enough that slow clients leave room.
  int threads = 64;
  std::string web_dir;
  std::vector<std::string> allowed_hosts;  // --allowed-host: Host names served besides loopback and --host
  EngineArgs engine;
};

struct ServeFunctions {
  // Binds, listens and serves until SIGINT or SIGTERM; returns the exit code. Throws
  // core::InputError, core::UsageError or std::runtime_error as the commands do.
  int (*run)(const ServeArgs& args);
};

// The library's table, loaded on first use (core/shared_library.h: $S2M_SERVE_LIBRARY,
// else beside the program or in the build tree). Throws InputError naming libs2m_serve.so
// and every path tried when it cannot be loaded.
const ServeFunctions& serve_functions();

}  // namespace s2m::app
