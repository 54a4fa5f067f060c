#pragma once
// `ptsim design --A "0 1; -1 0" --B "0; 1" --T 1 [--json]`: the gains of Theorem 1 and their
// certificate for a controllable pair (A, B).

#include <CLI/CLI.hpp>
#include <memory>

namespace ptsim::cli {

struct DesignCommandOptions {
  std::string A, B;
  double T = 1.0;
  bool json = false;
};

// Registers the subcommand on `app`; the returned options are filled when it is parsed.
std::shared_ptr<DesignCommandOptions> add_design_command(CLI::App& app);
// Runs it; returns the process exit code (see exit_codes.hpp).
int run_design_command(const DesignCommandOptions& options);

}  // namespace ptsim::cli
