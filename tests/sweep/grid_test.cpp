// The grid: cell index <-> axis indices round trip (C order, last axis fastest), cell parameters
// and specs carry the axis values, designs once per T, and run -> cell / seed.
#include "sweep/grid.hpp"

#include <gtest/gtest.h>

#include "scenario/scenario_loader.hpp"
#include "simulation/seeds.hpp"
#include "sweep_test_scenarios.hpp"

namespace ptsim::sweep {
namespace {

using testing::grid_of;
using testing::oscillator_header;

const std::string kFullGrid =
    oscillator_header("noise:\n  kind: random\n  amplitude: 0.01\n  period: 0.01\n"
                      "disturbance:\n  kind: sinusoid\n  amplitude: 1.0\n  frequency: 5.0\n") +
    "sweep:\n  runs_per_cell: 3\n  grid:\n"
    "    controller: [ct, fxt, tv]\n    T: [1.0, 2.0]\n    sampling_scheme: [continuous, consistent]\n"
    "    sampling_period: [0.01, 0.02]\n    tau: [0, 0.5]\n    disturbance_amplitude: [0, 1.0]\n"
    "    disturbance_frequency: [5.0, 2.0]\n    noise_amplitude: [0, 1.0e-4, 1.0e-3]\n";

TEST(Grid, CellIndexAndAxisIndicesRoundTripInCOrder) {
  const Grid g = grid_of(kFullGrid);
  const std::vector<std::size_t> sizes{3, 2, 2, 2, 2, 2, 2, 3};
  EXPECT_EQ(g.axis_sizes(), sizes);
  EXPECT_EQ(g.axis_names(), (std::vector<std::string>{"controller", "T", "sampling_scheme",
                                                      "sampling_period", "tau",
                                                      "disturbance_amplitude",
                                                      "disturbance_frequency", "noise_amplitude"}));
  ASSERT_EQ(g.cells(), 3u * 64u * 3u);
  for (std::size_t c = 0; c < g.cells(); ++c) {
    const auto idx = g.axis_indices(c);
    EXPECT_EQ(g.cell_index(idx), c);
    // C order: c = sum idx[a] * prod(sizes[a+1:]).
    std::size_t expected = 0;
    for (std::size_t a = 0; a < sizes.size(); ++a) expected = expected * sizes[a] + idx[a];
    EXPECT_EQ(expected, c);
  }
  EXPECT_EQ(g.axis_indices(1), (std::vector<std::size_t>{0, 0, 0, 0, 0, 0, 0, 1}));  // last fastest
  EXPECT_THROW(g.axis_indices(g.cells()), std::out_of_range);
  EXPECT_THROW(g.cell_index({0, 0, 0, 0, 0, 0, 0, 3}), std::out_of_range);
  EXPECT_EQ(g.total_runs(), g.cells() * 3);
}

TEST(Grid, CellSpecsCarryTheAxisValues) {
  const Grid g = grid_of(kFullGrid);
  ASSERT_EQ(g.designs().size(), 2u);  // one per T
  EXPECT_EQ(g.designs()[1].T, 2.0);
  const std::size_t c = g.cell_index({2, 1, 1, 1, 1, 1, 1, 2});
  const auto p = g.parameters(c);
  EXPECT_EQ(p.controller, "tv");
  EXPECT_EQ(p.T, 2.0);
  EXPECT_EQ(p.design, 1u);
  EXPECT_EQ(p.sampling_scheme, simulation::SamplingScheme::consistent);
  EXPECT_EQ(p.sampling_period, 0.02);
  EXPECT_EQ(p.tau, 0.5);
  EXPECT_EQ(p.disturbance_amplitude, 1.0);
  EXPECT_EQ(p.disturbance_frequency, 2.0);
  EXPECT_EQ(p.noise_amplitude, 1e-3);
  const auto s = g.spec(c);
  EXPECT_EQ(s.controller.kind, control::ControllerKind::tv);
  EXPECT_EQ(s.design.T, 2.0);
  EXPECT_EQ(s.sampling.scheme, simulation::SamplingScheme::consistent);
  EXPECT_EQ(s.sampling.period, 0.02);
  EXPECT_EQ(s.delay.tau, 0.5);
  EXPECT_EQ(s.disturbance.signal.kind, plant::SignalKind::sinusoid);
  EXPECT_EQ(s.disturbance.signal.amplitude[0], 1.0);
  EXPECT_EQ(s.disturbance.signal.frequency, 2.0);
  EXPECT_EQ(s.noise.signal.kind, plant::SignalKind::random);
  EXPECT_EQ(s.noise.signal.amplitude, math::Vector::Constant(2, 1e-3));
  EXPECT_FALSE(s.output.keep_samples);
  // Amplitude 0 switches the signal off; a continuous cell ignores h.
  const auto s0 = g.spec(g.cell_index({0, 0, 0, 1, 0, 0, 0, 0}));
  EXPECT_EQ(s0.noise.signal.kind, plant::SignalKind::zero);
  EXPECT_EQ(s0.disturbance.signal.kind, plant::SignalKind::zero);
  EXPECT_EQ(s0.sampling.scheme, simulation::SamplingScheme::continuous);
  EXPECT_EQ(s0.sampling.period, 0.0);
  EXPECT_EQ(s0.controller.kind, control::ControllerKind::ct);
  EXPECT_EQ(g.describe(c),
            "controller tv, T 2, sampling_scheme consistent, sampling_period 0.02, tau 0.5, "
            "disturbance_amplitude 1, disturbance_frequency 2, noise_amplitude 0.001");
}

TEST(Grid, NoGridIsOneCellOfTheScenario) {
  const Grid g = grid_of(oscillator_header() + "seed: 9\nsweep:\n  runs_per_cell: 5\n");
  EXPECT_EQ(g.cells(), 1u);
  EXPECT_TRUE(g.axis_names().empty());
  EXPECT_EQ(g.master_seed(), 9u);  // the scenario's seed
  EXPECT_EQ(g.describe(0), "the only cell");
  EXPECT_EQ(g.run_seed(4), simulation::run_seed(9, 4));
}

TEST(Grid, RunsAreContiguousBlocksPerCellAndSeedsComeFromTheMasterSeed) {
  const Grid g = grid_of(testing::small_sweep(7));
  EXPECT_EQ(g.master_seed(), 42u);
  EXPECT_EQ(g.cells(), 4u);
  for (std::uint64_t i = 0; i < g.total_runs(); ++i) {
    EXPECT_EQ(g.cell_of_run(i), i / 7);
    EXPECT_EQ(g.run_seed(i), simulation::run_seed(42, i));
  }
}

TEST(Grid, ALinearControllerComesWithItsGain) {
  const Grid g = grid_of(oscillator_header() +
                         "sweep:\n  runs_per_cell: 1\n  grid:\n    controller: [lin, {kind: linear, "
                         "gain: [[-1, -2]]}]\n");
  EXPECT_EQ(g.parameters(0).controller, "lin");
  EXPECT_EQ(g.parameters(1).controller, "linear");
  EXPECT_EQ(g.spec(1).controller.linear_gain, (math::Matrix(1, 2) << -1, -2).finished());
}

}  // namespace
}  // namespace ptsim::sweep

namespace ptsim::sweep {
namespace {

// The integrator axes (accuracy studies): after the signal axes, in the order rtol, atol, method,
// arrival_threshold; the cell's spec carries them, absent axes keep the scenario's values, and a
// value outside its integrator field's range is refused with its position.
TEST(Grid, IntegratorAxesSetTheCellsTolerancesMethodAndArrivalThreshold) {
  const Grid g = grid_of(testing::oscillator_header() +
                         "sweep:\n  runs_per_cell: 1\n  grid:\n    T: [1.0]\n"
                         "    rtol: [1.0e-6, 1.0e-10]\n    method: [adams, bdf]\n"
                         "    arrival_threshold: [1.0e-12, 1.0e-9]\n");
  EXPECT_EQ(g.axis_names(),
            (std::vector<std::string>{"T", "rtol", "method", "arrival_threshold"}));
  const std::size_t c = g.cell_index({0, 1, 1, 0});
  const auto s = g.spec(c);
  EXPECT_EQ(s.integrator.rtol, 1e-10);
  EXPECT_EQ(s.integrator.atol, 1e-13);  // the scenario's (the default)
  EXPECT_EQ(s.integrator.method, simulation::IntegrationMethod::bdf);
  EXPECT_EQ(s.integrator.arrival_threshold, 1e-12);
  const auto p = g.parameters(c);
  EXPECT_EQ(p.rtol, 1e-10);
  EXPECT_EQ(p.atol, 1e-13);
  EXPECT_EQ(p.method, simulation::IntegrationMethod::bdf);
  EXPECT_EQ(g.describe(c), "T 1, rtol 1e-10, method bdf, arrival_threshold 1e-12");
  try {
    grid_of(testing::oscillator_header() + "sweep:\n  runs_per_cell: 1\n  grid:\n    rtol: [2]\n");
    ADD_FAILURE() << "rtol 2 accepted";
  } catch (const math::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sweep.grid.rtol"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ptsim::sweep
