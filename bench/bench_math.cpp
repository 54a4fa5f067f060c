// Benchmarks of engine/math: the canonical homogeneous norm (eq. hom_norm_Rn), cold and
// warm-started, and the dilation d(s) = exp(s G_d) (eq. Gd).
//
// Problem family (n = 2, 4, 10): G_d = T diag(n, n-1, ..., 1) T^{-1}, the dilation of a chain of n
// integrators (homogeneous degree -1) in a non-orthogonal basis T = I + 0.3 * (strict upper
// ones), so that the eigenbasis V is a full matrix as in a real design. The weight solves
// P G_d + G_d^T P = Q with Q_ij = 0.5^{|i-j|} > 0, hence P > 0 and eq. mon_d_P holds by
// construction. All set-up (factorisations, test points, reference values) is outside the timed
// loops; every result goes through benchmark::DoNotOptimize.
//
// Run: build/bench/ptsim_bench --benchmark_filter=Norm|Dilation --benchmark_format=json

#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "math/homogeneous_norm.hpp"

namespace {

using ptsim::math::Dilation;
using ptsim::math::HomogeneousNorm;
using ptsim::math::Matrix;
using ptsim::math::NormResult;
using ptsim::math::Vector;

constexpr int kPoints = 64;  // inputs cycled through, so that no single input is learnt

struct Problem {
  Matrix G, P;
};

Problem chain_problem(int n) {
  Matrix T = Matrix::Identity(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) T(i, j) = 0.3;
  const Matrix Tinv = T.inverse();
  Vector g(n);
  for (int i = 0; i < n; ++i) g(i) = n - i;
  // In the eigen-coordinates (G = diag g) the Lyapunov equation is solved entry-wise:
  // P0_ij = Q_ij / (g_i + g_j) (a Schur product of two positive definite matrices).
  Matrix P0(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) P0(i, j) = std::pow(0.5, std::abs(i - j)) / (g(i) + g(j));
  Problem p;
  p.G = T * g.asDiagonal() * Tinv;
  p.P = Tinv.transpose() * P0 * Tinv;
  p.P = (0.5 * (p.P + p.P.transpose())).eval();
  return p;
}

// Points with ||x||_2 spread over four decades, all directions (fixed seed).
std::vector<Vector> sample_points(int n) {
  std::mt19937 gen(42);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> decade(-2.0, 2.0);
  std::vector<Vector> xs;
  for (int k = 0; k < kPoints; ++k) {
    Vector x(n);
    for (int i = 0; i < n; ++i) x(i) = normal(gen);
    xs.push_back(x * std::pow(10.0, decade(gen)) / x.norm());
  }
  return xs;
}

// A trajectory-like sequence: x_{k+1} = (I + h A) x_k with a fixed random A and h = 1e-3, i.e.
// consecutive values of ln||x||_d differ by ~1e-3 as along a simulated solution (the wrap from
// the last point back to the first is the one larger jump).
std::vector<Vector> trajectory_points(int n) {
  std::mt19937 gen(7);
  std::normal_distribution<double> normal;
  Matrix A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = normal(gen);
  const Matrix step = Matrix::Identity(n, n) + 1e-3 * A;  // explicit Euler step of x' = A x
  std::vector<Vector> xs;
  Vector x = Vector::Ones(n);
  for (int k = 0; k < kPoints; ++k) {
    xs.push_back(x);
    x = step * x;
  }
  return xs;
}

void report_iterations(benchmark::State& state, long iterations_sum) {
  state.counters["newton_iterations"] =
      benchmark::Counter(static_cast<double>(iterations_sum) / state.iterations());
}

void BM_NormCold(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Problem p = chain_problem(n);
  const HomogeneousNorm norm(Dilation(p.G), p.P);
  const std::vector<Vector> xs = sample_points(n);
  long iterations = 0;
  int k = 0;
  for (auto _ : state) {
    const NormResult r = norm.evaluate(xs[k]);
    benchmark::DoNotOptimize(r);
    iterations += r.iterations;
    k = (k + 1) % kPoints;
  }
  report_iterations(state, iterations);
}

// Warm start at the exact value (e.g. a second evaluation at the same state within one step).
void BM_NormWarmExact(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Problem p = chain_problem(n);
  const HomogeneousNorm norm(Dilation(p.G), p.P);
  const std::vector<Vector> xs = sample_points(n);
  std::vector<double> warm;
  for (const Vector& x : xs) warm.push_back(norm.evaluate(x).log_value);
  long iterations = 0;
  int k = 0;
  for (auto _ : state) {
    const NormResult r = norm.evaluate(xs[k], warm[k]);
    benchmark::DoNotOptimize(r);
    iterations += r.iterations;
    k = (k + 1) % kPoints;
  }
  report_iterations(state, iterations);
}

// Warm start at the previous point of a trajectory (a nearby value, |Delta s| ~ 1e-3).
void BM_NormWarmTrajectory(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Problem p = chain_problem(n);
  const HomogeneousNorm norm(Dilation(p.G), p.P);
  const std::vector<Vector> xs = trajectory_points(n);
  std::vector<double> previous;
  for (int k = 0; k < kPoints; ++k)
    previous.push_back(norm.evaluate(xs[(k + kPoints - 1) % kPoints]).log_value);
  long iterations = 0;
  int k = 0;
  for (auto _ : state) {
    const NormResult r = norm.evaluate(xs[k], previous[k]);
    benchmark::DoNotOptimize(r);
    iterations += r.iterations;
    k = (k + 1) % kPoints;
  }
  report_iterations(state, iterations);
}

void BM_NormGradientWarm(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Problem p = chain_problem(n);
  const HomogeneousNorm norm(Dilation(p.G), p.P);
  const std::vector<Vector> xs = sample_points(n);
  std::vector<double> warm;
  for (const Vector& x : xs) warm.push_back(norm.evaluate(x).log_value);
  Vector grad(n);
  int k = 0;
  for (auto _ : state) {
    const NormResult r = norm.gradient(xs[k], grad, warm[k]);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(grad.data());
    benchmark::ClobberMemory();
    k = (k + 1) % kPoints;
  }
}

// General path for comparison: a Jordan block has no eigenbasis, so every iterate computes a
// matrix exponential (P = I is monotone for [[1, 1], [0, 1]]).
void BM_NormGeneralPathCold(benchmark::State& state) {
  Matrix J(2, 2);
  J << 1, 1, 0, 1;
  const HomogeneousNorm norm(Dilation(J), Matrix::Identity(2, 2));
  const std::vector<Vector> xs = sample_points(2);
  int k = 0;
  for (auto _ : state) {
    const NormResult r = norm.evaluate(xs[k]);
    benchmark::DoNotOptimize(r);
    k = (k + 1) % kPoints;
  }
}

void BM_DilationApply(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Dilation d(chain_problem(n).G);
  const std::vector<Vector> xs = sample_points(n);
  Vector out(n);
  int k = 0;
  double s = 0.3;
  for (auto _ : state) {
    d.apply(s, xs[k], out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
    k = (k + 1) % kPoints;
    s = -s;
  }
}

void BM_DilationMatrix(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Dilation d(chain_problem(n).G);
  Matrix out(n, n);
  double s = 0.3;
  for (auto _ : state) {
    d.matrix(s, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
    s = -s;
  }
}

BENCHMARK(BM_NormCold)->Arg(2)->Arg(4)->Arg(10);
BENCHMARK(BM_NormWarmExact)->Arg(2)->Arg(4)->Arg(10);
BENCHMARK(BM_NormWarmTrajectory)->Arg(2)->Arg(4)->Arg(10);
BENCHMARK(BM_NormGradientWarm)->Arg(2)->Arg(4)->Arg(10);
BENCHMARK(BM_NormGeneralPathCold);
BENCHMARK(BM_DilationApply)->Arg(2)->Arg(4)->Arg(10);
BENCHMARK(BM_DilationMatrix)->Arg(2)->Arg(4)->Arg(10);

}  // namespace
