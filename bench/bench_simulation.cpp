// Benchmarks of the delay-free closed-loop simulator (issue: delay-free simulation).
//  * BM_NominalOscillatorRun: one nominal run of the paper's oscillator under u_ct to settling
//    (T = 1, no dense samples), end to end (Simulator::run). Target <= 100 us on one core.
//  * BM_SettlingAccuracyVsRtol/<k>: rtol = 10^-k; counters report the settling-time error
//    |t_s - T| / T and the worst homogeneous trajectory error against the closed form
//    (simulation/nominal_closed_form.hpp) together with steps and right-hand-side evaluations,
//    so one benchmark run gives the error/cost table of the README.
#include <benchmark/benchmark.h>

#include <cmath>

#include "design/paper_example.hpp"
#include "math/dilation.hpp"
#include "simulation/nominal_closed_form.hpp"
#include "simulation/simulator.hpp"

namespace {

using ptsim::math::Matrix;
using ptsim::math::Vector;
namespace sim = ptsim::simulation;

sim::ClosedLoopSpec nominal_spec() {
  sim::ClosedLoopSpec spec;
  spec.design = ptsim::design::paper_oscillator_design(1.0);
  spec.controller.kind = ptsim::control::ControllerKind::ct;
  spec.horizon = 1.5;
  spec.output.keep_samples = false;
  return spec;
}

void BM_NominalOscillatorRun(benchmark::State& state) {
  sim::Simulator simulator(nominal_spec());
  Vector x0(2);
  x0 << 0.2, 0.0;
  double error = 0;
  long steps = 0;
  for (auto _ : state) {
    const auto res = simulator.run(x0, 1);
    error = std::abs(res.settling_time - 1.0);
    steps = res.steps;
    benchmark::DoNotOptimize(res.settling_time);
  }
  state.counters["settling_error"] = error;
  state.counters["steps"] = static_cast<double>(steps);
}
BENCHMARK(BM_NominalOscillatorRun)->Unit(benchmark::kMicrosecond);

void BM_SettlingAccuracyVsRtol(benchmark::State& state) {
  auto spec = nominal_spec();
  spec.integrator.rtol = std::pow(10.0, -static_cast<double>(state.range(0)));
  spec.integrator.atol = spec.integrator.rtol * 1e-2;
  spec.output.keep_samples = true;
  spec.output.sample_period = 0.01;
  sim::Simulator simulator(spec);
  Vector x0(2);
  x0 << 0.2, 0.0;
  sim::RunResult res;
  for (auto _ : state) {
    res = simulator.run(x0, 1);
    benchmark::DoNotOptimize(res.settling_time);
  }
  const ptsim::math::Dilation dil(spec.design.Gd);
  const double n0 = std::sqrt(x0.dot(spec.design.PT * x0));
  double worst = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    const double t = res.t[k];
    if (t >= 1.0) continue;
    const Vector e = dil.matrix(-std::log(1.0 - t)) *
                     (res.x.col(k) - sim::nominal_closed_form(spec.design, x0, t));
    worst = std::max(worst, std::sqrt(e.dot(spec.design.PT * e)) / n0);
  }
  state.counters["rtol"] = spec.integrator.rtol;
  state.counters["settling_error"] = std::abs(res.settling_time - 1.0);
  state.counters["trajectory_error"] = worst;
  state.counters["steps"] = static_cast<double>(res.steps);
  state.counters["rhs_evals"] = static_cast<double>(res.rhs_evaluations);
}
BENCHMARK(BM_SettlingAccuracyVsRtol)->DenseRange(6, 13, 1)->Unit(benchmark::kMicrosecond);

}  // namespace
