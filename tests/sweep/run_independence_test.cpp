// A run depends on its own data only (spec, x0, seed), also on plants other than the paper's
// oscillator and in the phases after the polar one: the physical phase (its configured
// integrator, and the BDF memory a noisy run of lin or tv switches to, Simulator's
// stiff_integrator_), the linear phase (lin, and tv after its freeze) and the polar phase's BDF
// under an unmatched disturbance. A Simulator is reused for every run of a cell that one thread
// meets, so whatever of an earlier run survives in one of these (a solver memory re-initialised
// instead of created, a cache) makes a sweep's rows depend on the thread count.
//
// The ground truth is the run computed alone on a fresh simulator: the same run after other runs
// (in index order and in reverse) must be bitwise equal to it (every output sample, steps,
// evaluations), and the sweep's rows bitwise equal for 1, 2 and 3 threads. The conditions are
// those that reach these phases: nominal, held measurement noise 1e-3 (after T the fast regime
// for ct, the switch to BDF for lin and tv), an unmatched sinusoid 1e-2 sin 5t on every component
// (the polar BDF for ct; the linear phase's oscillator for lin and tv), on a chain (the triple
// integrator), a MIMO plant (the audit's 4x2 plant, unstable) and an unstable oscillator
// (eigenvalues 1 +- 2i), and three plants where a stiff method is in play: the fast-mode plant
// (A = [[-1e4, 1], [0, 0]], where the polar BDF's leftover state showed), the library's stiff plant
// with `method: bdf` (BDF in every phase) and the cart-pole (unstable). rtol 1e-9, horizon 1.5 T
// and a step cap of 30,000 for speed: the property is bitwise, it does not depend on the
// tolerance, and a run stopped by the cap must be reproducible too. Measured (2026-12-24): every
// run bitwise equal in both tests, 6 plants x 16 cells x 3 runs (also with 4 and 12 runs per
// cell), no change to the engine needed.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "sweep/runner.hpp"
#include "sweep_test_scenarios.hpp"

namespace ptsim::sweep {
namespace {

struct PlantCase {
  const char* name;
  std::string A, B, x0;  // x0: the scenario's initial state (the sweep draws its own)
  std::string method = "adams";
};

const PlantCase kPlants[] = {
    {"triple integrator", "[[0, 1, 0], [0, 0, 1], [0, 0, 0]]", "[[0], [0], [1]]", "[1, 0, 0]"},
    {"4x2 plant", "[[0, 1, 0, 0], [2, 0, 1, 0], [0, 0, 0, 1], [1, 0, -3, 0.5]]",
     "[[0, 0], [1, 0], [0, 0], [0, 1]]", "[1, 0, 0, 0]"},
    {"unstable oscillator", "[[1, 2], [-2, 1]]", "[[0], [1]]", "[1, 0]"},
    {"fast-mode plant", "[[-1.0e4, 1], [0, 0]]", "[[0], [1]]", "[1, 0]"},
    {"stiff plant (bdf)", "[[0, 1, 0], [0, -1, 1], [0, 0, -1000]]", "[[0], [0], [1000]]",
     "[1, 0, 0]", "bdf"},
    {"cart-pole", "[[0, 1, 0, 0], [0, 0, -0.981, 0], [0, 0, 0, 1], [0, 0, 21.582, 0]]",
     "[[0], [1], [0], [-2]]", "[0.1, 0, 0.2, 0]"},
};

const char* const kAxes =
    "    controller: [ct, fxt, lin, tv]\n    noise_amplitude: [0, 1.0e-3]\n"
    "    disturbance_amplitude: [0, 1.0e-2]\n";

// The plant's sweep: controller {ct, lin, tv} x condition {nominal, noise, unmatched} as the grid
// (noise and disturbance amplitudes 0 switch them off), `runs` runs per cell.
std::string sweep_text(const PlantCase& p, int runs, const std::string& axes) {
  return "plant:\n  A: " + p.A + "\n  B: " + p.B + "\nT: 1.0\ninitial_states:\n  - " + p.x0 +
         "\nhorizon: 1.5\nintegrator:\n  rtol: 1.0e-9\n  max_steps: 30000\n  method: " + p.method +
         "\n"
         "noise:\n  kind: random\n  amplitude: 1.0e-3\n  period: 0.01\n"
         "disturbance:\n  kind: sinusoid\n  matched: false\n  amplitude: 1.0e-2\n  frequency: 5.0\n"
         "sweep:\n  runs_per_cell: " + std::to_string(runs) +
         "\n  seed: 7\n  initial_state:\n    magnitude: {kind: log_uniform, min: 1.0e-1, max: 1.0e1}\n"
         "  grid:\n" + axes;
}

std::vector<io::SweepRow> rows_with(const Grid& g, unsigned threads) {
  RunnerOptions o;
  o.threads = threads;
  std::vector<io::SweepRow> rows;
  const auto report = run_units(g, make_units({{0, g.total_runs()}}, 2), o,
                                [&](const std::vector<io::SweepRow>& r) { rows.insert(rows.end(), r.begin(), r.end()); });
  EXPECT_EQ(report.runs_written, g.total_runs());
  return rows;
}

bool bitwise_equal(const simulation::RunResult& a, const simulation::RunResult& b) {
  return a.status == b.status && a.steps == b.steps && a.rhs_evaluations == b.rhs_evaluations &&
         a.x.cols() == b.x.cols() && (a.x.array() == b.x.array()).all() &&
         (a.u.array() == b.u.array()).all() && a.message == b.message;
}

// Every cell's runs on one simulator, in index order and in reverse, against each run alone on a
// fresh simulator (with its samples: the trajectory, not only the row's statistics).
TEST(RunIndependence, ARunAfterOtherRunsIsBitwiseTheRunAlone) {
  constexpr int kRuns = 3;
  for (const PlantCase& p : kPlants) {
    const Grid g = testing::grid_of(sweep_text(p, kRuns, kAxes));
    for (std::size_t cell = 0; cell < g.cells(); ++cell) {
      SCOPED_TRACE(std::string(p.name) + ", " + g.describe(cell));
      simulation::ClosedLoopSpec spec = g.spec(cell);
      spec.output.keep_samples = true;
      spec.output.sample_period = 0.01;
      std::vector<simulation::RunResult> alone;
      for (int j = 0; j < kRuns; ++j) {
        const std::uint64_t i = cell * kRuns + j;
        alone.push_back(simulation::make_simulator(spec)->run(g.initial_state(i), g.run_seed(i)));
        // Some runs stop at the step cap (tv under noise or an unmatched q2 before its freeze:
        // README Known limits); they must be bitwise reproducible all the same.
        if (is_failure(alone.back().status))
          std::printf("[ %s, %s ] run %lu: %s\n", p.name, g.describe(cell).c_str(),
                      static_cast<unsigned long>(i), alone.back().message.c_str());
      }
      for (bool reverse : {false, true}) {
        auto shared = simulation::make_simulator(spec);
        for (int k = 0; k < kRuns; ++k) {
          const int j = reverse ? kRuns - 1 - k : k;
          const std::uint64_t i = cell * kRuns + j;
          const simulation::RunResult r = shared->run(g.initial_state(i), g.run_seed(i));
          EXPECT_TRUE(bitwise_equal(r, alone[j]))
              << "run " << i << (reverse ? " (reverse order)" : "") << ": steps " << r.steps
              << " vs " << alone[j].steps << " alone";
        }
      }
    }
  }
}

// The sweep's rows for 1, 2 and 3 threads (units of 2 runs: which simulator computes which run
// depends on the scheduling).
TEST(RunIndependence, SweepRowsAreBitwiseTheSameForOneTwoAndThreeThreads) {
  for (const PlantCase& p : kPlants) {
    SCOPED_TRACE(p.name);
    const Grid g = testing::grid_of(sweep_text(p, 3, kAxes));
    const auto serial = rows_with(g, 1);
    ASSERT_EQ(serial.size(), g.total_runs());
    for (unsigned threads : {2u, 3u}) {
      const auto rows = rows_with(g, threads);
      ASSERT_EQ(rows.size(), serial.size());
      for (std::size_t k = 0; k < rows.size(); ++k)
        EXPECT_EQ(row_difference(serial[k], rows[k]), "")
            << threads << " threads, run " << k << " (" << g.describe(g.cell_of_run(k)) << ")";
    }
  }
}

}  // namespace
}  // namespace ptsim::sweep
