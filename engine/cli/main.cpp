// ptsim: command-line front end. Each subcommand lives in its own file (design_command.cpp, ...).
#include <CLI/CLI.hpp>
#include <iostream>

#include "cli/design_command.hpp"
#include "cli/exit_codes.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "ptsim " PTSIM_VERSION " (" PTSIM_GIT_REVISION
      "): prescribed-time stabilization by static feedback\n"
      "(Polyakov & Krstic): gain design, closed-loop simulation, Monte Carlo studies."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "ptsim " PTSIM_VERSION " (" PTSIM_GIT_REVISION ")");
  auto design = ptsim::cli::add_design_command(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);  // --help, --version
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return ptsim::cli::kExitBadInput;
  }
  if (app.got_subcommand("design")) return ptsim::cli::run_design_command(*design);
  return ptsim::cli::kExitBadInput;
}
