#pragma once
// The seeded family of random controllable pairs a new user's plants are modelled on: 24 pairs
// with n = 2..10, m = 1..min(3, n), T = 10^U(-1, 1) in [0.1, 10] and A scaled by 10^U(-1, 1) in
// [0.1, 10] (A, B with standard Gaussian entries, controllable with probability one), and the
// two structured plants the design must also handle: integrator chains and a plant with a fast
// unstable mode.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "math/linalg.hpp"

namespace ptsim::testing {

struct PlantCase {
  math::Matrix A, B;
  double T = 1.0;
  std::string name;
};

constexpr int kFamilySize = 24;
constexpr unsigned kFamilySeed = 14;

inline std::vector<PlantCase> random_plant_family() {
  std::mt19937 rng(kFamilySeed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_int_distribution<int> dim(2, 10);
  std::uniform_real_distribution<double> decade(-1.0, 1.0);
  std::vector<PlantCase> out;
  for (int i = 0; i < kFamilySize; ++i) {
    PlantCase c;
    const int n = dim(rng);
    const int m = std::uniform_int_distribution<int>(1, std::min(3, n))(rng);
    c.T = std::pow(10.0, decade(rng));
    const double scale = std::pow(10.0, decade(rng));
    c.A.resize(n, n);
    c.B.resize(n, m);
    for (int j = 0; j < n; ++j)
      for (int r = 0; r < n; ++r) c.A(r, j) = scale * g(rng);
    for (int j = 0; j < m; ++j)
      for (int r = 0; r < n; ++r) c.B(r, j) = g(rng);
    c.name = "pair " + std::to_string(i) + ": n = " + std::to_string(n) + ", m = " +
             std::to_string(m) + ", T = " + std::to_string(c.T) + ", |A| scale " +
             std::to_string(scale);
    out.push_back(std::move(c));
  }
  return out;
}

// x1' = x2, ..., xn' = u.
inline PlantCase integrator_chain(int n, double T) {
  PlantCase c;
  c.A = math::Matrix::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) c.A(i, i + 1) = 1.0;
  c.B = math::Matrix::Zero(n, 1);
  c.B(n - 1, 0) = 1.0;
  c.T = T;
  c.name = "integrator chain n = " + std::to_string(n) + ", T = " + std::to_string(T);
  return c;
}

// A fast unstable mode (eigenvalue ~7000) next to a slow one: A = [[7000, 1], [-1, 6]], B = e_2.
inline PlantCase fast_mode_plant() {
  PlantCase c;
  c.A = (math::Matrix(2, 2) << 7000, 1, -1, 6).finished();
  c.B = (math::Matrix(2, 1) << 0, 1).finished();
  c.T = 1.0;
  c.name = "fast-mode plant";
  return c;
}

}  // namespace ptsim::testing
