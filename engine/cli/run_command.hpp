#pragma once
// `ptsim run FILE.yaml -o OUT.h5 [--quiet] [--force]`: simulates every initial state of a scenario and
// writes the HDF5 run file (layout: engine/io/run_file.hpp, README). Each run is written and
// flushed as soon as it completes; SIGINT/SIGTERM end the current run within a millisecond
// (RunSimulator::set_stop), write it with status interrupted and the samples it reached, start no
// other and close the file (exit 1).

#include <CLI/CLI.hpp>
#include <memory>
#include <string>

namespace ptsim::cli {

struct RunCommandOptions {
  std::string scenario, output;
  bool quiet = false;
  bool force = false;  // replace an existing output
  std::string command_line;
};

std::shared_ptr<RunCommandOptions> add_run_command(CLI::App& app);
// Exit code: 0 all runs completed (settled or not), 1 some runs failed (solver failure, event
// limit) or the run was interrupted, 2 bad input.
int run_run_command(const RunCommandOptions& options);

}  // namespace ptsim::cli
