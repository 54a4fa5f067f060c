// Benchmarks of the gain design (Theorem thm:PT_hom_control, parts 1-2, and the T scaling).
//
// One line per state dimension n = 2..10, single input (the hardest case: controllability index
// k = n, so the SDP has the most equality constraints and the largest condition numbers).
// The plant is built outside the timed loop; the timed loop is the full design_prescribed_time
// (staircase, part-1 least squares, CSDP solve, Y/K formula, T scaling and both certificates).
// T = n, the time scale on which these plants are well conditioned (see prescribed_time_design.hpp
// and the random-pair tests); at T = 1 and n >= 8 the SDP would be retried at other time scales
// and the timings would measure that fallback instead.
// Run: build/bench/ptsim_bench --benchmark_filter=Design --benchmark_format=json

#include <benchmark/benchmark.h>

#include <random>

#include "design/prescribed_time_design.hpp"

namespace {

using ptsim::math::Matrix;

// Gaussian single-input pair with a fixed seed per n (controllable with probability one; the
// same pair is used in every run, so timings are comparable between builds).
std::pair<Matrix, Matrix> random_siso(int n) {
  std::mt19937 rng(1000u + static_cast<unsigned>(n));
  std::normal_distribution<double> g(0.0, 1.0);
  Matrix A(n, n), B(n, 1);
  for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
  for (Eigen::Index i = 0; i < B.size(); ++i) B.data()[i] = g(rng);
  return {A, B};
}

// Chain of n integrators: already in staircase form, G_d = diag(n, .., 1), K0 = 0.
std::pair<Matrix, Matrix> chain(int n) {
  Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, 1);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1.0;
  B(n - 1, 0) = 1.0;
  return {A, B};
}

void report(benchmark::State& state, const ptsim::design::PrescribedTimeDesign& d) {
  state.counters["valid"] = d.certificate.valid() ? 1.0 : 0.0;
  state.counters["cond_X_T"] = d.certificate.cond_X;
  state.counters["residual_lmi"] = d.certificate.residual_lmi;
  state.counters["sdp_time_scale"] = d.sdp_time_scale;
}

// Full design of the pair make_pair(n), T = n.
template <class MakePair>
void design_benchmark(benchmark::State& state, MakePair make_pair) {
  const int n = static_cast<int>(state.range(0));
  const auto [A, B] = make_pair(n);
  ptsim::design::PrescribedTimeDesign d;
  for (auto _ : state) {
    d = ptsim::design::design_prescribed_time(A, B, static_cast<double>(n));
    benchmark::DoNotOptimize(d.KT.data());
  }
  report(state, d);
}

void BM_DesignRandomSiso(benchmark::State& state) { design_benchmark(state, random_siso); }
BENCHMARK(BM_DesignRandomSiso)->DenseRange(2, 10)->Unit(benchmark::kMillisecond);

void BM_DesignChain(benchmark::State& state) { design_benchmark(state, chain); }
BENCHMARK(BM_DesignChain)->DenseRange(2, 10)->Unit(benchmark::kMillisecond);

// The certificate alone (what a scenario loader pays for gains read from a file).
void BM_Certify(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const auto [A, B] = random_siso(n);
  const auto d = ptsim::design::design_prescribed_time(A, B, n);
  for (auto _ : state) {
    auto c = ptsim::design::certify(d.A, d.B, d.G0, d.Y0, d.Gd, d.K0, d.X, d.Y, d.K);
    benchmark::DoNotOptimize(c.residual_lmi);
  }
}
BENCHMARK(BM_Certify)->Arg(2)->Arg(5)->Arg(10)->Unit(benchmark::kMicrosecond);

}  // namespace
