// sketch2mocap: the command line. Each subcommand lives in its own file (commands.h);
// bad input is reported as "error: file:line: message" with exit code 1.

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
  s2m::app::add_engine_commands(app, commands);
  s2m::app::add_eval_command(app, commands);
  s2m::app::add_serve_command(app, commands);
  s2m::app::add_viewer_commands(app, commands);
  CLI11_PARSE(app, argc, argv);
  try {
    for (const auto& c : commands)
      if (c.cli->parsed()) return c.run();
  } catch (const s2m::core::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
