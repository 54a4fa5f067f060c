#pragma once
// `ptsim replay OUT.h5 --run I -o RUN.h5 [--output-sampling uniform|log_to_T] [--quiet] [--force]`:
// re-creates run I of a sweep file from the
// stored scenario text (its cell's spec, its seed run_seed(master, I) and its x0), checks that a
// statistics-only rerun reproduces the stored row bitwise, then reruns it with its trajectory
// (keep_samples) and writes a run file (engine/io/run_file.hpp) with /runs/<I>.
// The trajectory rerun is the same run with dense samples, but NOT bitwise the row: evaluating
// the feedback at the samples moves the controller's warm start of the homogeneous norm, so the
// integration differs at rounding level (e.g. 335 vs 343 steps; the settling time agrees to about
// rtol T), and max_abs_u / final_residual also see the samples. The bitwise check is the first,
// statistics-only rerun; the command prints both comparisons.
// --output-sampling chooses the trajectory's output grid (simulation/output_grid.hpp) instead of
// the stored scenario's output.sampling: log_to_T adds the samples dense near T and the arrival
// instant (continuous delay-free cells only, as for `ptsim run`). The samples do not change the
// run, so the bitwise comparisons hold with either grid.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <memory>
#include <string>

namespace ptsim::cli {

struct ReplayCommandOptions {
  std::string sweep_file, output;
  std::uint64_t run = 0;
  bool quiet = false;
  bool force = false;  // replace an existing output
  std::string output_sampling;  // "uniform" or "log_to_T"; empty: the scenario's output.sampling
  std::string command_line;
};

std::shared_ptr<ReplayCommandOptions> add_replay_command(CLI::App& app);
// Exit code: 0 replayed and identical to the row, 1 the rerun differs from the row (the message
// names the field) or a file error, 2 bad input (not a sweep file, run not in the file).
int run_replay_command(const ReplayCommandOptions& options);

}  // namespace ptsim::cli
