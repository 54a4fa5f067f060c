#include "cli/replay_command.hpp"

#include <cstdio>
#include <cstring>
#include <ctime>
#include <iostream>

#include "cli/exit_codes.hpp"
#include "cli/fatal_signal.hpp"
#include "cli/output_guard.hpp"
#include "cli/run_metadata.hpp"
#include "io/run_file.hpp"
#include "io/sweep_file.hpp"
#include "scenario/scenario_loader.hpp"
#include "sweep/grid.hpp"
#include "sweep/runner.hpp"

namespace ptsim::cli {
namespace {


// The position of run `index` in the file's /runs table, or rows() if absent.
std::uint64_t find_row(const io::SweepFile& file, std::uint64_t index) {
  constexpr std::uint64_t kBlock = 65536;
  for (std::uint64_t b = 0; b < file.rows(); b += kBlock) {
    const auto rows = file.read_summaries(b, std::min(kBlock, file.rows() - b));
    for (std::size_t k = 0; k < rows.size(); ++k)
      if (rows[k].index == index) return b + k;
  }
  return file.rows();
}

}  // namespace

std::shared_ptr<ReplayCommandOptions> add_replay_command(CLI::App& app) {
  auto options = std::make_shared<ReplayCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "Re-run one run of a sweep file alone, check it reproduces its row bitwise, and write it\n"
      "with its full trajectory as a run file (the layout of `ptsim run`).");
  cmd->add_option("sweep_file", options->sweep_file, "HDF5 sweep file written by ptsim sweep")->required();
  cmd->add_option("--run", options->run, "the run's index (the /runs index column)")
      ->required()
      ->check(CLI::Validator(
          [](std::string& text) {
            return text.empty() || text[0] == '-' ? "expected a run index >= 0, got " + text
                                                  : std::string();
          },
          "INDEX"));
  cmd->add_option("-o,--output", options->output,
                  "output HDF5 run file (must not exist, or pass --force; never the sweep file)")
      ->required();
  cmd->add_option("--output-sampling", options->output_sampling,
                  "output grid of the trajectory: uniform, or log_to_T (samples dense near T and the "
                  "arrival instant; continuous delay-free cells); default: the scenario's "
                  "output.sampling")
      ->check(CLI::IsMember({"uniform", "log_to_T"}));
  cmd->add_flag("--force", options->force, "replace an existing output file");
  cmd->add_flag("-q,--quiet", options->quiet, "do not print the run's summary line");
  return options;
}

int run_replay_command(const ReplayCommandOptions& options) {
  const char* const who = "ptsim replay: ";
  const std::uint64_t I = options.run;
  const std::string problem = output_problem(options.output, {options.sweep_file}, options.force);
  if (!problem.empty()) {
    std::cerr << who << problem << "\n";
    return kExitBadInput;
  }
  report_fatal_signals_while_open(options.sweep_file);
  std::unique_ptr<sweep::Grid> grid;
  io::SweepRow stored;
  io::RunFileMetadata meta;
  try {
    const io::SweepFile file = io::SweepFile::open(options.sweep_file, false);
    const scenario::Scenario sc =
        scenario::load_scenario_text(file.scenario_attribute("yaml"), file.scenario_attribute("path"));
    meta = run_metadata(sc, options.command_line);
    if (!sc.sweep) throw math::InputError(options.sweep_file + ": the stored scenario has no sweep block");
    grid = std::make_unique<sweep::Grid>(sc);
    if (I >= grid->total_runs())
      throw math::InputError(options.sweep_file + ": --run " + std::to_string(I) +
                             ": the sweep has runs 0.." + std::to_string(grid->total_runs() - 1));
    const std::uint64_t pos = find_row(file, I);
    if (pos == file.rows())
      throw math::InputError(options.sweep_file + ": run " + std::to_string(I) +
                             " is not in /runs (not computed yet: finish the sweep with --resume)");
    stored = file.read_rows(pos, 1).front();
  } catch (const math::InputError& e) {
    std::cerr << who << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << who << options.sweep_file << ": " << e.what() << "\n";
    return kExitFailure;
  }

  try {
    const std::size_t cell = grid->cell_of_run(I);
    simulation::ClosedLoopSpec spec = grid->spec(cell);
    // 1. The statistics-only run, exactly as the sweep ran it: must give the stored row.
    auto simulator = simulation::make_simulator(spec);
    const io::SweepRow again = sweep::simulate_row(*grid, *simulator, I);
    const std::string diff = sweep::row_difference(again, stored);
    // 2. The same run with its trajectory, on the grid asked for.
    spec.output.keep_samples = true;
    if (!options.output_sampling.empty())
      spec.output.sampling = options.output_sampling == "log_to_T"
                                 ? simulation::OutputSampling::log_to_T
                                 : simulation::OutputSampling::uniform;
    simulation::RunResult r = simulation::make_simulator(spec)->run(again.x0, again.seed);
    simulation::clear_unreached_statistics(r);

    io::RunFileWriter writer(options.output, meta, spec.design, existing_policy(options.force));
    writer.write_run(I, again.x0, again.seed, r);
    writer.close();
    if (!options.quiet) {
      std::printf("run %llu (cell %zu: %s): seed %llu  %s", static_cast<unsigned long long>(I), cell,
                  grid->describe(cell).c_str(), static_cast<unsigned long long>(again.seed),
                  simulation::to_string(r.status));
      if (r.status == simulation::RunStatus::settled)
        std::printf("  settling_time = %.12f", r.settling_time);
      std::printf("  steps = %ld\n", r.steps);
      if (diff.empty()) {
        const bool same = r.steps == stored.steps &&
                          std::memcmp(&r.settling_time, &stored.settling_time, sizeof(double)) == 0 &&
                          std::memcmp(&r.final_residual, &stored.final_residual, sizeof(double)) == 0;
        if (same) {
          std::printf("statistics-only rerun identical to the sweep row (bitwise); trajectory "
                      "rerun identical to the row (bitwise); wrote %s\n", options.output.c_str());
        } else {
          std::printf("statistics-only rerun identical to the sweep row (bitwise); trajectory "
                      "rerun: settling time %+.3e from the row, steps %+ld; wrote %s\n",
                      r.settling_time - stored.settling_time, r.steps - stored.steps,
                      options.output.c_str());
        }
      }
    }
    if (!diff.empty()) {
      std::cerr << who << options.sweep_file << ": run " << I << ": the rerun differs from the "
                << "stored row in " << diff << " (another build or platform?); wrote "
                << options.output << " anyway\n";
      return kExitFailure;
    }
  } catch (const math::InputError& e) {
    std::cerr << who << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << who << options.output << ": " << e.what() << "\n";
    return kExitFailure;
  }
  return kExitSuccess;
}

}  // namespace ptsim::cli
