#pragma once
// What the state and input components of x' = A x + B u are called, for figures and files only:
// the dynamics never read them. Each list is either empty (not given: readers show x_1..x_n,
// u_1..u_m and no unit) or has one entry per component (n for the state lists, m for the input
// lists); an empty unit string means "no unit". The scenario loader checks the sizes against A
// and B; the run and sweep files store the given lists as attributes of /plant (run_file.hpp).

#include <string>
#include <vector>

namespace ptsim::plant {

struct PlantLabels {
  std::vector<std::string> state_names, state_units;  // n entries each, or empty
  std::vector<std::string> input_names, input_units;  // m entries each, or empty
};

}  // namespace ptsim::plant
