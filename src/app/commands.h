#pragma once
// Every subcommand lives in its own file and registers itself on the root CLI11 app.
// CLI11 parses; main() runs the one subcommand that was given and turns Failures into
// messages and exit codes, so each command returns its exit code and throws for errors.

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace inkpass::app {

struct Subcommand {
  CLI::App* cli = nullptr;
  std::function<int()> run;  // called after parsing when this subcommand was given
};

// Adds --version to a (sub)command.
void add_version_flag(CLI::App& app);

// A CLI11 check that the value is a number in [lo, hi]: NaN never is, and infinities only
// where a bound is one (a typed 1e308 is a mistake, not a scene).
CLI::Validator number_in(double lo, double hi, const std::string& description);

Subcommand add_diff_command(CLI::App& root);
Subcommand add_info_command(CLI::App& root);
Subcommand add_convert_command(CLI::App& root);
Subcommand add_render_command(CLI::App& root);
Subcommand add_comp_command(CLI::App& root);
Subcommand add_validate_command(CLI::App& root);
Subcommand add_nodes_command(CLI::App& root);
Subcommand add_tam_command(CLI::App& root);

}  // namespace inkpass::app
