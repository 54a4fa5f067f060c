#include "cli/sweep_command.hpp"

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <sstream>
#include <thread>

#include "cli/exit_codes.hpp"
#include "cli/fatal_signal.hpp"
#include "cli/output_guard.hpp"
#include "cli/run_metadata.hpp"
#include "scenario/scenario_loader.hpp"
#include "sweep/execute.hpp"
#include "sweep/mpi_runner.hpp"
#include "sweep/progress.hpp"
#include "sweep/statistics.hpp"

namespace ptsim::cli {
namespace {

volatile std::sig_atomic_t g_sweep_stop_signal = 0;
// The largest chunk of /runs, in bytes, --chunk-size may ask for: HDF5 holds a chunk whole in
// memory (and caps it at 4 GiB); 256 MiB is 2.1e6 runs of a 2-state row with 3 epsilons,
// 8e5 of a 30-state row: far above any useful chunk (256 by default), far below the machine.
constexpr std::uint64_t kMaxChunkBytes = std::uint64_t{256} << 20;
extern "C" void on_sweep_stop_signal(int sig) { g_sweep_stop_signal = sig; }


// One line per cell: the counts, the median settling time, the settling-time accuracy
// |t_s - T|/T (median, 95 %, max) and, when integrator.error_estimate is on, the estimate / T
// (median, max) and in how many runs it is >= |t_s - T|; the final-residual quantiles.
void print_cells(const sweep::Grid& grid, const std::vector<sweep::CellStatistics>& stats) {
  for (std::size_t c = 0; c < stats.size(); ++c) {
    const auto& s = stats[c];
    const auto& d = s.relative_deviation;  // quantiles 1 5 25 50 75 95 99 %
    const auto& e = s.relative_estimate;
    const auto& r = s.final_residual_quantiles;
    char estimate[160] = "estimate off";
    if (e.count > 0)
      std::snprintf(estimate, sizeof estimate, "estimate/T median %.2e, max %.2e, >= |t_s - T| in %lld of %lld",
                    e.quantiles[3], e.max, static_cast<long long>(s.estimate_bounds),
                    static_cast<long long>(e.count));
    std::printf("cell %zu (%s): %lld runs, %lld settled, %lld not settled, %lld failed; settling "
                "time median %.12g; |t_s - T|/T median %.2e, 95%% %.2e, max %.2e; %s; "
                "final_residual median %.3e, 95%% %.3e\n",
                c, grid.describe(c).c_str(), static_cast<long long>(s.runs),
                static_cast<long long>(s.settled), static_cast<long long>(s.not_settled),
                static_cast<long long>(s.failed), s.settling_time.quantiles[3], d.quantiles[3],
                d.quantiles[5], d.max, estimate, r[3], r[5]);
  }
}

}  // namespace

std::shared_ptr<SweepCommandOptions> add_sweep_command(CLI::App& app) {
  auto options = std::make_shared<SweepCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "sweep",
      "Run the Monte Carlo sweep of a scenario file's `sweep:` block and write an HDF5 sweep file:\n"
      "/scenario, /designs, /cells (grid values, statistics), /runs (one row per run; see\n"
      "engine/io/sweep_file.hpp). Under mpirun the ranks share the runs and rank 0 writes.");
  cmd->add_option("scenario", options->scenario, "scenario file with a sweep block (YAML)")->required();
  cmd->add_option("-o,--output", options->output,
                  "output HDF5 sweep file (must not exist unless --resume or --force)")
      ->required();
  cmd->add_flag("--force", options->force, "replace an existing output file");
  cmd->add_option("-j,--threads", options->threads,
                  "worker threads per process (default and 0: every core; under mpirun the "
                  "machine's cores divided by its ranks)");
  cmd->add_option("--chunk-size", options->chunk_size,
                  "runs per chunk: the unit of writing and flushing (default 256; at most a "
                  "chunk of " + std::to_string(kMaxChunkBytes >> 20) + " MiB of /runs); threads "
                  "and ranks share the work run by run")
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 30));
  cmd->add_flag("--resume", options->resume,
                "continue OUT.h5 (same scenario text): run exactly its missing runs")
      ->excludes("--force");
  cmd->add_flag("-q,--quiet", options->quiet, "no progress and no per-cell summary");
  cmd->add_option("--progress-interval", options->progress_interval,
                  "seconds between progress lines when stderr is not a terminal (default 10)")
      ->check(CLI::PositiveNumber);
  return options;
}

namespace {

// The set-up before anything is written: the output path checked (an existing file only with
// --force or --resume), the scenario and its sweep block read, every cell accepted by the
// simulator, the chunk size within memory. Throws math::InputError saying what is wrong.
std::unique_ptr<sweep::Grid> prepare_sweep(const SweepCommandOptions& options, scenario::Scenario& sc) {
  const std::string problem =
      output_problem(options.output, {options.scenario}, options.force || options.resume);
  if (!problem.empty()) throw math::InputError(problem);
  sc = scenario::load_scenario_file(options.scenario);
  if (!sc.sweep)
    throw math::InputError(options.scenario + ": no sweep block (a `sweep:` mapping with "
                           "runs_per_cell, initial_state, grid; scenarios/README.md)");
  auto grid = std::make_unique<sweep::Grid>(sc);
  for (std::size_t c = 0; c < grid->cells(); ++c) {
    try {
      simulation::make_simulator(grid->spec(c));
    } catch (const math::InputError& e) {
      throw math::InputError(options.scenario + ": sweep cell " + std::to_string(c) + " (" +
                             grid->describe(c) + "): " + e.what());
    }
  }
  // The HDF5 chunk of /runs is allocated whole in memory at its first write (and HDF5 limits a
  // chunk to 4 GiB): refuse a chunk size that would not fit before any work.
  const std::size_t row_bytes = io::sweep_row_bytes(static_cast<std::size_t>(sc.A.rows()),
                                                    sc.output.epsilons.size());
  const std::uint64_t max_chunk = kMaxChunkBytes / row_bytes;
  if (options.chunk_size > max_chunk)
    throw math::InputError("--chunk-size " + std::to_string(options.chunk_size) +
                           ": expected at most " + std::to_string(max_chunk) + " runs (a chunk of "
                           "/runs is held whole in memory; " + std::to_string(row_bytes) +
                           " bytes per run, at most " + std::to_string(kMaxChunkBytes >> 20) +
                           " MiB per chunk)");
  return grid;
}

}  // namespace

int run_sweep_command(const SweepCommandOptions& options) {
  const char* const who = "ptsim sweep: ";
  // Under mpirun (and built with MPI): one rank of K; only rank 0 writes and prints.
  std::unique_ptr<sweep::mpi::Session> mpi;
  if (sweep::mpi::available() && sweep::mpi::launched_by_mpirun()) {
    try {
      mpi = std::make_unique<sweep::mpi::Session>();
    } catch (const std::exception& e) {
      std::cerr << who << e.what() << "\n";
      return kExitFailure;
    }
  }
  const bool root = !mpi || mpi->rank() == 0;
  // From here on SIGINT/SIGTERM only set the flag: the set-up (designs, grid) finishes, then the
  // command stops with exit 1 and a message instead of dying by the signal.
  std::signal(SIGINT, on_sweep_stop_signal);
  std::signal(SIGTERM, on_sweep_stop_signal);
  std::ostringstream error_text;  // printed by rank 0 only
  scenario::Scenario sc;
  std::unique_ptr<sweep::Grid> grid;
  int status = kExitSuccess;
  try {
    grid = prepare_sweep(options, sc);
  } catch (const math::InputError& e) {
    error_text << who << e.what() << "\n";
    status = kExitBadInput;
  } catch (const std::exception& e) {
    error_text << who << options.scenario << ": failed: " << e.what() << "\n";
    status = kExitFailure;
  }
  if (status == kExitSuccess && g_sweep_stop_signal) {
    error_text << who << "interrupted by signal " << g_sweep_stop_signal
               << " during the set-up (designs, grid); nothing was written\n";
    status = kExitFailure;
  }
  if (mpi) status = mpi->max_over_ranks(status);
  if (status != kExitSuccess) {
    if (root) std::cerr << (error_text.str().empty() ? std::string(who) + "failed on another rank\n" : error_text.str());
    return status;
  }

  if (options.resume) report_fatal_signals_while_open(options.output);
  sweep::SweepJob job;
  job.output = options.output;
  job.resume = options.resume;
  job.chunk_size = options.chunk_size;
  // Default: every core, shared between the ranks mpirun started on this machine (two ranks on
  // two cores run one thread each, not two threads each on the same two cores).
  const unsigned ranks_here = mpi ? static_cast<unsigned>(std::max(1, mpi->local_size())) : 1u;
  job.threads = options.threads ? options.threads
                                : std::max(1u, std::thread::hardware_concurrency() / ranks_here);
  job.metadata = run_metadata(sc, options.command_line);
  job.stop = [] { return g_sweep_stop_signal != 0; };
  std::unique_ptr<sweep::Progress> progress;
  job.progress = [&](std::uint64_t before, std::uint64_t done, std::uint64_t total,
                      const sweep::WorkEstimate& work) {
    if (!progress)
      progress = std::make_unique<sweep::Progress>(total, before, options.quiet || !root,
                                                   options.progress_interval);
    progress->update(done, work);
  };

  sweep::SweepOutcome out;
  try {
    out = mpi ? sweep::mpi::execute_sweep_mpi(*grid, job, *mpi) : sweep::execute_sweep(*grid, job);
  } catch (const sweep::mpi::RankAbort& abort) {
    return abort.exit_code;  // rank 0 reported it
  } catch (const math::InputError& e) {
    std::cerr << who << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << who << options.output << ": " << e.what() << "\n";
    return kExitFailure;
  }
  if (progress) progress->finish(out.written);
  if (!root) return out.interrupted || g_sweep_stop_signal ? kExitFailure : out.failed > 0 ? kExitFailure : kExitSuccess;
  if (!options.quiet) print_cells(*grid, out.statistics);
  if (out.interrupted || g_sweep_stop_signal) {
    std::cerr << who << "interrupted by signal " << g_sweep_stop_signal << " with " << out.present << " of "
              << out.total << " runs in " << options.output
              << " (every completed chunk; finish with --resume)\n";
    return kExitFailure;
  }
  if (out.failed > 0) {
    std::cerr << who << out.failed << " of " << out.total
              << " runs failed (see their status and message in " << options.output << " /runs)\n";
    return kExitFailure;
  }
  if (!options.quiet)
    std::printf("wrote %s (%llu runs in %zu cells%s)\n", options.output.c_str(),
                static_cast<unsigned long long>(out.total), grid->cells(),
                options.resume ? (", " + std::to_string(out.written) + " resumed").c_str() : "");
  return kExitSuccess;
}

}  // namespace ptsim::cli
