// Benchmarks of the delay-free closed-loop simulator.
//  * BM_NominalOscillatorRun/<frame>: one nominal run of the paper's oscillator under u_ct to
//    settling (T = 1, no dense samples), end to end (Simulator::run), with the polar phase in the
//    rotating frame (arg 0, the default; rotating_frame.hpp) and in the fixed frame (arg 1, the
//    method before it), so that one benchmark run gives their ratio; counters: steps, the
//    settling error, max_abs_u (its search inside steps, simulator.cpp record_control_inside_step,
//    is part of the cost).
//  * BM_ContinuousRun/<case>/<frame>: other continuous runs in both frames (the frame option;
//    runs with a disturbance use the fixed frame whatever is set, so their two rows are the same
//    method): 0 fxt from x0 = (0.2, 0) (||x0|| < 1: c = 1, settling before T), 1 fxt from
//    (3, 1), 2 pt from (0.2, 0), 3 ct under the matched B sin(5t) from (0.7, 0) (the paper's
//    figure), 4 the triple integrator (engine design) under ct, 5 the cart-pole (n = 4, engine
//    design) under ct, 6 the ten-integrator chain (engine design, x0 = e_1) under ct (its eigenbasis
//    is ill-conditioned in xi: the rotating frame's psi basis, rotating_frame.hpp); counters:
//    steps, the settling time.
//  * BM_MatchedDisturbanceRun/<0|1|2>: BM_ContinuousRun/3 by the method before issue 17's work on
//    it (0: the polar tolerances relative to the state, NVECTOR_SERIAL's vector operations), by
//    today's (1, the defaults: tolerances graded by the state, the tail in closed form, the compact
//    vector operations of integrator.cpp), and with the tolerances before on the compact
//    operations (2): /0 over /1 is issue 17's gain for matched disturbances, /0 over /2 the share
//    of the vector operations (which every CVODE run gets).
//  * BM_UnmatchedDisturbanceRun/<case>: runs under an unmatched sinusoid to the horizon 2 T
//    (simulator.cpp, "Unmatched disturbances near the origin"): 0 the paper's oscillator from
//    (0.2, 0) under u_ct, q2 = 1e-3 sin 5t on both components; 1 the 4x2 plant (engine design)
//    from (0.3, -0.2, 0.1, 0.4) under u_ct, q2 = 0.01 ||x0|| sin 5t on every component. Counters:
//    steps and the final residual (both stopped at the step limit or took ~130,000 steps before).
//  * BM_SampledConsistentRun/<0|1>: the same run with sampled-data control (h = 0.01, consistent
//    scheme, exact ZOH), delay-free and with tau = 0.5 (sampled predictor).
//  * BM_SampledCartPoleRun/<0|100>: a consistent sampled run on the cart-pole (n = 4, unstable,
//    the engine's design), default landing and landing_samples = 100.
//  * BM_DelayedRun: the same run with an input delay tau = 0.5 (continuous predictor loop,
//    delayed_simulator.hpp) to the horizon 2; its ratio to BM_NominalOscillatorRun is the cost of
//    the delay.
//  * BM_CvodeBaselineRotation: the irreducible part of that run: CVODE (same settings, same
//    sigma span to r = 1e-12) on the nominal loop's exact sigma-dynamics written out by hand,
//    theta' = M theta, rho' = -1, tau' = e^rho, with no controller, norm or event. The ratio
//    NominalOscillatorRun / CvodeBaselineRotation is what the engine adds on top of CVODE.
//  * BM_PhysicalTimeRun: the same nominal run integrated the plain way, for comparison with the
//    regularised mode: CVODE in physical time t on x' = A x + B u_ct(x) (in the eigenbasis of
//    G_d, pure relative error control, atol 1e-300) up to t = T (1 - 1e-12), i.e. the same
//    r = 1e-12. Counters: steps, and the error of r at the end against the exact 1 - t/T.
//  * BM_SettlingAccuracyVsRtol/<k>/<frame>: rtol = 10^-k, frame as above; counters report the settling-time error
//    |t_s - T| / T, its error estimate (settling_error_estimate.hpp) and the worst homogeneous trajectory error against the closed form
//    (simulation/nominal_closed_form.hpp) together with steps and right-hand-side evaluations,
//    so one benchmark run gives the error/cost table of bench/README.md.
// Note: benchmark::DoNotOptimize is applied to whole structs, not to one double member: with
// Google Benchmark 1.7.1 and GCC 12, DoNotOptimize(res.settling_time) on a double was seen to
// corrupt the value read back afterwards (its "+m,r" in/out constraint), giving nonsense counters.
#include <benchmark/benchmark.h>

#include <cmath>

#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "math/dilation.hpp"
#include "control/controller.hpp"
#include "simulation/cvode_integrator.hpp"
#include "simulation/delayed_simulator.hpp"
#include "simulation/homogeneous_coordinates.hpp"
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

sim::IntegrationFrame frame_arg(const benchmark::State& state, int k) {
  return state.range(k) == 0 ? sim::IntegrationFrame::rotating : sim::IntegrationFrame::fixed;
}

void BM_NominalOscillatorRun(benchmark::State& state) {
  auto spec = nominal_spec();
  spec.integrator.frame = frame_arg(state, 0);
  sim::Simulator simulator(spec);
  Vector x0(2);
  x0 << 0.2, 0.0;
  double error = 0, max_abs_u = 0;
  long steps = 0;
  for (auto _ : state) {
    const auto res = simulator.run(x0, 1);
    error = std::abs(res.settling_time - 1.0);
    max_abs_u = res.max_abs_u;
    steps = res.steps;
    benchmark::DoNotOptimize(res);  // the whole struct: a memory operand (see the note above)
  }
  state.counters["settling_error"] = error;
  state.counters["steps"] = static_cast<double>(steps);
  // The peak of |u| is 1.4210536 (both frames find it inside their steps; at step ends alone the
  // fixed frame reported 1.42039).
  state.counters["max_abs_u"] = max_abs_u;
}
BENCHMARK(BM_NominalOscillatorRun)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

Matrix cart_pole_A() {
  const double M = 1.0, m = 0.1, l = 0.5, g = 9.81;
  Matrix A = Matrix::Zero(4, 4);
  A(0, 1) = 1;
  A(1, 2) = -m * g / M;
  A(2, 3) = 1;
  A(3, 2) = (M + m) * g / (M * l);
  return A;
}

Matrix cart_pole_B() {
  const double M = 1.0, l = 0.5;
  Matrix B = Matrix::Zero(4, 1);
  B(1, 0) = 1 / M;
  B(3, 0) = -1 / (M * l);
  return B;
}

// The paper's matched-disturbance case (fig:pert_matched_07): u_ct under B sin 5t, horizon 2.
sim::ClosedLoopSpec matched_disturbance_spec() {
  auto spec = nominal_spec();
  spec.horizon = 2.0;
  spec.disturbance.matched = true;
  spec.disturbance.signal.kind = ptsim::plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Constant(1, 1.0);
  spec.disturbance.signal.frequency = 5.0;
  return spec;
}

// The timed loop: runs from x0 (seed 1); the last result.
sim::RunResult timed_runs(benchmark::State& state, sim::Simulator& simulator, const Vector& x0) {
  sim::RunResult res;
  for (auto _ : state) {
    res = simulator.run(x0, 1);
    benchmark::DoNotOptimize(res);  // the whole struct: a memory operand (see the note above)
  }
  return res;
}

void BM_ContinuousRun(benchmark::State& state) {
  auto spec = nominal_spec();
  spec.horizon = 2.0;
  Vector x0(2);
  x0 << 0.2, 0.0;
  switch (state.range(0)) {
    case 0:
      spec.controller.kind = ptsim::control::ControllerKind::fxt;
      break;
    case 1:
      spec.controller.kind = ptsim::control::ControllerKind::fxt;
      x0 << 3.0, 1.0;
      break;
    case 2:
      spec.controller.kind = ptsim::control::ControllerKind::pt;
      break;
    case 3:
      spec = matched_disturbance_spec();
      x0 << 0.7, 0.0;
      break;
    case 4: {
      Matrix A = Matrix::Zero(3, 3), B = Matrix::Zero(3, 1);
      A(0, 1) = A(1, 2) = 1;
      B(2, 0) = 1;
      spec.design = ptsim::design::design_prescribed_time(A, B, 1.0);
      x0 = Vector::Constant(3, 0.5);
      break;
    }
    case 5:
      spec.design = ptsim::design::design_prescribed_time(cart_pole_A(), cart_pole_B(), 1.0);
      x0.resize(4);
      x0 << 0.1, 0.0, 0.2, 0.0;
      break;
    default: {
      const int n = 10;
      Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, 1);
      for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1;
      B(n - 1, 0) = 1;
      spec.design = ptsim::design::design_prescribed_time(A, B, 1.0);
      x0 = Vector::Unit(n, 0);
    }
  }
  spec.integrator.frame = frame_arg(state, 1);
  sim::Simulator simulator(spec);
  const sim::RunResult res = timed_runs(state, simulator, x0);
  state.counters["settling_time"] = res.settling_time;
  state.counters["steps"] = static_cast<double>(res.steps);
}
BENCHMARK(BM_ContinuousRun)
    ->ArgsProduct({{0, 1, 2, 3, 4, 5, 6}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);

// The matched-disturbance run of BM_ContinuousRun/3 (u_ct, B sin 5t, x0 = (0.7, 0), the paper's
// figure fig:pert_matched_07) with the polar tolerances graded by the state (arg 1, the default;
// simulator.cpp, "The accuracy of disturbed runs"; with them the law's one-step norm,
// kGradedLawError, and the tail in closed form, "The tail of matched-disturbance runs") and rtol
// relative to the polar state throughout (arg 0, integrator.graded_tolerances: false, the method
// before it). Counters: steps, and the
// settling-time error against the independent reference 1.2158023731110 (tools/
// disturbed_reference.py: scipy DOP853 in physical time at rtol 1e-13 and 1e-14, which agree to
// 2.5e-15; tests/simulation/simulator_test.cpp asserts it).
void BM_MatchedDisturbanceRun(benchmark::State& state) {
  constexpr double kReferenceSettlingTime = 1.2158023731110;
  auto spec = matched_disturbance_spec();
  spec.integrator.graded_tolerances = state.range(0) == 1;
  spec.integrator.compact_vector_operations = state.range(0) != 0;
  sim::Simulator simulator(spec);
  Vector x0(2);
  x0 << 0.7, 0.0;
  const sim::RunResult res = timed_runs(state, simulator, x0);
  state.counters["settling_error"] = std::abs(res.settling_time - kReferenceSettlingTime);
  state.counters["steps"] = static_cast<double>(res.steps);
}
BENCHMARK(BM_MatchedDisturbanceRun)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

// Unmatched disturbances (the header's list): the cost of a run that tracks the moving rest point
// and passes through x = 0 at each zero of q2.
void BM_UnmatchedDisturbanceRun(benchmark::State& state) {
  auto spec = nominal_spec();
  spec.horizon = 2.0;
  spec.disturbance.matched = false;
  spec.disturbance.signal.kind = ptsim::plant::SignalKind::sinusoid;
  spec.disturbance.signal.frequency = 5.0;
  Vector x0(2);
  x0 << 0.2, 0.0;
  if (state.range(0) == 1) {
    Matrix A(4, 4), B = Matrix::Zero(4, 2);
    A << 0, 1, 0, 0, 2, 0, 1, 0, 0, 0, 0, 1, 1, 0, -3, 0.5;
    B(1, 0) = B(3, 1) = 1;
    spec.design = ptsim::design::design_prescribed_time(A, B, 1.0);
    x0.resize(4);
    x0 << 0.3, -0.2, 0.1, 0.4;
  }
  spec.disturbance.signal.amplitude =
      Vector::Constant(x0.size(), state.range(0) == 1 ? 0.01 * x0.norm() : 1e-3);
  sim::Simulator simulator(spec);
  const sim::RunResult res = timed_runs(state, simulator, x0);
  state.counters["steps"] = static_cast<double>(res.steps);
  state.counters["final_residual"] = res.final_residual;
}
BENCHMARK(BM_UnmatchedDisturbanceRun)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// The same nominal run with an input delay tau = 0.5 and phi = 0, in continuous time
// (delayed_simulator.hpp: the predictor's delay-free loop, the control history, the plant
// integrated behind it), end to end to the horizon 2 (settling at T + tau = 1.5), no dense
// samples. BM_DelayedRun / BM_NominalOscillatorRun in one benchmark run is the cost of the delay.
// Arg 1: the plant by its closed form per piece of the history (the default); arg 0: by CVODE in
// physical time (DelayedSimulator::set_closed_form_plant(false)); their ratio is the closed form's.
void BM_DelayedRun(benchmark::State& state) {
  auto spec = nominal_spec();
  spec.delay.tau = 0.5;
  spec.horizon = 2.0;
  const auto simulator = std::make_unique<sim::DelayedSimulator>(spec);
  simulator->set_closed_form_plant(state.range(0) != 0);
  Vector x0(2);
  x0 << 0.2, 0.0;
  double error = 0;
  long steps = 0;
  for (auto _ : state) {
    const auto res = simulator->run(x0, 1);
    error = std::abs(res.settling_time - 1.5);
    steps = res.steps;
    benchmark::DoNotOptimize(res);  // the whole struct: a memory operand (see the note above)
  }
  state.counters["settling_error"] = error;
  state.counters["steps"] = static_cast<double>(steps);
}
BENCHMARK(BM_DelayedRun)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

// The same nominal oscillator run (T = 1, horizon 1.5, x0 = (0.2, 0)) with sampled-data control,
// h = 0.01 (the paper's numerical setting): the consistent discretization with the exact ZOH
// plant (sampled_simulator.hpp), delay-free (arg 0) and with the sampled predictor at
// tau = 0.5 = 50 h (arg 1; horizon 2). Compare with BM_NominalOscillatorRun in the same run.
void BM_SampledConsistentRun(benchmark::State& state) {
  auto spec = nominal_spec();
  spec.sampling = {sim::SamplingScheme::consistent, 0.01};
  if (state.range(0) == 1) {
    spec.delay.tau = 0.5;
    spec.horizon = 2.0;
  }
  const auto simulator = sim::make_simulator(spec);
  Vector x0(2);
  x0 << 0.2, 0.0;
  double settling = 0;
  for (auto _ : state) {
    const auto res = simulator->run(x0, 1);
    settling = res.settling_time;
    benchmark::DoNotOptimize(res);
  }
  state.counters["settling_time"] = settling;
}
BENCHMARK(BM_SampledConsistentRun)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// A consistent sampled run on an unstable n = 4 plant: the cart-pole linearised about upright
// (M = 1 kg, m = 0.1 kg, l = 0.5 m, g = 9.81), the engine's design, ct, T = 1, h = 0.01, horizon
// 1.5, x0 = (0.1, 0, 0.2, 0), with the default landing over nn = 4 samples (arg 0) and over
// landing_samples = 100 (arg 100: the whole run is one least-norm landing). The construction (ZOH,
// the least-norm gains of every landing length) is outside the timed loop.
void BM_SampledCartPoleRun(benchmark::State& state) {
  auto spec = nominal_spec();
  spec.design = ptsim::design::design_prescribed_time(cart_pole_A(), cart_pole_B(), 1.0);
  spec.sampling = {sim::SamplingScheme::consistent, 0.01, static_cast<int>(state.range(0))};
  const auto simulator = sim::make_simulator(spec);
  Vector x0(4);
  x0 << 0.1, 0.0, 0.2, 0.0;
  double settling = 0, max_u = 0;
  for (auto _ : state) {
    const auto res = simulator->run(x0, 1);
    settling = res.settling_time;
    max_u = res.max_abs_u;
    benchmark::DoNotOptimize(res);
  }
  state.counters["settling_time"] = settling;
  state.counters["max_abs_u"] = max_u;
}
BENCHMARK(BM_SampledCartPoleRun)->Arg(0)->Arg(100)->Unit(benchmark::kMicrosecond);

// The nominal polar dynamics in sigma, written out: M = A0 + B K + G_d (T = 1) in the plant's
// coordinates (any basis gives the same step sequence up to rounding).
class NominalRotation final : public sim::OdeSystem {
 public:
  explicit NominalRotation(const Matrix& M) : M_(M) {}
  int dimension() const override { return 4; }
  int root_count() const override { return 0; }
  int rhs(double, const double* y, double* dy) override {
    dy[0] = std::exp(y[1]);
    dy[1] = -1.0;
    dy[2] = M_(0, 0) * y[2] + M_(0, 1) * y[3];
    dy[3] = M_(1, 0) * y[2] + M_(1, 1) * y[3];
    return 0;
  }
  int roots(double, const double*, double*) override { return 0; }

 private:
  Matrix M_;
};

void BM_CvodeBaselineRotation(benchmark::State& state) {
  const auto d = ptsim::design::paper_oscillator_design(1.0);
  NominalRotation system(d.A0 + d.B * d.K + d.Gd);
  sim::CvodeSettings settings;
  const sim::IntegratorSettings defaults;
  settings.rtol = defaults.rtol;
  settings.atol.assign(4, defaults.atol);
  sim::CvodeIntegrator integrator(system, settings);
  const double sigma_end = -std::log(defaults.arrival_threshold);
  Vector y0(4);
  y0 << 0.0, 0.0, 0.6, 0.8;
  long steps = 0;
  for (auto _ : state) {
    integrator.reset(0.0, y0);
    while (integrator.s() < sigma_end)
      if (integrator.step(sigma_end) == sim::CvodeIntegrator::Outcome::failure) break;
    steps = integrator.steps();
    benchmark::DoNotOptimize(integrator.y().data());
  }
  state.counters["steps_per_run"] = static_cast<double>(steps) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_CvodeBaselineRotation)->Unit(benchmark::kMicrosecond);

// x' = A x + B u_ct(x) in physical time, in the coordinates of the simulator (G_d diagonal).
class PhysicalTimeLoop final : public sim::OdeSystem {
 public:
  PhysicalTimeLoop(const sim::HomogeneousCoordinates& c, const ptsim::control::Controller& law,
                   ptsim::control::ControllerWorkspace& ws)
      : c_(c), law_(law), ws_(ws), xi_(2), u_(1) {}
  int dimension() const override { return 2; }
  int root_count() const override { return 0; }
  int rhs(double t, const double* y, double* dy) override {
    xi_ << y[0], y[1];
    law_.control(t, xi_, u_, ws_);
    Eigen::Map<Vector>(dy, 2).noalias() = c_.A * xi_ + c_.B * u_;
    return 0;
  }
  int roots(double, const double*, double*) override { return 0; }

 private:
  const sim::HomogeneousCoordinates& c_;
  const ptsim::control::Controller& law_;
  ptsim::control::ControllerWorkspace& ws_;
  Vector xi_, u_;
};

void BM_PhysicalTimeRun(benchmark::State& state) {
  const auto d = ptsim::design::paper_oscillator_design(1.0);
  const auto c = sim::HomogeneousCoordinates::from_design(d);
  ptsim::control::ControllerOptions options;
  options.kind = ptsim::control::ControllerKind::ct;
  auto law = ptsim::control::make_controller(options, c.gains);
  ptsim::control::ControllerWorkspace ws = law->make_workspace();
  PhysicalTimeLoop system(c, *law, ws);
  sim::CvodeSettings settings;
  settings.rtol = sim::IntegratorSettings{}.rtol;
  settings.atol.assign(2, 1e-300);
  sim::CvodeIntegrator integrator(system, settings);
  Vector x0(2);
  x0 << 0.2, 0.0;
  const Vector xi0 = c.Phi_inv * x0;
  const double t_end = 1.0 - 1e-12;
  double r_error = 0;
  long steps = 0;
  bool failed = false;
  for (auto _ : state) {
    law->reset(xi0, ws);
    integrator.reset(0.0, xi0);
    const long before = integrator.steps();
    while (integrator.s() < t_end)
      if (integrator.step(t_end) == sim::CvodeIntegrator::Outcome::failure) {
        failed = true;
        break;
      }
    steps = integrator.steps() - before;
    Vector u(1);
    law->control(integrator.s(), integrator.y(), u, ws);
    r_error = std::abs(ws.normalized_norm - (1.0 - integrator.s())) / (1.0 - integrator.s());
    benchmark::DoNotOptimize(integrator.y().data());
  }
  state.counters["steps"] = static_cast<double>(steps);
  state.counters["relative_r_error_at_end"] = r_error;
  state.counters["failed"] = failed ? 1.0 : 0.0;
}
BENCHMARK(BM_PhysicalTimeRun)->Unit(benchmark::kMicrosecond);

void BM_SettlingAccuracyVsRtol(benchmark::State& state) {
  auto spec = nominal_spec();
  spec.integrator.rtol = std::pow(10.0, -static_cast<double>(state.range(0)));
  spec.integrator.frame = frame_arg(state, 1);
  // atol stays the scenario default (IntegratorSettings, 1e-13): a user's `integrator: {rtol: ..}`
  // gives the same loop, so the table is comparable with a user's runs.
  spec.output.keep_samples = true;
  spec.output.sample_period = 0.01;
  sim::Simulator simulator(spec);
  Vector x0(2);
  x0 << 0.2, 0.0;
  const sim::RunResult res = timed_runs(state, simulator, x0);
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
  state.counters["atol"] = spec.integrator.atol;
  state.counters["settling_error"] = std::abs(res.settling_time - 1.0);
  // The run's error estimate (settling_error_estimate.hpp), computed once outside the timing.
  auto estimating = spec;
  estimating.integrator.error_estimate = true;
  estimating.output.keep_samples = false;
  state.counters["error_estimate"] =
      sim::make_simulator(estimating)->run(x0, 1).settling_time_error_estimate;
  state.counters["trajectory_error"] = worst;
  state.counters["steps"] = static_cast<double>(res.steps);
  state.counters["rhs_evals"] = static_cast<double>(res.rhs_evaluations);
}
BENCHMARK(BM_SettlingAccuracyVsRtol)
    ->ArgsProduct({benchmark::CreateDenseRange(6, 13, 1), {0, 1}})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
