#pragma once
// `ptsim plot IN [-o DIR] [--pdf]`: figures of a run file (HDF5) or of a BM_SettlingAccuracyVsRtol
// benchmark JSON file, drawn by tools/ptsim_plot.py, which this command runs with
// /usr/bin/python3 (fork + execv: the arguments reach the script verbatim, no shell).

#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

namespace ptsim::cli {

struct PlotCommandOptions {
  std::string input;       // run file or benchmark JSON
  std::string output_dir;  // empty: the script's default (the directory of the input)
  bool pdf = false;
  // The interpreter and the script; empty means the defaults below (tests may override them).
  std::string python;
  std::string script;
};

// /usr/bin/python3: the system interpreter, which has numpy, h5py and matplotlib (tools/setup).
const std::string& default_python();
// <source dir>/tools/ptsim_plot.py (PTSIM_TOOLS_DIR, fixed at compile time).
const std::string& default_plot_script();

// Runs args[0] with args (no shell, no PATH search) and waits for it. Returns its exit status
// as from waitpid, or -1 with `error` set if it could not be started (errno of fork/execv,
// reported by the child through a close-on-exec pipe). Also used by `ptsim export`.
int spawn_and_wait(const std::vector<std::string>& args, int& error);

// Registers the subcommand on `app`; the returned options are filled when it is parsed.
std::shared_ptr<PlotCommandOptions> add_plot_command(CLI::App& app);
// Runs the script and returns its exit code (0 success, 1 failure, 2 bad input). Returns 2
// without running anything if the interpreter or the script is missing, 1 if the script could
// not be started or was killed by a signal.
int run_plot_command(const PlotCommandOptions& options);

}  // namespace ptsim::cli
