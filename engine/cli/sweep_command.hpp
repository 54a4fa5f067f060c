#pragma once
// `ptsim sweep FILE.yaml -o OUT.h5 [--threads N] [--chunk-size C] [--resume] [--quiet]
//  [--progress-interval S] [--force]`: the Monte Carlo sweep of the scenario's `sweep:` block
// (scenarios/README.md) into a sweep file (engine/io/sweep_file.hpp). All cores by default;
// under `mpirun -np K` (built with PTSIM_WITH_MPI) the ranks split the chunks and rank 0 writes.
// Rows are written and flushed chunk by chunk; SIGINT/SIGTERM stop at once (the runs in progress
// end within a millisecond, RunSimulator::set_stop, and with the chunks being computed are
// dropped) with every completed chunk written, the statistics of what is there and
// the file closed; --resume runs exactly the missing runs of OUT.h5.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <memory>
#include <string>

namespace ptsim::cli {

struct SweepCommandOptions {
  std::string scenario, output;
  unsigned threads = 0;             // 0: every core (std::thread::hardware_concurrency)
  std::uint64_t chunk_size = 256;   // runs per chunk
  bool resume = false, quiet = false;
  bool force = false;               // replace an existing output (not with --resume)
  double progress_interval = 10;    // seconds between progress lines when stderr is not a terminal
  std::string command_line;
};

std::shared_ptr<SweepCommandOptions> add_sweep_command(CLI::App& app);
// Exit code: 0 every run completed (settled or not), 1 some runs failed ("N of M runs failed"),
// the sweep was interrupted, or the file could not be written; 2 bad input (scenario, no sweep
// block, a cell the simulator rejects, --resume of a file written for another scenario text).
int run_sweep_command(const SweepCommandOptions& options);

}  // namespace ptsim::cli
