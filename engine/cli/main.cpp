// ptsim: command-line front end. Each subcommand lives in its own file (design_command.cpp, ...).
#include <CLI/CLI.hpp>
#include <iostream>

#include "cli/design_command.hpp"
#include "cli/exit_codes.hpp"
#include "cli/export_command.hpp"
#include "ptsim_git_revision.hpp"
#include "cli/plot_command.hpp"
#include "cli/replay_command.hpp"
#include "cli/run_command.hpp"
#include "cli/sweep_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "ptsim " PTSIM_VERSION " (" PTSIM_GIT_REVISION
      "): prescribed-time stabilization by static feedback\n"
      "(Polyakov & Krstic): gain design, closed-loop simulation, Monte Carlo studies."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "ptsim " PTSIM_VERSION " (" PTSIM_GIT_REVISION ")");
  auto design = ptsim::cli::add_design_command(app);
  auto run = ptsim::cli::add_run_command(app);
  auto plot = ptsim::cli::add_plot_command(app);
  auto sweep = ptsim::cli::add_sweep_command(app);
  auto replay = ptsim::cli::add_replay_command(app);
  auto export_cmd = ptsim::cli::add_export_command(app);
  for (int i = 0; i < argc; ++i) run->command_line += (i ? " " : "") + std::string(argv[i]);
  sweep->command_line = replay->command_line = run->command_line;

  // CLI11 reports a misspelt subcommand as "A subcommand is required": name it instead.
  const auto is_subcommand = [&app](const std::string& name) {
    for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
      if (sub->check_name(name)) return true;
    return false;
  };
  if (argc > 1 && argv[1][0] != '-' && !is_subcommand(argv[1])) {
    std::cerr << "ptsim: unknown subcommand '" << argv[1]
              << "' (expected one of design, run, plot, sweep, replay; see ptsim --help)\n";
    return ptsim::cli::kExitBadInput;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);  // --help, --version
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return ptsim::cli::kExitBadInput;
  }
  if (app.got_subcommand("design")) return ptsim::cli::run_design_command(*design);
  if (app.got_subcommand("run")) return ptsim::cli::run_run_command(*run);
  if (app.got_subcommand("plot")) return ptsim::cli::run_plot_command(*plot);
  if (app.got_subcommand("sweep")) return ptsim::cli::run_sweep_command(*sweep);
  if (app.got_subcommand("replay")) return ptsim::cli::run_replay_command(*replay);
  if (app.got_subcommand("export")) return ptsim::cli::run_export_command(*export_cmd);
  return ptsim::cli::kExitBadInput;
}
