#include "cli/design_command.hpp"

#include <iostream>

#include "cli/exit_codes.hpp"
#include "design/prescribed_time_design.hpp"
#include "io/design_report.hpp"
#include "io/matrix_text.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "simulation/homogeneous_coordinates.hpp"

namespace ptsim::cli {

std::shared_ptr<DesignCommandOptions> add_design_command(CLI::App& app) {
  auto options = std::make_shared<DesignCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "design",
      "Compute the gains of Theorem 1 (G0, Y0, Gd, K0, A0, X, Y, K, KT, PT) for a controllable\n"
      "pair (A, B) and a prescribed settling time T, with a certificate: the residual of every\n"
      "equation and the margin of every inequality.");
  cmd->add_option("--A", options->A,
                  "state matrix A (n x n), rows separated by ';', e.g. \"0 1; -1 0\"")
      ->required();
  cmd->add_option("--B", options->B, "input matrix B (n x m, full column rank), e.g. \"0; 1\"")
      ->required();
  cmd->add_option("--T", options->T, "prescribed settling time T > 0 (time units of A)")
      ->capture_default_str();
  cmd->add_flag("--json", options->json,
                "print one JSON object with keys G0 Y0 Gd K0 A0 X Y K KT PT certificate "
                "(matrices as arrays of rows)");
  return options;
}

int run_design_command(const DesignCommandOptions& options) {
  try {
    const math::Matrix A = io::parse_matrix(options.A, "--A");
    const math::Matrix B = io::parse_matrix(options.B, "--B");
    math::require_finite(A, "--A");
    math::require_finite(B, "--B");
    auto design = design::design_prescribed_time(A, B, options.T);
    // The certificate also covers the coordinates `ptsim run` integrates in.
    std::string rejection;
    simulation::HomogeneousCoordinates::certify_integrated(design, rejection);
    if (options.json)
      std::cout << io::design_to_json(design).dump(2) << "\n";
    else
      std::cout << io::design_to_text(design);
    if (!design.certificate.valid()) {
      std::cerr << "ptsim design: the design failed its certificate: "
                << design::failure_summary(design.certificate);
      if (!rejection.empty()) std::cerr << "; the simulator rejects it: " << rejection;
      std::cerr << "\n";
      return kExitFailure;
    }
    // A design `ptsim run` would refuse is not passed here either (the same rule and message).
    const std::string cancellation = scenario::linear_cancellation_problem(design);
    if (!cancellation.empty()) {
      std::cerr << "ptsim design: --A, --T: " << cancellation << "\n";
      return kExitBadInput;
    }
    return kExitSuccess;
  } catch (const math::InputError& e) {
    std::cerr << "ptsim design: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "ptsim design: failed: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace ptsim::cli
