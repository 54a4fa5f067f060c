#pragma once
// The `sweep:` block of a scenario file (sweep/sweep_spec.hpp): runs per cell, seed, the initial
// state distribution and the grid axes. Read after the scenario's settings were checked: each
// axis value is checked by the rule of the field it sets (simulation::validate_settings on the
// scenario's settings with the value in place), the axes against the blocks they modify.

#include "scenario/scenario.hpp"
#include "scenario/yaml_reader.hpp"

namespace ptsim::scenario::sections {

sweep::SweepSpec read_sweep(const yaml::Context& ctx, const yaml::Value& v, const Scenario& s);

}  // namespace ptsim::scenario::sections
