// sketch2mocap: the command line. Each subcommand lives in its own file (commands.h).
// Exit codes, the same for every command: 0 success (--help and --version too); 1 bad
// input or a failure, reported as "error: file:line: message" (a file missing, unreadable
// or malformed, a clip it lacks, no Vulkan device for --backend vulkan, a port in use);
// 2 a usage error: the command line is wrong whatever the files hold (CLI11's own errors:
// an unknown command or flag, a missing argument, a value of the wrong type or out of
// range; and core::UsageError from the commands' own checks of their flags).

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "app/commands.h"
#include "core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"sketch2mocap: find motion capture by drawing a stick figure"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "sketch2mocap 0.1.0");
  std::vector<s2m::app::Command> commands;
  s2m::app::add_index_commands(app, commands);
  s2m::app::add_info_command(app, commands);
  s2m::app::add_query_command(app, commands);
  s2m::app::add_eval_command(app, commands);
  s2m::app::add_serve_command(app, commands);
  s2m::app::add_viewer_commands(app, commands);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version arrive as ParseErrors whose exit code is 0.
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    for (const auto& c : commands)
      if (c.cli->parsed()) return c.run();
  } catch (const s2m::core::UsageError& e) {
    std::fprintf(stderr, "error: %s\nRun with --help for more information.\n", e.what());
    return 2;
  } catch (const s2m::core::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
