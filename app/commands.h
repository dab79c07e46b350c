#pragma once
// The subcommands of `sketch2mocap`. Each add_* function registers its subcommands on
// the app and the function that runs one when it was chosen; main() parses, runs and
// turns bad input into "error: file:line: message" with exit code 1.

#include <CLI/CLI.hpp>
#include <functional>
#include <vector>

namespace s2m::app {

struct Command {
  CLI::App* cli;
  std::function<int()> run;
};

void add_index_commands(CLI::App& app, std::vector<Command>& out);   // index, augment
void add_info_command(CLI::App& app, std::vector<Command>& out);     // info
void add_query_command(CLI::App& app, std::vector<Command>& out);    // query
void add_eval_command(CLI::App& app, std::vector<Command>& out);     // eval
void add_serve_command(CLI::App& app, std::vector<Command>& out);    // serve
void add_viewer_commands(CLI::App& app, std::vector<Command>& out);  // blend, render

// Flags of Equations 3.5 and 3.6 that `query` and `eval` share.
void add_curve_weight_flags(CLI::App* cmd, double& weight, double& window);

}  // namespace s2m::app
