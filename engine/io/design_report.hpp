#pragma once
// Human-readable and JSON renderings of a prescribed-time design and its certificate
// (`ptsim design` and the /design group of output files use the same field names).

#include <nlohmann/json.hpp>
#include <string>

#include "design/prescribed_time_design.hpp"

namespace ptsim::io {

// A matrix as an array of rows: [[1, 0]] for a row vector, [[0], [1]] for a column.
nlohmann::json matrix_to_json(const math::Matrix& M);
// Keys: G0 Y0 Gd K0 A0 X Y K KT PT certificate (and A, B, T, block_sizes), and for a computed
// design xi: the exported pair in the simulator's coordinates (Phi Phi_inv lambda A0 B K0 KT PT XT,
// design::HomogeneousRepresentation).
nlohmann::json design_to_json(const design::PrescribedTimeDesign& d);
nlohmann::json certificate_to_json(const design::Certificate& c);
// Multi-line text: each matrix with its meaning and equation label, then the certificate.
std::string design_to_text(const design::PrescribedTimeDesign& d);

}  // namespace ptsim::io
