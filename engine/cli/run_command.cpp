#include "cli/run_command.hpp"

#include <csignal>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <optional>

#include "cli/exit_codes.hpp"
#include "cli/output_guard.hpp"
#include "cli/run_metadata.hpp"
#include "io/run_file.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"
#include "simulation/seeds.hpp"

namespace ptsim::cli {
namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }


std::string format_vector(const math::Vector& v) {
  std::string s = "[";
  char buf[32];
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.6g", i ? ", " : "", v[i]);
    s += buf;
  }
  return s + "]";
}

}  // namespace

std::shared_ptr<RunCommandOptions> add_run_command(CLI::App& app) {
  auto options = std::make_shared<RunCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Simulate the closed loop of a scenario file for each of its initial states and write an\n"
      "HDF5 file: /scenario, /design, /runs/<i>/{t,x,x_measured,u,r}, /summary (see README).");
  cmd->add_option("scenario", options->scenario, "scenario file (YAML, see scenarios/README.md)")
      ->required();
  cmd->add_option("-o,--output", options->output,
                  "output HDF5 file (must not exist, or pass --force; never the scenario file)")
      ->required();
  cmd->add_flag("--force", options->force, "replace an existing output file");
  cmd->add_flag("-q,--quiet", options->quiet, "do not print the one-line summary of each run");
  return options;
}

int run_run_command(const RunCommandOptions& options) {
  const std::string problem = output_problem(options.output, {options.scenario}, options.force);
  if (!problem.empty()) {
    std::cerr << "ptsim run: " << problem << "\n";
    return kExitBadInput;
  }
  // From here on SIGINT/SIGTERM only set the flag: the set-up (design, simulator) finishes, then
  // the command stops with exit 1 and a message instead of dying by the signal.
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  scenario::Scenario sc;
  simulation::ClosedLoopSpec spec;
  std::unique_ptr<simulation::RunSimulator> simulator;
  try {
    sc = scenario::load_scenario_file(options.scenario);
    spec = scenario::closed_loop_spec(sc);
    // The error estimate of the settling time is on by default for single runs (its cost is one
    // companion run at a tighter tolerance: settling_error_estimate.hpp).
    if (!spec.integrator.error_estimate) spec.integrator.error_estimate = true;
    try {
      simulator = simulation::make_simulator(spec);
    } catch (const math::InputError& e) {
      // The simulators' checks (sampling, delay) name the field, not the file.
      throw math::InputError(options.scenario + ": " + e.what());
    }
  } catch (const math::InputError& e) {
    std::cerr << "ptsim run: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    // closed_loop_spec's messages already start with the file's name.
    const std::string what = e.what();
    std::cerr << "ptsim run: "
              << (what.rfind(options.scenario + ":", 0) == 0 ? "" : options.scenario + ": failed: ")
              << what << "\n";
    return kExitFailure;
  }
  if (g_stop_signal) {
    std::cerr << "ptsim run: interrupted by signal " << g_stop_signal
              << " during the set-up (design); nothing was written\n";
    return kExitFailure;
  }

  const io::RunFileMetadata meta = run_metadata(sc, options.command_line);
  // A signal also ends the run in progress (within ~1 ms: simulator.hpp, kStopPollSubsteps),
  // which is written with status interrupted and the samples it reached.
  simulator->set_stop([] { return g_stop_signal != 0; });

  std::size_t failed = 0, done = 0;
  std::optional<std::size_t> cut;  // the run a signal interrupted
  std::string cut_message;
  try {
    io::RunFileWriter writer(options.output, meta, spec.design, existing_policy(options.force));
    for (std::size_t i = 0; i < sc.initial_states.size(); ++i) {
      if (g_stop_signal) break;
      const auto& x0 = sc.initial_states[i];
      const std::uint64_t seed = simulation::run_seed(sc.seed, i);
      simulation::RunResult res;
      try {
        res = simulator->run(x0, seed);
        simulation::clear_unreached_statistics(res);
      } catch (const math::InputError& e) {
        std::cerr << "ptsim run: " << options.scenario << ": initial_states[" << i
                  << "]: " << e.what() << "\n";
        return kExitBadInput;
      }
      writer.write_run(i, x0, seed, res);
      ++done;
      if (res.status == simulation::RunStatus::interrupted) {
        cut = i;
        cut_message = res.message;
      } else if (!simulation::reached_horizon(res.status)) {
        ++failed;
      }
      if (!options.quiet) {
        std::printf("run %zu: x0 = %s  %s", i, format_vector(x0).c_str(),
                    simulation::to_string(res.status));
        if (res.status == simulation::RunStatus::settled)
          std::printf("  settling_time = %.12f (error estimate %.1e)", res.settling_time,
                      res.settling_time_error_estimate);
        std::printf("  final_residual = %.3e  max|u| = %.4g  steps = %ld", res.final_residual,
                    res.max_abs_u, res.steps);
        if (!res.message.empty()) std::printf("  (%s)", res.message.c_str());
        std::printf("\n");
        std::fflush(stdout);
      }
    }
    writer.close();
  } catch (const std::exception& e) {
    std::cerr << "ptsim run: " << options.output << ": " << e.what() << "\n";
    return kExitFailure;
  }
  if (cut) {
    std::cerr << "ptsim run: interrupted by signal " << g_stop_signal << " in run " << *cut << " ("
              << cut_message << ") after " << *cut << " of " << sc.initial_states.size()
              << " runs; " << options.output << " holds every completed run and run " << *cut
              << " up to there (status interrupted)\n";
    return kExitFailure;
  }
  if (g_stop_signal) {
    std::cerr << "ptsim run: interrupted by signal " << g_stop_signal << " after " << done << " of "
              << sc.initial_states.size() << " runs; " << options.output
              << " holds every completed run\n";
    return kExitFailure;
  }
  if (failed > 0) {
    std::cerr << "ptsim run: " << failed << " of " << sc.initial_states.size()
              << " runs failed (see their status and message in " << options.output << ")\n";
    return kExitFailure;
  }
  if (!options.quiet) std::printf("wrote %s (%zu runs)\n", options.output.c_str(), done);
  return kExitSuccess;
}

}  // namespace ptsim::cli
