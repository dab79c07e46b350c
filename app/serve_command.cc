// `serve`'s command line; the server is libs2m_serve.so (app/serve_library.h,
// serve_run.cc), loaded when the command runs.

#include <memory>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/serve_library.h"
#include "core/shared_library.h"

namespace s2m::app {

const ServeFunctions& serve_functions() {
  static const core::SharedLibrary lib{
      "libs2m_serve.so", "S2M_SERVE_LIBRARY",   "app",
      S2M_SERVE_LIBRARY, "s2m_serve_functions", "the sketch pad's server (cpp-httplib)"};
  return *static_cast<const ServeFunctions*>(core::load_shared_library(lib));
}

void add_serve_command(CLI::App& app, std::vector<Command>& out) {
  auto sa_ptr = std::make_shared<ServeArgs>();
  ServeArgs& sa = *sa_ptr;
  CLI::App* serve = app.add_subcommand(
      "serve", "The sketch pad: draw in the browser, see matching clips after every stroke, blend, download BVH");
  serve
      ->add_option("database", sa.databases,
                   "Database files written by `index`: several are served as one collection, each searched on its "
                   "own and the answers merged (clips are then named K:NAME)")
      ->required();
  serve->add_option("--port", sa.port, "TCP port (0: any free port, printed on start)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  serve
      ->add_option("--host", sa.host,
                   "Address to listen on (0.0.0.0 opens the sketch pad to the network: it answers to the machine's own "
                   "addresses; add its names with --allowed-host)")
      ->capture_default_str();
  serve->add_option("--allowed-host", sa.allowed_hosts,
                    "A Host name to answer besides localhost, 127.0.0.1, [::1] and --host (repeatable): a page of "
                    "another site that points its name at this machine (DNS rebinding) is answered 403");
  serve->add_option("--threads", sa.threads, "Connections served at once")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  serve->add_option("--web", sa.web_dir,
                    "Serve the page from this folder instead of the copy built in (for editing web/)");
  add_engine_flags(serve, sa.engine, true);
  out.push_back({serve, [sa_ptr] { return serve_functions().run(*sa_ptr); }});
}

}  // namespace s2m::app
