#pragma once
// `ptsim export IN.h5 --csv OUT.csv [--table runs|summary|cells]`: one table of a run file
// (runs: every run's attributes, summary: /summary) or of a sweep file (runs: /runs with each
// run's cell parameters and message, cells: /cells with /cells/statistics) as CSV, for
// spreadsheets. The columns are those of the Python readers (engine/python/ptsim/readers.py:
// x0_0 ..., eps_settling_1e-03 ..., status by name, rows sorted by index), written by
// engine/python/ptsim_export.py, which this command runs with /usr/bin/python3 (h5py, numpy,
// pandas; fork + execv as `ptsim plot`).

#include <CLI/CLI.hpp>
#include <memory>
#include <string>

namespace ptsim::cli {

struct ExportCommandOptions {
  std::string input;  // run or sweep file
  std::string csv;    // output CSV file
  std::string table;  // empty: runs
};

// <source dir>/engine/python/ptsim_export.py (PTSIM_PYTHON_DIR, fixed at compile time).
const std::string& default_export_script();

// Registers the subcommand on `app`; the returned options are filled when it is parsed.
std::shared_ptr<ExportCommandOptions> add_export_command(CLI::App& app);
// Runs the script and returns its exit code (0 success, 1 failure, 2 bad input: not a ptsim
// file, a table the file does not have). 2 without running anything if the interpreter or the
// script is missing, 1 if the script could not be started or was killed by a signal.
int run_export_command(const ExportCommandOptions& options);

}  // namespace ptsim::cli
