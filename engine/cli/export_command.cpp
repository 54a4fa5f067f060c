#include "cli/export_command.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <vector>

#include "cli/exit_codes.hpp"
#include "cli/plot_command.hpp"

#ifndef PTSIM_PYTHON_DIR
#error "PTSIM_PYTHON_DIR (the source tree's engine/python/ directory) must be defined by the build"
#endif

namespace ptsim::cli {

const std::string& default_export_script() {
  static const std::string path = std::string(PTSIM_PYTHON_DIR) + "/ptsim_export.py";
  return path;
}

std::shared_ptr<ExportCommandOptions> add_export_command(CLI::App& app) {
  auto options = std::make_shared<ExportCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "export",
      "Write one table of a run file or a sweep file as CSV: run file: runs (default; every\n"
      "run's attributes) or summary; sweep file: runs (default; with each run's cell parameters)\n"
      "or cells (grid values and per-cell statistics). Columns: x0_0 ..., eps_settling_1e-03 ...,\n"
      "status by name; rows sorted by run index. Runs engine/python/ptsim_export.py with\n"
      "/usr/bin/python3 (h5py, numpy, pandas).");
  cmd->add_option("input", options->input, "HDF5 run file (ptsim run) or sweep file (ptsim sweep)")
      ->required();
  cmd->add_option("--csv", options->csv, "output CSV file (created or overwritten)")->required();
  cmd->add_option("--table", options->table, "runs (default), summary (run file), cells (sweep file)")
      ->check(CLI::IsMember({"runs", "summary", "cells"}));
  return options;
}

int run_export_command(const ExportCommandOptions& options) {
  const std::string& python = default_python();
  const std::string& script = default_export_script();
  for (const std::string* file : {&python, &script}) {
    if (::access(file->c_str(), file == &python ? X_OK : R_OK) != 0) {
      std::cerr << "ptsim export: " << *file << ": " << std::strerror(errno)
                << " (the export needs /usr/bin/python3 with h5py, numpy and pandas and the "
                   "source tree this ptsim was built from: bash tools/setup)\n";
      return kExitBadInput;
    }
  }
  std::vector<std::string> args = {python, script, "--csv", options.csv};
  if (!options.table.empty()) {
    args.push_back("--table");
    args.push_back(options.table);
  }
  args.push_back("--");  // the input is positional even if it starts with '-'
  args.push_back(options.input);

  int error = 0;
  const int status = spawn_and_wait(args, error);
  if (status < 0) {
    std::cerr << "ptsim export: cannot run " << python << " " << script << ": "
              << std::strerror(error) << "\n";
    return kExitFailure;
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  std::cerr << "ptsim export: " << script << " was killed by signal "
            << (WIFSIGNALED(status) ? WTERMSIG(status) : 0) << "\n";
  return kExitFailure;
}

}  // namespace ptsim::cli
